"""FreMEn: when a place is used, as a mean and a few periodic components, from observed bins only.

Frequency Map Enhancement (Krajník et al., "FreMEn: Frequency Map Enhancement for Long-Term
Mobile Robot Autonomy", T-RO 2017) models a state s(t) of a place — here: someone dwells in a
HAR during bin t — by its mean and the strongest components of its spectrum,

    p(t) = γ₀ + Σⱼ (aⱼ cos ωⱼt + bⱼ sin ωⱼt),   clipped to [0, 1],

over candidate frequencies ω_k = 2πk / WEEK, k = 1 .. ``harmonics``: a week and its harmonics,
which hold a day's (k = 7, 14, ...); the default 42 reaches periods of 4 hours. Only bins
someone watched count, each with its weight (the share of the bin that was watched): a bin
nobody watched is missing, not empty.

A robot patrols at some hours and not at others, so the observed bins are not spread evenly
over the periods, and over them the components are not orthogonal: FreMEn's spectrum (each
frequency's correlation with the state) then leaks one component into another, and a place
never watched at night gets whatever the day's leakage says. So the frequencies are chosen one
at a time, each the strongest of the spectrum of what the mean and the components chosen so far
leave unexplained, and after each choice the mean and every chosen component are refitted by
weighted least squares over the observed bins (orthogonal matching pursuit; a small ridge,
``RIDGE`` of the total weight, keeps a component the bins cannot pin near zero). On evenly
observed bins that is FreMEn's own estimate.

How many components: as many as the data bears, chosen by cross-validation over days (every
FOLDS-th day held out in turn; the order, 0 to MAX_ORDER, with the least weighted squared error
on the days held out), then refitted on every day. A desk used on weekdays 9-12 and 13-17:30
needs few components when a patrol looks at it 6 times a day and a dozen at 48 (the tests'
desk, seeds 0-4, 24 looks a day: a fixed 3 gave AUC 0.87, the chosen order 0.94).

>>> import numpy as np
>>> t = np.arange(0, 14 * 96) * 900 * NS  # two weeks of 15-minute bins
>>> hour = (t // (3600 * NS)) % 24
>>> busy = ((hour >= 9) & (hour < 17)).astype(float)  # someone there 9 to 5, every day
>>> model = Fremen().fit(t, busy, np.ones(len(t)))
>>> p = model.predict(np.array([10, 22]) * 3600 * NS)  # 10:00 and 22:00 on day 0
>>> bool(p[0] > 0.8 and p[1] < 0.2)
True
"""

from __future__ import annotations

import numpy as np

from harstream.errors import ParameterError
from harstream.observation import FloatArray, IntArray

NS = 1_000_000_000
WEEK_S = 7 * 86_400
HARMONICS = 42  # candidate frequencies k / week, k = 1..42: periods from a week down to 4 h
MAX_ORDER = 16  # periodic components at most (the order is chosen by cross-validation)
FOLDS = 4  # days held out in turn: day index modulo FOLDS
RIDGE = 1e-3  # of the total weight, on every component (not the mean)


