"""FreMEn: when a place is used, as a mean and a few periodic components, from observed bins only.

Frequency Map Enhancement (Krajník et al., "FreMEn: Frequency Map Enhancement for Long-Term
Mobile Robot Autonomy", T-RO 2017) models a state s(t) of a place — here: someone dwells in a
HAR during bin t — by its mean and the strongest components of its spectrum over candidate
periods. The candidates here are a day, a week and their harmonics (``PERIODS_S``: 24, 12, 8, 6
h; 7 days and its harmonics down to 28 h). Only bins someone watched count, each with its weight
(the share of the bin that was watched): a bin nobody watched is missing, not empty.

Two departures from the paper, both forced by patrol data (measured on `eval --forecast`'s
tuning worlds, seeds 0-5, 50 HARs, the third week forecast on every bin; the mean baseline's
Brier score 0.162):

* **Log-odds.** The components add in log-odds, p(t) = σ(γ₀ + Σⱼ aⱼ cos ωⱼt + bⱼ sin ωⱼt),
  fitted by Newton's method with a ridge (``RIDGE`` of the total weight) on every component.
  A weekday office is "daytime" *times* "weekday": in probability that product needs a
  component at every sideband of the day's harmonics, which a few patrols a day cannot pin;
  in log-odds it is one term each. Linear components chosen among 42 harmonics of a week, the
  sum clipped to [0, 1] (harstream's first FreMEn): Brier 0.162, AUC 0.70; these candidates in
  log-odds: 0.101, 0.87. The week's harmonics up to the sixth make a weekend a weekend: with
  three, a weekday desk's Saturday morning was forecast 0.21 (truth 0.03), with six 0.05.
* **Candidates, not every harmonic of the week.** Choosing among all 42 harmonics of a week
  (down to 4 h) from bins a robot watches only by day aliases (one desk's first choice was a
  12-hour period that put it busy at 3 a.m.): in log-odds too, Brier 0.147-0.152.

The components are chosen one at a time, each the strongest of the spectrum of what the model
so far leaves unexplained (w·(s − p)), and all refitted after each choice; ``order`` keeps
that many (default: every candidate — choosing fewer by cross-validation over days cost 0.005
Brier on the tuning worlds, with a day's four and a week's three harmonics: with a ridge the
weak ones do no harm). ``periods_s_`` lists them strongest first.

>>> import numpy as np
>>> t = np.arange(0, 14 * 96) * 900 * NS  # two weeks of 15-minute bins
>>> hour = (t // (3600 * NS)) % 24
>>> busy = ((hour >= 9) & (hour < 17)).astype(float)  # someone there 9 to 5, every day
>>> model = Fremen().fit(t, busy, np.ones(len(t)))
>>> p = model.predict(np.array([10, 22]) * 3600 * NS)  # 10:00 and 22:00 on day 0
>>> bool(p[0] > 0.8 and p[1] < 0.2), int(model.periods_s_[0])
(True, 86400)
"""

from __future__ import annotations

import numpy as np
from scipy.special import expit

from harstream.errors import ParameterError
from harstream.observation import FloatArray, IntArray

