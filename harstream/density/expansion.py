"""The series and the error bound behind :class:`harstream.density.grid.GridDensity`.

A cell of side sigma stores the Taylor moments of its points about its centre; the density at x
sums the cells within ``m`` cells of x's cell. The error of that sum has a rigorous bound:

* truncating the series at order p costs at most tau_p = max_a (a b*)^p/p! exp(-(a - b*)^2/2)
  per point (b* = 1/sqrt(2), the half-diagonal; the bound holds for the square truncation too,
  since |a1 b1| + |a2 b2| <= |a| |b|), summed over the weight of the cells used;
* cells further than m cells away hold points at least m sigma away: at most exp(-m^2/2) each.
"""

from __future__ import annotations

import functools
import math
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from harstream.errors import ParameterError
from harstream.observation import FloatArray, IntArray

if TYPE_CHECKING:
    from harstream.density.grid import GridDensity

_HALF_DIAGONAL = math.sqrt(0.5)
_KEY_OFFSET = 1 << 31


@functools.cache
def taylor_error(order: int, b: float = _HALF_DIAGONAL) -> float:
    """Largest error one unit-weight point can add when the series stops at ``order``.

    max over a >= 0 of (a b)^p / p! * exp(-(a - b)^2 / 2), with |b| <= ``b`` (cell units).
    """
    a = np.linspace(0.0, 40.0, 40001)
    with np.errstate(divide="ignore"):
        log_f = order * np.log(a * b) - math.lgamma(order + 1) - 0.5 * (a - b) ** 2
    return float(np.exp(log_f.max()))


def order_for(tol: float, neighbourhood_cells: int = 13 * 13) -> int:
    """Smallest series order whose truncation error stays within ``tol`` times the peak.

    A cell of side sigma holds points within 1.42 sigma of each other, so a cell of weight W
    implies a density of at least (W - 1)/e: the weight of the cells used for one query is at most
    ``neighbourhood_cells * (e * peak + 1)``.  We ask for tau_p below ``tol / (3 e cells)``.
    """
    target = tol / (3.0 * math.e * neighbourhood_cells)
    for p in range(2, 40):
        if taylor_error(p) <= target:
            return p
    raise ParameterError(f"tol={tol} is too small to reach with a series of order < 40")


class Queries:
    """The target cells of a set of queries, and the error bound for a radius and order.

    For a query in target cell t, with W_m the weight within m cells of t, the error is at most
    W_m tau_p (series) + (W_{m+1} - W_m) exp(-m^2/2) + (W - W_{m+1}) exp(-(m+1)^2/2) (cells
    beyond m hold points at least m sigma away, beyond m+1 at least (m+1) sigma).
    """

    def __init__(self, pts: FloatArray, grid: GridDensity) -> None:
        cell = np.floor(pts / grid.sigma).astype(np.int64)
        _, first, self.target = np.unique(cell_keys(cell), return_index=True, return_inverse=True)
        self.cells = cell[first]
        self.grid = grid
        self.table = grid._table()
        self.total = float(grid._weight[: grid._size].sum()) + grid._dropped
        self._near: dict[int, FloatArray] = {}

    def near(self, m: int) -> FloatArray:
        if m not in self._near:
            self._near[m] = self.grid._near_weight(self.cells, m, self.table)
        return self._near[m]

    def bound(self, m: int, p: int) -> FloatArray:
        """(T,) error bound per target cell, stored units."""
        w_m, w_m1 = self.near(m), self.near(m + 1)
        return (
            w_m * taylor_error(p)
            + (w_m1 - w_m) * math.exp(-0.5 * m * m)
            + (self.total - w_m1) * math.exp(-0.5 * (m + 1) ** 2)
        )

    def radius_and_order(self, budget: float) -> tuple[int, int]:
        """Smallest radius, then order, whose bound stays within ``budget`` (stored units)."""
        full = self.grid.order
        if budget <= 0:
            return 6, full
        for m in range(3, 12):
            if float(self.bound(m, full).max()) <= budget:
                break
        for p in range(2, full + 1):
            if float(self.bound(m, p).max()) <= budget:
                return m, p
        return m, full

    def heaviest(self, k: int) -> npt.NDArray[np.int64]:
        """Indices of up to k queries in the heaviest target cells."""
        sorted_keys, by_key = self.table
        keys = cell_keys(self.cells)
        pos = np.minimum(np.searchsorted(sorted_keys, keys), len(sorted_keys) - 1)
        w = np.where(sorted_keys[pos] == keys, self.grid._weight[by_key[pos]], 0.0)[self.target]
        return np.asarray(np.argsort(-w, kind="stable")[:k], dtype=np.int64)


def powers(a: FloatArray, p: int) -> FloatArray:
    """(N, p) contiguous array of a^k for k < p."""
    out = np.empty((len(a), p))
    out[:, 0] = 1.0
    out[:, 1:] = a[:, None]
    return np.cumprod(out, axis=1, out=out)


def gauss_powers(a: FloatArray, p: int) -> FloatArray:
    """(..., p) array of exp(-a^2/2) * a^k for k < p (products, not pow: much faster)."""
    out = np.empty((p, *a.shape))  # contiguous per power, transposed once at the end
    out[0] = np.exp(-0.5 * a * a)
    for k in range(1, p):
        np.multiply(out[k - 1], a, out=out[k])
    return np.moveaxis(out, 0, -1)


def cell_keys(cell: IntArray) -> IntArray:
    """Hash (..., 2) int64 cell indices to one int64 key each."""
    c = np.asarray(cell, dtype=np.int64)
    return ((c[..., 0] + _KEY_OFFSET) << 32) | (c[..., 1] + _KEY_OFFSET)
