"""Local time of day and day of the week from UTC stamps: a fixed offset or an IANA time zone.

Recordings are stamped in UTC; people keep local hours. ``--timezone`` (``forecast``,
``report``) names the office's zone — ``Europe/Berlin`` (daylight saving included, from the
system's zone database), ``UTC+9``, ``+05:30``, ``-8`` or ``UTC`` — and everything that speaks of
hours or weekdays (the models' days, the week pictures) reads local time through a
:class:`Clock`. Without one, a model infers its own day boundary from the data
(:func:`harstream.temporal.fremen.quiet_offset_s`), and pictures are in UTC.

>>> import numpy as np
>>> c = parse_timezone("Europe/Berlin")
>>> winter, summer = np.array(["2026-01-15T12:00", "2026-07-15T12:00"], "datetime64[ns]")
>>> (c.local_ns(np.array([winter, summer]).astype(np.int64)) // 3_600_000_000_000 % 24).tolist()
[13, 14]
>>> parse_timezone("UTC+5:30").name, parse_timezone("-8").offset_s
('UTC+05:30', -28800)
"""

from __future__ import annotations

import datetime as dt
import re
import zoneinfo
from dataclasses import dataclass

import numpy as np

from harstream.errors import ParameterError
from harstream.observation import IntArray

NS = 1_000_000_000
DAY_NS = 86_400 * NS
_OFFSET = re.compile(r"^(?:UTC|GMT)?\s*([+-])(\d{1,2})(?::?(\d{2}))?$", re.IGNORECASE)


@dataclass(frozen=True)
class Clock:
    """UTC ns to local ns: a fixed ``offset_s``, or the IANA ``zone``'s offset on each day."""

    name: str
    offset_s: int = 0
    zone: zoneinfo.ZoneInfo | None = None

    def local_ns(self, t_ns: IntArray) -> IntArray:
        """Local time as ns since 1970-01-01 00:00 local (a day starts at local midnight)."""
        t = np.asarray(t_ns, np.int64)
        if self.zone is None:
            return t + self.offset_s * NS
        days, inverse = np.unique(t // DAY_NS, return_inverse=True)
        offsets = np.array([self._offset_s(int(d)) for d in days.tolist()], np.int64)
        return t + offsets[inverse.reshape(t.shape)] * NS

    def hour(self, t_ns: IntArray) -> IntArray:
        """Local hour of the day, 0..23."""
        return np.asarray((self.local_ns(t_ns) % DAY_NS) // (3600 * NS))

    def weekday(self, t_ns: IntArray) -> IntArray:
        """Local day of the week, 0 Monday .. 6 Sunday."""
        return weekday(self.local_ns(t_ns))

    def _offset_s(self, day: int) -> int:
        noon = dt.datetime.fromtimestamp(day * 86_400 + 43_200, dt.UTC)
        delta = noon.astimezone(self.zone).utcoffset()
        return int(delta.total_seconds()) if delta is not None else 0


UTC = Clock("UTC")


def weekday(local_ns: IntArray) -> IntArray:
    """0 Monday .. 6 Sunday of local ns (1970-01-01 was a Thursday)."""
    return np.asarray((np.asarray(local_ns, np.int64) // DAY_NS + 3) % 7)


def parse_timezone(text: str) -> Clock:
    """``--timezone``'s value: an IANA zone name or a fixed offset from UTC (see the module)."""
    s = str(text).strip()
    if s.upper() in ("UTC", "GMT", "Z"):
        return UTC
    m = _OFFSET.match(s)
    if m:
        sign, hours, minutes = m.group(1), int(m.group(2)), int(m.group(3) or 0)
        if hours > 14 or minutes >= 60 or minutes % 15:
            raise ParameterError(f"timezone {text!r}: an offset is -14:00 to +14:00 in 15 min")
        offset = (hours * 3600 + minutes * 60) * (-1 if sign == "-" else 1)
        return Clock(f"UTC{sign}{hours:02d}:{minutes:02d}", offset)
    try:
        return Clock(s, 0, zoneinfo.ZoneInfo(s))
    except (zoneinfo.ZoneInfoNotFoundError, ValueError) as e:
        raise ParameterError(
            f"timezone {text!r}: not a zone name (e.g. Europe/Berlin) nor an offset "
            "(e.g. UTC+9, -05:00)"
        ) from e
