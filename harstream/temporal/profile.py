"""The alternative to FreMEn: a place's day profile, one for weekdays and one for weekends.

No periods and no spectrum: the probability that someone dwells in a place at a time of day is
the weighted share of watched bins (an average one weighing 1) at nearby times of day (a
Gaussian kernel of ``bandwidth_h`` hours, round the clock) among the days of the same kind
(Monday-Friday, or Saturday-Sunday, by the local date of ``clock``; without one, days start
at the place's quietest time as FreMEn's do, :func:`~harstream.temporal.fremen.quiet_offset_s`),
shrunk towards the place's overall share by ``prior`` pseudo-bins. Where nothing of that kind
and hour was watched, the overall share. It knows nothing FreMEn does not — both see the same
bins — but it assumes Monday-Friday and Saturday-Sunday instead of learning the kinds of day,
and a sharp 9:00 start is as sharp as the bandwidth.

>>> import numpy as np
>>> t = np.arange(0, 14 * 96) * 900 * NS + 4 * 86_400 * NS  # two weeks from a Monday (UTC)
>>> hour = (t // (3600 * NS)) % 24
>>> weekday = ((t // (86_400 * NS)) + 3) % 7 < 5
>>> busy = (weekday & (hour >= 9) & (hour < 17)).astype(float)
>>> model = DayProfile(clock=UTC).fit(t, busy, np.ones(len(t)))
>>> monday_10, saturday_10 = (4 * 24 + 10) * 3600 * NS, (9 * 24 + 10) * 3600 * NS
>>> p = model.predict(np.array([monday_10, saturday_10]))
>>> bool(p[0] > 0.8 and p[1] < 0.1)
True
"""

from __future__ import annotations

import numpy as np

from harstream.errors import ParameterError
from harstream.observation import FloatArray, IntArray
from harstream.temporal.clock import UTC, Clock, weekday
from harstream.temporal.fremen import observed, quiet_offset_s

NS = 1_000_000_000
DAY_NS = 86_400 * NS
BANDWIDTH_H = 1.0
PRIOR = 2.0  # pseudo-bins at the overall share


class DayProfile:
    """Kernel day profiles of a place's state, weekdays and weekends apart (see the module)."""

    def __init__(
        self, *, bandwidth_h: float = BANDWIDTH_H, prior: float = PRIOR, clock: Clock | None = None
    ) -> None:
        if not (np.isfinite(bandwidth_h) and bandwidth_h > 0):
            raise ParameterError(f"bandwidth_h must be a finite number > 0, got {bandwidth_h!r}")
        if not (np.isfinite(prior) and prior > 0):
            raise ParameterError(f"prior must be a finite number > 0, got {prior!r}")
        self.bandwidth_h, self.prior, self.clock = bandwidth_h, prior, clock
        self.clock_: Clock = clock or UTC
        self.mean_ = 0.0
        self._t = np.zeros(0, np.int64)
        self._y = np.zeros(0)
        self._w = np.zeros(0)

    def fit(self, t_ns: IntArray, state: FloatArray, weight: FloatArray) -> DayProfile:
        """Keep the watched bins (UTC ns middles, state 0..1, weight; 0: not watched)."""
        self._t, self._y, w = observed(t_ns, state, weight)
        self._w = w / float(w.mean()) if len(w) else w  # an average watched bin counts 1
        self.mean_ = float((self._w * self._y).sum() / self._w.sum()) if len(w) else 0.0
        if self.clock is None and len(w):
            self.clock_ = Clock("inferred", quiet_offset_s(self._t, self._y, self._w))
        return self

    def predict(self, t_ns: IntArray) -> FloatArray:
        """The probability that the place is occupied at UTC ns ``t_ns``."""
        t = np.asarray(t_ns, np.int64).reshape(-1)
        out = np.full(len(t), self.mean_)
        kind_fit, kind = self._weekend(self._t), self._weekend(t)
        for weekend in (False, True):
            mine, theirs = kind == weekend, kind_fit == weekend
            if not mine.any() or not theirs.any():
                continue
            d = self._hour(t[mine])[:, None] - self._hour(self._t[theirs])[None, :]
            d = (d + 12.0) % 24.0 - 12.0
            k = np.exp(-0.5 * (d / self.bandwidth_h) ** 2) * self._w[theirs]
            num = k @ self._y[theirs] + self.prior * self.mean_
            out[mine] = num / (k.sum(axis=1) + self.prior)
        return out

    def _local(self, t: IntArray) -> IntArray:
        return self.clock_.local_ns(np.asarray(t, np.int64))

    def _hour(self, t: IntArray) -> FloatArray:
        return np.asarray((self._local(t) % DAY_NS) / (3600 * NS))

    def _weekend(self, t: IntArray) -> np.ndarray:
        return np.asarray(weekday(self._local(t)) >= 5)
