"""How good a forecast of a place's occupancy is, on the bins someone watched, and two baselines.

* **Brier score**: the mean of (p - s)² over the observed bins (s: 1 occupied, 0 not); 0 is
  perfect, a constant 0.5 scores 0.25.
* **AUC**: the probability that a random occupied bin gets a higher p than a random empty one
  (ties count half; Mann-Whitney); NaN when the bins hold one kind only.
* Baselines a periodic model must beat: the **mean** (the share of observed bins that were
  occupied, for every bin) and **a week before** (the state of the same bin seven days earlier
  where it was observed, the mean where it was not).

>>> import numpy as np
>>> brier(np.array([1.0, 0.0]), np.array([1.0, 0.0])), auc(np.array([0.9, 0.1]), np.array([1, 0]))
(0.0, 1.0)
"""

from __future__ import annotations

import numpy as np

from harstream.observation import FloatArray, IntArray

NS = 1_000_000_000
WEEK_NS = 7 * 86_400 * NS


def brier(p: FloatArray, state: FloatArray) -> float:
    """Mean squared difference between forecasts and states (NaN with no bins)."""
    p, s = np.asarray(p, np.float64), np.asarray(state, np.float64)
    return float(np.mean((p - s) ** 2)) if len(p) else float("nan")


def auc(p: FloatArray, state: FloatArray) -> float:
    """Area under the ROC curve of forecasts ``p`` for binary ``state`` (ties count half)."""
    p, s = np.asarray(p, np.float64), np.asarray(state) > 0.5
    n_pos, n_neg = int(s.sum()), int((~s).sum())
    if n_pos == 0 or n_neg == 0:
        return float("nan")
    ranks = _average_ranks(p)
    return float((ranks[s].sum() - n_pos * (n_pos + 1) / 2) / (n_pos * n_neg))


def _average_ranks(x: FloatArray) -> FloatArray:
    """1-based ranks, ties sharing their mean rank (scipy's ``rankdata``, whose module costs a
    second to import in every process that forecasts)."""
    order = np.argsort(x, kind="stable")
    xs = x[order]
    new = np.r_[True, xs[1:] != xs[:-1]]
    group = np.cumsum(new) - 1
    starts = np.flatnonzero(new)
    ends = np.r_[starts[1:], len(xs)]
    mean_rank = (starts + 1 + ends) / 2.0  # ranks starts+1 .. ends
    ranks = np.empty(len(xs))
    ranks[order] = mean_rank[group]
    return ranks


def week_before(
    t_ns: IntArray, past_t_ns: IntArray, past_state: FloatArray, fallback: float
) -> FloatArray:
    """The state of the bin seven days before each of ``t_ns`` among the observed ``past_t_ns``
    (bin middles, the same grid), else ``fallback``."""
    t = np.asarray(t_ns, np.int64) - WEEK_NS
    past = np.asarray(past_t_ns, np.int64)
    order = np.argsort(past, kind="stable")
    past, state = past[order], np.asarray(past_state, np.float64)[order]
    i = np.minimum(np.searchsorted(past, t), max(len(past) - 1, 0))
    hit = (len(past) > 0) & (past[i] == t) if len(past) else np.zeros(len(t), bool)
    return np.where(hit, state[i] if len(past) else fallback, fallback)