class Fremen:
    """A FreMEn model of one place's state (see the module docstring).

    ``order``: the number of periodic components (None: chosen by cross-validation over days).
    Parameters are stored as given; :meth:`fit` sets ``mean_`` (γ₀), ``periods_s_`` (the chosen
    components' periods, in the order chosen) and ``coef_`` ((order, 2): each one's cosine and
    sine amplitudes)."""

    def __init__(
        self,
        *,
        order: int | None = None,
        harmonics: int = HARMONICS,
        period_s: float = WEEK_S,
        upper: float | None = 1.0,
    ) -> None:
        if order is not None and not (isinstance(order, int) and order >= 0):
            raise ParameterError(f"order must be an integer >= 0 or None, got {order!r}")
        if not (isinstance(harmonics, int) and harmonics >= 1):
            raise ParameterError(f"harmonics must be an integer >= 1, got {harmonics!r}")
        if not (np.isfinite(period_s) and period_s > 0):
            raise ParameterError(f"period_s must be a finite number > 0, got {period_s!r}")
        self.order, self.harmonics, self.period_s, self.upper = order, harmonics, period_s, upper
        self.mean_ = 0.0
        self.periods_s_ = np.zeros(0)
        self.coef_ = np.zeros((0, 2))
        self._k: list[int] = []  # the chosen harmonics of period_s

    def fit(self, t_ns: IntArray, state: FloatArray, weight: FloatArray) -> Fremen:
        """Fit on bins at bag times ``t_ns`` (their middles), their state (0..1: occupied, or a
        rate) and weight (0: not observed, ignored). No observed bin: the mean is 0."""
        t, y, w = observed(t_ns, state, weight)
        total = float(w.sum())
        if total <= 0:
            self.mean_, self.periods_s_, self.coef_ = 0.0, np.zeros(0), np.zeros((0, 2))
            self._k = []
            return self
        phase = _phase(t, self.period_s)  # (n,) radians of the base period, exactly reduced
        order = self.order if self.order is not None else self._cross_validated(t, phase, y, w)
        chosen, beta = _path(phase, y, w, min(order, self.harmonics), self.harmonics)[-1]
        self.mean_ = float(beta[0])
        self.periods_s_ = self.period_s / np.array(chosen, np.float64)
        self.coef_ = beta[1:].reshape(-1, 2)
        self._k = chosen
        return self

    def _cross_validated(self, t: IntArray, phase: FloatArray, y: FloatArray, w: FloatArray) -> int:
        """The order with the least weighted squared error on days held out (see the module)."""
        fold = (t // (86_400 * NS)) % FOLDS
        if len(np.unique(fold)) < 2:  # under two days: nothing to hold out
            return 0
        top = min(MAX_ORDER, self.harmonics)
        err = np.zeros(top + 1)
        for f in np.unique(fold).tolist():
            out = fold == f
            fits = _path(phase[~out], y[~out], w[~out], top, self.harmonics)
            for o, (ks, beta) in enumerate(fits):
                err[o] += float((w[out] * (_design(phase[out], ks) @ beta - y[out]) ** 2).sum())
            err[len(fits) :] = np.inf  # (a path that stopped early: nothing left to explain)
        return int(np.argmin(err))

    def predict(self, t_ns: IntArray) -> FloatArray:
        """The state at bag times ``t_ns``: the probability that the place is occupied (or the
        rate), clipped to [0, upper]."""
        phase = _phase(np.asarray(t_ns, np.int64), self.period_s)
        beta = np.concatenate([[self.mean_], self.coef_.reshape(-1)])
        p = _design(phase, self._k) @ beta
        return np.asarray(np.clip(p, 0.0, self.upper))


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


def _path(
    phase: FloatArray, y: FloatArray, w: FloatArray, order: int, harmonics: int
) -> list[tuple[list[int], FloatArray]]:
    """The fits of orders 0 .. ``order`` (fewer when nothing is left to explain): each the
    harmonics chosen so far and the refitted mean and amplitudes (see the module)."""
    total = float(w.sum())
    k_all = np.arange(1, harmonics + 1)
    angle = np.outer(phase, k_all)
    cos, sin = np.cos(angle), np.sin(angle)  # real: numpy's real @ complex is 1000x slower
    chosen: list[int] = []
    beta = np.array([float((w * y).sum() / total)])
    fits: list[tuple[list[int], FloatArray]] = [([], beta)]
    for _ in range(order):
        resid = y - _design(phase, chosen) @ beta
        wr = w * resid
        spectrum = np.hypot(wr @ cos, wr @ sin) / total
        spectrum[[k - 1 for k in chosen]] = -1.0
        k = int(k_all[int(np.argmax(spectrum))])
        if spectrum[k - 1] <= 1e-12:  # nothing left to explain
            break
        chosen = [*chosen, k]
        beta = _weighted_ridge(_design(phase, chosen), y, w, RIDGE * total)
        fits.append((chosen, beta))
    return fits


def _phase(t_ns: IntArray, period_s: float) -> FloatArray:
    """Radians of ``period_s`` at bag times (reduced in integer ns where the period is whole
    seconds: epoch-sized times keep their precision)."""
    if float(period_s).is_integer():
        p_ns = int(period_s) * NS
        return np.asarray((t_ns % p_ns) / p_ns * 2 * np.pi)
    return np.asarray(np.mod(t_ns / NS / period_s, 1.0) * 2 * np.pi)


def _design(phase: FloatArray, ks: list[int]) -> FloatArray:
    """Columns 1, cos kφ, sin kφ for each chosen harmonic k."""
    cols = [np.ones(len(phase))]
    for k in ks:
        cols += [np.cos(k * phase), np.sin(k * phase)]
    return np.column_stack(cols)


def _weighted_ridge(x: FloatArray, y: FloatArray, w: FloatArray, ridge: float) -> FloatArray:
    """Weighted least squares with a ridge on every column but the first (the mean)."""
    xtw = x.T * w
    a = xtw @ x
    a[np.arange(1, len(a)), np.arange(1, len(a))] += ridge
    return np.asarray(np.linalg.solve(a, xtw @ y))
