"""FreMEn: when a place is used, as a mean and a few periodic components, from observed bins only.

Frequency Map Enhancement (Krajník et al., "FreMEn: Frequency Map Enhancement for Long-Term
Mobile Robot Autonomy", T-RO 2017) models a state s(t) of a place — here: someone dwells in a
HAR during bin t — by its mean and the strongest components of its spectrum over candidate
periods. Only bins someone watched count, each with its weight (the share of the bin that was
watched): a bin nobody watched is missing, not empty.

Here the components add in **log-odds**, p(t) = σ(γ₀ + Σⱼ aⱼ cos ωⱼt + bⱼ sin ωⱼt), fitted by
Newton's method with a ridge (``RIDGE`` of the total weight) on all but the mean, and the week
enters as **kinds of day**, not as harmonics of a week:

* a **day** (local midnight to midnight) has its harmonics (``HARMONICS``: 24, 12, 8 and 6 h),
  one set for the place's working days and one for its other days, and each day of the week
  its own level (a ridge pulls it to the mean);
* a day of the week is a **working day** when, on its busiest date, the place was used at least
  ``SPLIT`` times as often as the day's harmonics alone expected, relative to the busiest day of
  the week (the busiest date, so a holiday does not make a Tuesday a day off);
* the day starts at **local midnight** of a given :class:`~harstream.temporal.clock.Clock`, or,
  without one, at the place's quietest time (:func:`quiet_offset_s`): a robot's UTC stamps do
  not say where the office is.

Why not the week's harmonics (measured on `eval --forecast`'s tuning worlds, seeds 0-15: 114
scheduled HARs, the third week forecast on every bin; part-time desks, Tuesday-Saturday weeks
and offices from UTC-8 to UTC+10 among them): a day's 4 and a week's 6 harmonics in log-odds,
AUC 0.900 and Brier 0.089 (the week's harmonics on two weeks of a few looks a day overfit: with
none, a weekend indicator alone did better); these components 0.910 and 0.082. Components of
the sum clipped to [0, 1] instead of log-odds (harstream's first FreMEn): AUC 0.70. A weekday
office is "daytime" *times* "weekday": in probability that product needs a component at every
sideband of the day's harmonics; in log-odds it is one term each.

The components are chosen one at a time, each the strongest of the spectrum of what the model
so far leaves unexplained (w·(s − p)), and all refitted after each choice; ``order`` keeps that
many (default: every one, fitted at once and listed by amplitude; with a ridge the weak ones do
no harm). ``components_`` lists them strongest first as (kind of day, period s).

>>> import numpy as np
>>> t = np.arange(0, 14 * 96) * 900 * NS  # two weeks of 15-minute bins
>>> hour = (t // (3600 * NS)) % 24
>>> busy = ((hour >= 9) & (hour < 17)).astype(float)  # someone there 9 to 5, every day
>>> model = Fremen(clock=UTC).fit(t, busy, np.ones(len(t)))
>>> p = model.predict(np.array([10, 22]) * 3600 * NS)  # 10:00 and 22:00 on day 0
>>> bool(p[0] > 0.8 and p[1] < 0.2), model.components_[0], model.working_days_
(True, ('working', 86400), (0, 1, 2, 3, 4, 5, 6))
"""

from __future__ import annotations

import numpy as np
from scipy.special import expit

from harstream.errors import ParameterError
from harstream.observation import FloatArray, IntArray
from harstream.temporal.clock import UTC, Clock, weekday

NS = 1_000_000_000
DAY_S = 86_400
HARMONICS = 4  # of a day: 24, 12, 8, 6 h
RIDGE = 1e-2  # of the total weight, on every component and day level (not the mean)
SPLIT = 0.5  # a working day: used at least this share of the busiest day's rate
ITERATIONS = 50
KINDS = ("working", "other")


