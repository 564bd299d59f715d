"""What an option's value may be, converted once, where it enters.

A :class:`Kind` turns a word of the command line (always text) or a value of a TOML config (a
number, true/false, a string, a list, a table) into the one Python value harstream uses —
seconds as a float, files as :class:`~pathlib.Path`, lists as tuples — or raises
:class:`KindError` saying what the value must be. argparse gets a kind through :func:`arg`, the
TOML reader calls it directly: the command line and the config cannot disagree.

>>> POSITIVE("0.5"), POSITIVE(2), DURATION("12h"), names_of(("a", "b"))("b, a")
(0.5, 2.0, 43200.0, ('b', 'a'))
>>> POSITIVE(True)
Traceback (most recent call last):
...
harstream.engine.values.KindError: must be a number > 0, got True
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any


class KindError(ValueError):
    """A value that is not of its option's kind; the message reads after the option's name."""


class Kind:
    """A kind of value: ``what`` it must be (for messages) and how to convert one.

    Args:
        what: e.g. ``a number > 0``; a message says ``must be <what>, got <value>``.
        convert: value -> converted value; raises ValueError or TypeError (or KindError with a
            message of its own) for a value it cannot take.
    """

    def __init__(self, what: str, convert: Callable[[Any], Any]) -> None:
        self.what, self._convert = what, convert

    def __call__(self, value: Any) -> Any:
        try:
            return self._convert(value)
        except KindError:
            raise
        except (TypeError, ValueError, OverflowError):
            raise KindError(f"must be {self.what}, got {value!r}") from None

    def __repr__(self) -> str:
        return f"Kind({self.what!r})"


def arg(kind: Kind) -> Callable[[str], Any]:
    """The kind as an argparse ``type``: a bad word is a usage error saying what it must be."""

    def convert(text: str) -> Any:
        try:
            return kind(text)
        except KindError as err:
            raise argparse.ArgumentTypeError(str(err)) from None

    convert.__name__ = kind.what  # what argparse names in its own messages
    return convert


def _real(value: Any) -> float:
    """A finite float from a number or its text (true/false is not a number)."""
    if isinstance(value, bool) or not isinstance(value, int | float | str):
        raise TypeError(value)
    x = float(value)
    if not math.isfinite(x):
        raise ValueError(value)
    return x


def _integer(value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int | str):
        raise TypeError(value)
    return int(value)


def number(
    above: float | None = None,
    at_least: float | None = None,
    at_most: float | None = None,
    integer: bool = False,
) -> Kind:
    """A number (an integer with ``integer``) in the bounds given."""
    noun = "an integer" if integer else "a number"
    low = f"[{at_least:g}" if at_least is not None else f"({above:g}" if above is not None else ""
    if low and at_most is not None:
        what = f"{noun} in {low}, {at_most:g}]"
    elif low:
        what = f"{noun} {'>=' if low[0] == '[' else '>'} {low[1:]}"
    else:
        what = noun if at_most is None else f"{noun} <= {at_most:g}"

    def convert(value: Any) -> float | int:
        x: float | int = _integer(value) if integer else _real(value)
        if (
            (above is not None and not x > above)
            or (at_least is not None and not x >= at_least)
            or (at_most is not None and not x <= at_most)
        ):
            raise ValueError(value)
        return x

    return Kind(what, convert)


def or_auto(kind: Kind) -> Kind:
    """The word ``auto`` or a value of ``kind``."""
    return Kind(f"{kind.what} or 'auto'", lambda v: "auto" if v == "auto" else kind._convert(v))


_UNIT_S = {"s": 1.0, "m": 60.0, "h": 3600.0, "d": 86400.0, "w": 604800.0}


def _duration(value: Any) -> float:
    if isinstance(value, str):
        t = value.strip().lower()
        unit = _UNIT_S.get(t[-1:])
        seconds = _real(t[:-1] if unit is not None else t) * (unit or 1.0)
    else:
        seconds = _real(value)
    if not (seconds > 0 and math.isfinite(seconds)):
        raise ValueError(value)
    return seconds


def _utc_ns(value: Any) -> int:
    """An ISO 8601 time in UTC (``2026-03-16T00:00:00Z``; a date alone is its midnight) as
    int nanoseconds since the epoch; an offset other than Z (or +00:00) is refused, not
    guessed."""
    from datetime import UTC, datetime, timedelta

    t = str(value).strip()
    when = datetime.fromisoformat(t[:-1] + "+00:00" if t[-1:] in ("Z", "z") else t)
    if when.tzinfo is None:  # no zone written: UTC, as the help says
        when = when.replace(tzinfo=UTC)
    if when.utcoffset() != timedelta(0):
        raise ValueError(value)
    return (when - datetime(1970, 1, 1, tzinfo=UTC)) // timedelta(microseconds=1) * 1000


def _timezone(value: Any) -> Any:
    """A :class:`harstream.temporal.clock.Clock` (an IANA zone name or an offset from UTC)."""
    from harstream.errors import ParameterError
    from harstream.temporal.clock import parse_timezone

    try:
        return parse_timezone(str(value))
    except ParameterError:
        raise ValueError(value) from None


def choice(options: Iterable[str]) -> Kind:
    """One of ``options``."""
    names = tuple(options)

    def convert(value: Any) -> str:
        if value not in names:
            raise ValueError(value)
        return str(value)

    return Kind("one of " + ", ".join(names), convert)


def names_of(options: Iterable[str]) -> Kind:
    """Some of ``options``: comma-separated text or a list; a tuple in the order given."""
    allowed = tuple(options)

    def convert(value: Any) -> tuple[str, ...]:
        if isinstance(value, str):
            items = [s.strip() for s in value.split(",") if s.strip()]
        elif isinstance(value, list | tuple) and all(isinstance(x, str) for x in value):
            items = [x.strip() for x in value]
        else:
            raise TypeError(value)
        if not items or (allowed and not set(items) <= set(allowed)):
            raise ValueError(value)
        return tuple(items)

    what = "a list (or comma-separated text) of " + (", ".join(allowed) if allowed else "names")
    return Kind(what, convert)


def numbers_of(kind: Kind) -> Kind:
    """Numbers of ``kind``: comma-separated text or a list; a tuple."""

    def convert(value: Any) -> tuple[Any, ...]:
        items = value.split(",") if isinstance(value, str) else value
        if not isinstance(items, list | tuple):
            raise TypeError(value)
        out = tuple(kind(x.strip() if isinstance(x, str) else x) for x in items if x != "")
        if not out:
            raise ValueError(value)
        return out

    return Kind(f"comma-separated numbers, each {kind.what}", convert)


def _bearings(value: Any) -> tuple[float, float]:
    try:
        lo, hi = numbers_of(number(at_least=-180, at_most=180))._convert(value)
    except (TypeError, ValueError) as err:
        raise ValueError(value) from err
    if not lo < hi:
        raise ValueError(value)
    return float(lo), float(hi)


def _path(value: Any) -> Path:
    if not isinstance(value, str | Path) or not str(value):
        raise TypeError(value)
    return Path(value)


def _existing(value: Any) -> Path:
    path = _path(value)
    if not path.is_file():
        shown = str(path) if str(path).isprintable() else repr(str(path))  # one line, always
        raise KindError(f"no such file: {shown}" if not path.exists() else f"not a file: {shown}")
    return path


def _flag(value: Any) -> bool:
    if not isinstance(value, bool):
        raise TypeError(value)
    return value


def _text(value: Any) -> str:
    if not isinstance(value, str) or not value.strip():
        raise TypeError(value)
    return value.strip()


def _topic(value: Any) -> str:
    name = _text(value)
    if any(c.isspace() for c in name):
        raise ValueError(value)
    return name


def _table(value: Any) -> dict[str, str]:
    """role = topic pairs: a TOML table, or one ``ROLE=TOPIC`` word of the command line."""
    if isinstance(value, str):
        role, sep, topic = value.partition("=")
        if not (sep and role.strip() and topic.strip()):
            raise ValueError(value)
        return {role.strip(): topic.strip()}
    if not isinstance(value, dict) or not all(isinstance(x, str) for x in value.values()):
        raise TypeError(value)
    return {str(k): v for k, v in value.items()}


POSITIVE = number(above=0)
NON_NEGATIVE = number(at_least=0)
FRACTION = number(at_least=0, at_most=1)
COUNT = number(at_least=1, integer=True)
NATURAL = number(at_least=0, integer=True)
INTEGER = number(integer=True)
POSITIVE_OR_AUTO = or_auto(POSITIVE)
DURATION = Kind("a duration (90s, 30m, 12h, 7d) or seconds > 0", _duration)
UTC_TIME = Kind("an ISO 8601 UTC time, e.g. 2026-03-16T00:00:00Z", _utc_ns)
TIMEZONE = Kind("a time zone: a name (Europe/Berlin) or an offset (UTC+9, -05:00)", _timezone)
PATH = Kind("a path", _path)
BEARINGS = Kind("MIN,MAX degrees, -180 <= MIN < MAX <= 180", _bearings)
FILE = Kind("an existing file", _existing)
FLAG = Kind("true or false", _flag)
TEXT = Kind("text", _text)
TOPIC = Kind("a topic name", _topic)
TOPICS = Kind("ROLE=TOPIC (a config: a table of role = topic)", _table)


def _model_or_file(names: Iterable[str]) -> Kind:
    """A shipped model's name or an existing ONNX file."""
    shipped = tuple(names)

    def convert(value: Any) -> str | Path:
        if value in shipped:
            return str(value)
        return _existing(value)

    return Kind(f"{', '.join(shipped)} or an ONNX file", convert)


LEG_MODEL = _model_or_file(("auto", "real", "real+sim"))