NS = 1_000_000_000
DAY_S = 86_400
WEEK_S = 7 * DAY_S
PERIODS_S = (
    *(DAY_S // k for k in (1, 2, 3, 4)),  # 24, 12, 8, 6 h
    *(WEEK_S // k for k in (1, 2, 3, 4, 5, 6)),  # 7, 3.5, 2.3, 1.75, 1.4, 1.17 days
)
RIDGE = 1e-2  # of the total weight, on every component (not the mean)
ITERATIONS = 50


class Fremen:
    """A FreMEn model of one place's state (see the module docstring).

    Args:
        order: how many of the candidate components to keep, strongest first (None: all).
        periods_s: the candidate periods (whole seconds).
        ridge: the penalty on every component's amplitudes, as a share of the total weight.

    :meth:`fit` sets ``mean_`` (the watched bins' weighted share occupied), ``periods_s_`` (the
    components kept, in the order chosen) and ``coef_`` ((1 + 2 · order,): the log-odds'
    intercept, then each component's cosine and sine amplitude)."""

    def __init__(
        self,
        *,
        order: int | None = None,
        periods_s: tuple[int, ...] = PERIODS_S,
        ridge: float = RIDGE,
    ) -> None:
        if order is not None and not (isinstance(order, int) and order >= 0):
            raise ParameterError(f"order must be an integer >= 0 or None, got {order!r}")
        if not periods_s or not all(isinstance(p, int) and p > 0 for p in periods_s):
            raise ParameterError(f"periods_s must be whole seconds > 0, got {periods_s!r}")
        if not (np.isfinite(ridge) and ridge > 0):
            raise ParameterError(f"ridge must be a finite number > 0, got {ridge!r}")
        self.order, self.periods_s, self.ridge = order, tuple(periods_s), float(ridge)
        self.mean_ = 0.0
        self.periods_s_ = np.zeros(0, np.int64)
        self.coef_ = np.zeros(1)
        self._empty = True

    def fit(self, t_ns: IntArray, state: FloatArray, weight: FloatArray) -> Fremen:
        """Fit on bins at UTC ns ``t_ns`` (their middles), their state (0..1) and weight (0: not
        observed, ignored). No observed bin: p is 0 everywhere."""
        t, y, w = observed(t_ns, state, weight)
        total = float(w.sum())
        self._empty = total <= 0
        if self._empty:
            self.mean_, self.periods_s_, self.coef_ = 0.0, np.zeros(0, np.int64), np.zeros(1)
            return self
        self.mean_ = float((w * y).sum() / total)
        columns = {p: _columns(t, p) for p in self.periods_s}
        chosen: list[int] = []
        beta = self._logistic(_design(len(t), [], columns), y, w)
        order = len(self.periods_s) if self.order is None else min(self.order, len(columns))
        for _ in range(order):
            resid = w * (y - expit(_design(len(t), chosen, columns) @ beta))
            left = [p for p in self.periods_s if p not in chosen]
            strength = [float(np.hypot(*(resid @ columns[p]))) for p in left]
            chosen.append(left[int(np.argmax(strength))])
            beta = self._logistic(_design(len(t), chosen, columns), y, w)
        self.periods_s_ = np.array(chosen, np.int64)
        self.coef_ = beta
        return self

    def predict(self, t_ns: IntArray) -> FloatArray:
        """The probability that the place is occupied at UTC ns ``t_ns``."""
        t = np.asarray(t_ns, np.int64).reshape(-1)
        if self._empty:
            return np.zeros(len(t))
        periods = self.periods_s_.tolist()
        columns = {p: _columns(t, p) for p in periods}
        return np.asarray(expit(_design(len(t), periods, columns) @ self.coef_))

    def _logistic(self, x: FloatArray, y: FloatArray, w: FloatArray) -> FloatArray:
        """Newton's method on the log-likelihood with the ridge on all but the intercept."""
        total = float(w.sum())
        penalty = np.full(x.shape[1], self.ridge * total)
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
    """Radians of a whole-second period at UTC ns (reduced in integer ns: epoch-sized times
    keep their precision)."""
    p_ns = int(period_s) * NS
    return np.asarray((np.asarray(t_ns, np.int64) % p_ns) / p_ns * 2 * np.pi)


def _columns(t_ns: IntArray, period_s: int) -> FloatArray:
    """(n, 2): cos and sin of the period's phase."""
    a = phase(t_ns, period_s)
    return np.column_stack([np.cos(a), np.sin(a)])


def _design(n: int, periods: list[int], columns: dict[int, FloatArray]) -> FloatArray:
    """Columns 1, then cos and sin of each period, in order."""
    return np.column_stack([np.ones(n), *(columns[p] for p in periods)])