class Fremen:
    """A FreMEn model of one place's state (see the module docstring).

    Args:
        order: how many of the candidate components to keep, strongest first (None: all).
        harmonics: the day's harmonics per kind of day (24 h / 1 .. 24 h / harmonics).
        ridge: the penalty on every component's amplitudes, as a share of the total weight.
        clock: local time (days start at its midnight); None: each place's quietest time.

    :meth:`fit` sets ``mean_`` (the watched bins' weighted share occupied), ``clock_`` (the
    clock used), ``working_days_`` (0 Monday .. 6 Sunday of ``clock_``), ``components_`` and
    ``coef_`` (the log-odds' intercept, the levels of Tuesday .. Sunday, then each component's
    cosine and sine amplitude)."""

    def __init__(
        self,
        *,
        order: int | None = None,
        harmonics: int = HARMONICS,
        ridge: float = RIDGE,
        clock: Clock | None = None,
    ) -> None:
        if order is not None and not (isinstance(order, int) and order >= 0):
            raise ParameterError(f"order must be an integer >= 0 or None, got {order!r}")
        if not (isinstance(harmonics, int) and 1 <= harmonics <= 24):
            raise ParameterError(f"harmonics must be an integer 1..24, got {harmonics!r}")
        if not (np.isfinite(ridge) and ridge > 0):
            raise ParameterError(f"ridge must be a finite number > 0, got {ridge!r}")
        self.order, self.harmonics, self.ridge, self.clock = order, harmonics, float(ridge), clock
        self.mean_ = 0.0
        self.clock_: Clock = clock or UTC
        self.working_days_: tuple[int, ...] = tuple(range(7))
        self.components_: list[tuple[str, int]] = []
        self.coef_ = np.zeros(1)
        self._empty = True

    def fit(self, t_ns: IntArray, state: FloatArray, weight: FloatArray) -> Fremen:
        """Fit on bins at UTC ns ``t_ns`` (their middles), their state (0..1) and weight (0: not
        observed, ignored). No observed bin: p is 0 everywhere."""
        t, y, w = observed(t_ns, state, weight)
        self._empty = float(w.sum()) <= 0
        self.components_, self.working_days_ = [], tuple(range(7))
        if self._empty:
            self.mean_, self.coef_ = 0.0, np.zeros(1)
            return self
        w = w / float(w.mean())  # an average watched bin weighs 1
        self.mean_ = float((w * y).sum() / w.sum())
        self.clock_ = self.clock or Clock("inferred", quiet_offset_s(t, y, w))
        local = self.clock_.local_ns(t)
        every = [(KINDS[0], DAY_S // k) for k in range(1, self.harmonics + 1)]
        one_kind = self._logistic(self._design(local, every), y, w, every)
        expected = expit(self._design(local, every) @ one_kind)
        self.working_days_ = _working_days(local, y, w, expected)
        candidates = [(kind, p) for kind in self._kinds() for _, p in every]
        if self.order is None:  # every one: one fit, then strongest (amplitude) first
            beta = self._logistic(self._design(local, candidates), y, w, candidates)
            amp = np.hypot(beta[7::2], beta[8::2])
            rank = np.argsort(-amp, kind="stable")
            self.components_ = [candidates[i] for i in rank.tolist()]
            self.coef_ = np.r_[beta[:7], np.column_stack([beta[7::2], beta[8::2]])[rank].ravel()]
            return self
        chosen: list[tuple[str, int]] = []
        beta = self._logistic(self._design(local, []), y, w, [])
        for _ in range(min(self.order, len(candidates))):
            resid = w * (y - expit(self._design(local, chosen) @ beta))
            left = [c for c in candidates if c not in chosen]
            strength = [float(np.hypot(*(resid @ self._columns(local, c)))) for c in left]
            chosen.append(left[int(np.argmax(strength))])
            beta = self._logistic(self._design(local, chosen), y, w, chosen)
        self.components_, self.coef_ = chosen, beta
        return self

    def predict(self, t_ns: IntArray) -> FloatArray:
        """The probability that the place is occupied at UTC ns ``t_ns``."""
        t = np.asarray(t_ns, np.int64).reshape(-1)
        if self._empty:
            return np.zeros(len(t))
        local = self.clock_.local_ns(t)
        return np.asarray(expit(self._design(local, self.components_) @ self.coef_))

    def _kinds(self) -> tuple[str, ...]:
        return KINDS if 0 < len(self.working_days_) < 7 else KINDS[:1]

    def _columns(self, local_ns: IntArray, component: tuple[str, int]) -> FloatArray:
        """(n, 2): cos and sin of the component's period, zero on the other kind of day."""
        kind, period = component
        a = phase(local_ns, period)
        gate = np.ones(len(local_ns))
        if len(self._kinds()) == 2:
            working = np.isin(weekday(local_ns), self.working_days_)
            gate = (working if kind == KINDS[0] else ~working).astype(np.float64)
        return np.column_stack([np.cos(a) * gate, np.sin(a) * gate])

    def _design(self, local_ns: IntArray, components: list[tuple[str, int]]) -> FloatArray:
        """Columns 1, each day of the week but Monday, then each component's cos and sin."""
        day = weekday(local_ns)
        levels = [(day == d).astype(np.float64) for d in range(1, 7)]
        parts = [self._columns(local_ns, c) for c in components]
        return np.column_stack([np.ones(len(local_ns)), *levels, *parts])

    def _logistic(
        self, x: FloatArray, y: FloatArray, w: FloatArray, components: list[tuple[str, int]]
    ) -> FloatArray:
        """Newton's method on the log-likelihood with the ridge on all but the intercept: the
        day levels' RIDGE, the k-th harmonic's k² RIDGE (a smooth day)."""
        total = float(w.sum())
        k = np.array([DAY_S // period for _, period in components], np.float64)
        penalty = self.ridge * total * np.r_[0.0, np.ones(6), np.repeat(k**2, 2)]
        penalty[0] = 1e-9 * total
        beta = np.zeros(x.shape[1])
        for _ in range(ITERATIONS):
            p = expit(x @ beta)
            gradient = x.T @ (w * (y - p)) - penalty * beta
            if float(np.abs(gradient).max()) < 1e-9 * total:  # (a place always or never used
                break  # has no finite optimum: its log-odds grow until p stops changing)
            hessian = (x.T * (w * p * (1 - p))) @ x + np.diag(penalty)
            step = np.linalg.solve(hessian, gradient)
            beta = beta + step
            if float(np.abs(step).max()) < 1e-8:
                break
        return beta


def quiet_offset_s(t_ns: IntArray, state: FloatArray, weight: FloatArray) -> int:
    """An offset from UTC (seconds, a multiple of 15 min in (-12 h, 12 h]) whose midnight falls
    in the middle of the place's quietest hours: per UTC hour the weighted share of watched bins
    with someone there (an hour nobody watched counts as quiet), averaged over ±3 h round the
    clock; the middle of the run of hours at its minimum."""
    t = np.asarray(t_ns, np.int64)
    hour = ((t // (3600 * NS)) % 24).astype(np.intp)
    w = np.asarray(weight, np.float64)
    busy = np.bincount(hour, w * np.asarray(state, np.float64), 24)
    share = busy / (np.bincount(hour, w, 24) + 4.0)  # 4 pseudo-bins of nobody
    smooth = np.array([share[np.arange(h - 3, h + 4) % 24].mean() for h in range(24)])
    low = smooth <= smooth.min() + 1e-12
    start = int(np.argmin(smooth))
    while low[(start - 1) % 24] and (start - 1) % 24 != int(np.argmin(smooth)):
        start -= 1  # back to where the quiet run begins
    length = 1
    while length < 24 and low[(start + length) % 24]:
        length += 1
    middle_h = (start + (length - 1) / 2) % 24
    offset = -round(middle_h * 4) * 900
    return int((offset + 12 * 3600) % (24 * 3600) - 12 * 3600) or 0


def _working_days(
    local_ns: IntArray, y: FloatArray, w: FloatArray, expected: FloatArray
) -> tuple[int, ...]:
    """The days of the week whose busiest date's used / expected (each +1) is at least SPLIT of
    the busiest day's; a day never watched joins the commoner kind."""
    date = np.asarray(local_ns // (DAY_S * NS))
    dates, inverse = np.unique(date, return_inverse=True)
    ratio = (np.bincount(inverse, w * y) + 1.0) / (np.bincount(inverse, w * expected) + 1.0)
    best = np.full(7, -1.0)
    np.maximum.at(best, weekday(dates * DAY_S * NS), ratio)
    known = best >= 0
    working = known & (best >= SPLIT * best.max())
    if not known.all():
        working[~known] = working[known].mean() >= 0.5
    return tuple(int(d) for d in np.flatnonzero(working))


def observed(
    t_ns: IntArray, state: FloatArray, weight: FloatArray
) -> tuple[IntArray, FloatArray, FloatArray]:
    """The bins someone watched (weight > 0, a finite state): their times, states and weights
    (the arrays checked to be 1-D and of one length)."""
    t = np.asarray(t_ns, np.int64)
    y = np.asarray(state, np.float64)
    w = np.asarray(weight, np.float64)
    if not (t.shape == y.shape == w.shape and t.ndim == 1):
        raise ParameterError("t_ns, state and weight must be 1-D arrays of one length")
    seen = (w > 0) & np.isfinite(y)
    return t[seen], y[seen], w[seen]


def phase(t_ns: IntArray, period_s: int) -> FloatArray:
    """Radians of a whole-second period at ns (reduced in integer ns: epoch-sized times keep
    their precision)."""
    p_ns = int(period_s) * NS
    return np.asarray((np.asarray(t_ns, np.int64) % p_ns) / p_ns * 2 * np.pi)
