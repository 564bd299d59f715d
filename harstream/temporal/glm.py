"""The alternative to FreMEn: a logistic model on the harmonics of a day and of a week.

The log-odds that someone dwells in a place during a bin is a sum of harmonics,

    logit p(t) = β₀ + Σ_{k ≤ DAY_K} (a_k cos kφ_d + b_k sin kφ_d)
                    + Σ_{k ≤ WEEK_K} (c_k cos kφ_w + d_k sin kφ_w),

(φ_d, φ_w: the phase of the day and of the week), fitted by iteratively reweighted least squares
on the observed bins only, each weighted by its watched share, with a ridge ``RIDGE`` (of the total
weight) on every harmonic. Where FreMEn adds periodic components to a mean (a weekday office's
empty nights and weekends need several of them), log-odds multiply: "daytime" and "weekday"
are one term each, and p stays in (0, 1) without clipping.

>>> import numpy as np
>>> t = np.arange(0, 14 * 96) * 900 * NS
>>> hour = (t // (3600 * NS)) % 24
>>> busy = ((hour >= 9) & (hour < 17)).astype(float)
>>> p = HarmonicLogit().fit(t, busy, np.ones(len(t))).predict(np.array([10, 22]) * 3600 * NS)
>>> bool(p[0] > 0.8 and p[1] < 0.2)
True
"""

from __future__ import annotations

import numpy as np
from scipy.special import expit

from harstream.errors import ParameterError
from harstream.observation import FloatArray, IntArray
from harstream.temporal.fremen import _phase, observed

NS = 1_000_000_000
DAY_S = 86_400
WEEK_S = 7 * DAY_S
DAY_K = 4  # harmonics of a day (periods 24, 12, 8, 6 h)
WEEK_K = 3  # harmonics of a week (7, 3.5, 2.3 days)
RIDGE = 1e-2  # of the total weight, on every harmonic
ITERATIONS = 50


class HarmonicLogit:
    """Logistic regression of a place's state on day and week harmonics (see the module);
    :meth:`fit` sets ``coef_`` (1 + 2·(day_k + week_k),)."""

    def __init__(self, *, day_k: int = DAY_K, week_k: int = WEEK_K, ridge: float = RIDGE) -> None:
        for name, v in (("day_k", day_k), ("week_k", week_k)):
            if not (isinstance(v, int) and v >= 0):
                raise ParameterError(f"{name} must be an integer >= 0, got {v!r}")
        if not (np.isfinite(ridge) and ridge > 0):
            raise ParameterError(f"ridge must be a finite number > 0, got {ridge!r}")
        self.day_k, self.week_k, self.ridge = day_k, week_k, ridge
        self.coef_ = np.zeros(1 + 2 * (day_k + week_k))

    def fit(self, t_ns: IntArray, state: FloatArray, weight: FloatArray) -> HarmonicLogit:
        """Fit on bins at UTC ns ``t_ns`` (their middles), their state (0..1) and weight
        (0: not observed, ignored). No observed bin: p is 0.5 everywhere."""
        t, y, w = observed(t_ns, state, weight)
        x = self._design(t)
        beta = np.zeros(x.shape[1])
        if not len(y):
            self.coef_ = beta
            return self
        penalty = np.full(len(beta), self.ridge * float(w.sum()))
        penalty[0] = 1e-9 * float(w.sum())  # the intercept: all but free
        for _ in range(ITERATIONS):  # Newton's method on the penalised log-likelihood
            p = expit(x @ beta)
            h = (x.T * (w * p * (1 - p))) @ x + np.diag(penalty)
            step = np.linalg.solve(h, x.T @ (w * (y - p)) - penalty * beta)
            beta = beta + step
            if float(np.abs(step).max()) < 1e-8:
                break
        self.coef_ = beta
        return self

    def predict(self, t_ns: IntArray) -> FloatArray:
        """The probability that the place is occupied at UTC ns ``t_ns``."""
        return np.asarray(expit(self._design(np.asarray(t_ns, np.int64)) @ self.coef_))

    def _design(self, t: IntArray) -> FloatArray:
        cols = [np.ones(len(t))]
        for period, n in ((DAY_S, self.day_k), (WEEK_S, self.week_k)):
            phase = _phase(t, period)
            for k in range(1, n + 1):
                cols += [np.cos(k * phase), np.sin(k * phase)]
        return np.column_stack(cols)
