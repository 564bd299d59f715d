"""The grid-hashed online density estimate that harstream uses (thesis Algorithm 1, streaming).

Positions are hashed into square cells of side ``sigma``. Each occupied cell keeps the Taylor
moments of its points about the cell centre ``c`` (the "improved fast Gauss transform" source
expansion). With a = (x - c)/sigma and b = (y - c)/sigma,

    exp(-|x - y|^2 / 2 sigma^2) = exp(-|a|^2/2) exp(-|b|^2/2) sum_{k,l} (a1 b1)^k/k! (a2 b2)^l/l!,

so a cell stores M[k, l] = sum_points w exp(-|b|^2/2) b1^k/k! b2^l/l! for k, l < p: p*p floats,
however many points fell into it. Insertion is O(p^2) per point, memory is O(cells), and two
states merge by adding moments cell by cell.

The density at x sums the cells within ``m`` cells of x's cell, with a rigorous error bound
(:mod:`harstream.density.expansion`): ``density`` picks ``m`` and the series order so that the
bound is at most ``tol`` times the largest density it returns (default 1e-6), and returns the
bound with the values.

Decay: with a half-life h (bag-time nanoseconds) a point inserted at t weighs 2^-((T - t)/h) at
time T. Moments are stored relative to a reference time and rescaled now and then, so decay costs
nothing per query; cells whose weight falls below ``prune_weight`` are dropped (their weight is
added to the error bound).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from harstream.density.expansion import Queries, cell_keys, gauss_powers, order_for, powers
from harstream.density.state import decay_factor, load_state, save_state
from harstream.errors import DensityError, ParameterError
from harstream.observation import FloatArray, IntArray

_MAX_CELL = (1 << 31) - 1
_RESCALE_AT = 64.0  # rescale stored moments once the decay factor reaches 2**64
_FORMAT = "harstream.grid-density/1"
_PARAMS = ("tol", "half_life_ns", "order", "prune_weight")  # besides sigma


@dataclass(frozen=True)
class DensityResult:
    """Densities at query points and a rigorous bound on their absolute error.

    Attributes:
        values: (N,) float64, estimated sum of weighted kernel values.
        bound: (N,) float64, |values - exact| <= bound (up to float rounding, ~1e-12 relative).
        radius_cells: how many cells around each query's cell were summed.
    """

    values: FloatArray
    bound: FloatArray
    radius_cells: int


class GridDensity:
    """Online, mergeable Gaussian density of 2-D positions, hashed into cells of side ``sigma``.

    Args:
        sigma: kernel width in metres (> 0).
        tol: error bound relative to the peak density that queries guarantee (default 1e-6).
        half_life_ns: bag-time half-life of a point's weight in nanoseconds; None = no decay.
        order: Taylor order per axis; derived from ``tol`` when omitted.
        prune_weight: with decay, cells lighter than this are forgotten.

    >>> g = GridDensity(0.5)
    >>> g.add(np.array([[0.0, 0.0], [0.3, 0.4], [0.1, 0.2]]))
    >>> g.density(np.array([[0.0, 0.0]]), exclude_self=True).values.round(6).tolist()
    [1.511368]
    """

    def __init__(
        self,
        sigma: float,
        *,
        tol: float = 1e-6,
        half_life_ns: int | None = None,
        order: int | None = None,
        prune_weight: float = 1e-9,
    ) -> None:
        if not (isinstance(sigma, int | float) and math.isfinite(sigma) and sigma > 0):
            raise ParameterError(f"sigma must be a finite number > 0, got {sigma!r}")
        if not 0 < tol < 1:
            raise ParameterError(f"tol must be in (0, 1), got {tol!r}")
        if half_life_ns is not None and half_life_ns <= 0:
            raise ParameterError(f"half_life_ns must be > 0, got {half_life_ns!r}")
        self.sigma = float(sigma)
        self.tol = float(tol)
        self.half_life_ns = None if half_life_ns is None else int(half_life_ns)
        self.order = order_for(tol) if order is None else int(order)
        self.prune_weight = float(prune_weight)
        self.count = 0  # positions inserted, ever
        self._index: dict[int, int] = {}
        self._cells = np.empty((0, 2), dtype=np.int64)
        self._moments = np.empty((0, self.order, self.order))
        self._weight = np.empty(0)
        self._size = 0
        self._t_ref = 0  # decay reference time (ns); stored weights are scaled by 2^((t - t_ref)/h)
        self._t_last: int | None = None
        self._dropped = 0.0  # weight forgotten by pruning, in stored units
        p = np.arange(self.order)
        self._inv_fact = np.exp(-np.array([math.lgamma(k + 1) for k in p]))

    # ------------------------------------------------------------------ state
    @property
    def n_cells(self) -> int:
        """Number of occupied cells (memory is proportional to it)."""
        return self._size

    @property
    def t_last_ns(self) -> int | None:
        """Latest bag time inserted (ns), or None."""
        return self._t_last

    def cells(self) -> tuple[IntArray, FloatArray]:
        """Occupied cells: (C, 2) int64 cell indices and (C,) weights at the latest time."""
        return self._cells[: self._size].copy(), self._weight[: self._size] * self._now_factor()

    def nbytes(self) -> int:
        """Bytes held by the state arrays."""
        return int(self._moments.nbytes + self._cells.nbytes + self._weight.nbytes)

    # ----------------------------------------------------------------- update
    def add(
        self,
        xy: npt.ArrayLike,
        t_ns: npt.ArrayLike | None = None,
        weights: npt.ArrayLike | None = None,
    ) -> None:
        """Insert a batch of positions.

        Args:
            xy: (N, 2) float64 metres, all finite.
            t_ns: (N,) int64 bag time; required when the state decays.
            weights: (N,) weights (1 when omitted).
        """
        pts = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        n = len(pts)
        if n == 0:
            return
        if not np.isfinite(pts).all():
            raise ParameterError("positions must be finite (pre-processing rejects the others)")
        w = np.ones(n) if weights is None else np.asarray(weights, np.float64).reshape(n).copy()
        if self.half_life_ns is not None:
            if t_ns is None:
                raise ParameterError("t_ns is required when the density decays")
            t = np.asarray(t_ns, dtype=np.int64).reshape(n)
            if self._t_last is None:
                self._t_ref = int(t.min())
            t_max = int(t.max())
            if (t_max - self._t_ref) / self.half_life_ns > _RESCALE_AT:
                self._rebase(t_max)
            w *= np.exp2((t - self._t_ref) / self.half_life_ns)
            self._t_last = t_max if self._t_last is None else max(self._t_last, t_max)
        elif t_ns is not None:
            t_max = int(np.max(t_ns))
            self._t_last = t_max if self._t_last is None else max(self._t_last, t_max)
        scaled = pts / self.sigma
        cell = np.floor(scaled)
        if np.abs(cell).max() > _MAX_CELL - 1:
            raise ParameterError("positions are too far from the origin for this sigma")
        cell = cell.astype(np.int64)
        keys = cell_keys(cell)
        uniq, first, inv = np.unique(keys, return_index=True, return_inverse=True)
        rows = self._rows_for(uniq, cell[first])
        self._accumulate(rows, inv, scaled - (cell + 0.5), w)
        self._weight[rows] += np.bincount(inv, weights=w, minlength=len(rows))
        self.count += n

    def _rows_for(self, keys: IntArray, cells: IntArray) -> IntArray:
        index = self._index
        start = self._size
        rows = np.fromiter(
            (index.setdefault(k, start + i) for i, k in enumerate(keys.tolist())),
            dtype=np.int64,
            count=len(keys),
        )
        new = rows >= start
        # setdefault hands out start+i with gaps; pack the new rows densely
        n_new = int(new.sum())
        if n_new:
            packed = start + np.arange(n_new)
            for k, r in zip(keys[new].tolist(), packed.tolist(), strict=True):
                index[k] = r
            rows[new] = packed
            self._grow(start + n_new)
            self._cells[packed] = cells[new]
            self._size = start + n_new
        return rows

    def _grow(self, size: int) -> None:
        cap = len(self._weight)
        if size <= cap:
            return
        new_cap = max(size, 2 * cap, 64)
        p = self.order
        moments = np.zeros((new_cap, p, p))
        moments[:cap] = self._moments
        cells = np.zeros((new_cap, 2), dtype=np.int64)
        cells[:cap] = self._cells
        weight = np.zeros(new_cap)
        weight[:cap] = self._weight
        self._moments, self._cells, self._weight = moments, cells, weight

    def _accumulate(self, rows: IntArray, inv: IntArray, b: FloatArray, w: FloatArray) -> None:
        """M[rows[inv[i]]] += w_i exp(-|b_i|^2/2) b1^k/k! b2^l/l!, vectorised.

        Points are sorted by cell and taken 64k at a time; within a chunk a cell with many
        points gets one GEMM (P1^T P2), the others share outer products summed by segment.
        """
        order = np.argsort(inv, kind="stable")
        p = self.order
        for c0 in range(0, len(order), 65536):
            sel = order[c0 : c0 + 65536]
            seg = inv[sel]
            starts = np.flatnonzero(np.r_[True, seg[1:] != seg[:-1]])
            ends = np.r_[starts[1:], len(seg)]
            p1 = powers(b[sel, 0], p)
            p1 *= (np.exp(-0.5 * (b[sel] ** 2).sum(axis=1)) * w[sel])[:, None] * self._inv_fact
            p2 = powers(b[sel, 1], p)
            p2 *= self._inv_fact
            big = (ends - starts) >= 64
            for a, e in zip(starts[big].tolist(), ends[big].tolist(), strict=True):
                self._moments[rows[seg[a]]] += p1[a:e].T @ p2[a:e]
            if big.all():
                continue
            small = np.flatnonzero(np.repeat(~big, ends - starts))
            for s0 in range(0, len(small), 8192):
                idx = small[s0 : s0 + 8192]
                part = seg[idx]
                outer = p1[idx, :, None] * p2[idx, None, :]
                first = np.flatnonzero(np.r_[True, part[1:] != part[:-1]])
                self._moments[rows[part[first]]] += np.add.reduceat(outer, first, axis=0)

    # ------------------------------------------------------------------ decay
    def _now_factor(self, at_ns: int | None = None) -> float:
        return decay_factor(
            self._t_last if at_ns is None else at_ns, self._t_ref, self.half_life_ns
        )

    def _rebase(self, t_new: int) -> None:
        """Move the reference time to ``t_new`` and forget cells that became negligible."""
        assert self.half_life_ns is not None
        f = float(np.exp2(-(t_new - self._t_ref) / self.half_life_ns))
        n = self._size
        self._moments[:n] *= f
        self._weight[:n] *= f
        self._dropped *= f
        self._t_ref = t_new
        light = self._weight[:n] < self.prune_weight
        if light.any():
            self._dropped += float(self._weight[:n][light].sum())
            self._keep_rows(np.flatnonzero(~light))

    def _keep_rows(self, keep: IntArray) -> None:
        self._moments = self._moments[keep].copy()
        self._cells = self._cells[keep].copy()
        self._weight = self._weight[keep].copy()
        self._size = len(keep)
        self._index = dict(zip(cell_keys(self._cells).tolist(), range(self._size), strict=True))

    # ------------------------------------------------------------------ query
    def density(
        self,
        xy: npt.ArrayLike,
        *,
        exclude_self: bool = False,
        t_ns: npt.ArrayLike | None = None,
        at_ns: int | None = None,
        radius_cells: int | None = None,
    ) -> DensityResult:
        """Density at query points, with a rigorous error bound.

        Args:
            xy: (N, 2) float64 metres.
            exclude_self: the queries are points already inserted (weight 1 each); leave their
                own kernel value out (Algorithm 1's j != i).
            t_ns: (N,) insertion times of the queries, needed with ``exclude_self`` and decay.
            at_ns: evaluate at this bag time (decaying states); default: the latest inserted.
            radius_cells: cells summed around each query's cell (full series order); default:
                radius and order are chosen so that the bound stays within ``tol`` times the
                peak of the returned values (checked, and widened if it is not).
        """
        pts = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        n = len(pts)
        if n == 0 or self._size == 0:
            return DensityResult(np.zeros(n), np.zeros(n), 0)
        if not np.isfinite(pts).all():
            raise ParameterError("query positions must be finite")
        factor = self._now_factor(at_ns)
        selfw = self._self_weight(n, t_ns, at_ns) if exclude_self else np.zeros(n)
        q = Queries(pts, self)

        def run(
            index: npt.NDArray[np.int64] | slice, m: int, p: int
        ) -> tuple[FloatArray, FloatArray]:
            raw = self._evaluate(pts[index], m, p)
            bound = q.bound(m, p)[q.target[index]] * factor
            return raw * factor - selfw[index], bound

        if radius_cells is not None:
            values, bound = run(slice(None), radius_cells, self.order)
            return DensityResult(values, bound, radius_cells)
        # a lower bound of the peak from the queries in the heaviest cells, evaluated exactly
        v, b = run(q.heaviest(64), 5, self.order)
        peak_lb = max(float((v - b).max()), 0.0)
        m, p = q.radius_and_order(self.tol * peak_lb / (2 * factor))
        while True:
            values, bound = run(slice(None), m, p)
            peak = float(values.max())
            worst = float(bound.max())
            if peak <= 0 or worst <= self.tol * max(peak - worst, 0.0) or m >= 12:
                return DensityResult(values, bound, m)
            m, p = m + 1, self.order

    def _self_weight(self, n: int, t_ns: npt.ArrayLike | None, at_ns: int | None) -> FloatArray:
        if self.half_life_ns is None:
            return np.ones(n)
        if t_ns is None:
            raise ParameterError("t_ns is required with exclude_self when the density decays")
        t_at = self._t_last if at_ns is None else at_ns
        assert t_at is not None
        t = np.asarray(t_ns, dtype=np.int64).reshape(n)
        return np.asarray(np.exp2(-(t_at - t) / self.half_life_ns))

    def _table(self) -> tuple[IntArray, IntArray]:
        """Stored cell keys sorted, and the row of each."""
        stored = cell_keys(self._cells[: self._size])
        by_key = np.argsort(stored)
        return stored[by_key], by_key

    def _evaluate(self, pts: FloatArray, m: int, p: int) -> FloatArray:
        """Raw (stored-unit) densities at queries: radius m cells, series order p <= order.

        Per query q in target cell (i, j), with a = offset from a neighbour's centre,
        density = sum W1[q, di, k] M[i + di, j + dj, k, l] W2[q, dj, l], W = exp(-a^2/2) a^k:
        a bilinear form with a (d p x d p) matrix per target cell. Target cells are taken
        row by row: one zero-filled strip S[di, k, column, l] per run of nearby target cells of
        a row holds the moments of every source cell they need, and each target cell's matrix
        is a strided view of it (columns j - m .. j + m), handed to BLAS without a copy.
        """
        d = 2 * m + 1
        dp = d * p
        offs = np.arange(-m, m + 1, dtype=np.float64)
        scaled = pts / self.sigma
        cell = np.floor(scaled).astype(np.int64)
        u = scaled - (cell + 0.5)
        order = np.lexsort((cell[:, 1], cell[:, 0]))
        cs = cell[order]
        cstart = np.flatnonzero(np.r_[True, (cs[1:] != cs[:-1]).any(axis=1)])
        cend = np.r_[cstart[1:], len(cs)]
        tcell = cs[cstart]
        brk = np.r_[True, (tcell[1:, 0] != tcell[:-1, 0]) | (np.diff(tcell[:, 1]) > d)]
        seg0 = np.flatnonzero(brk)
        seg1 = np.r_[seg0[1:], len(tcell)]
        stored = self._cells[: self._size]
        by_pos = np.lexsort((stored[:, 1], stored[:, 0]))
        srow, scol = stored[by_pos, 0], stored[by_pos, 1]
        moments = self._moments[: self._size, :p, :p]
        out = np.empty(len(pts))
        batch = 32768
        for s0, s1 in zip(seg0.tolist(), seg1.tolist(), strict=True):
            i = int(tcell[s0, 0])
            j0 = int(tcell[s0, 1]) - m
            width = int(tcell[s1 - 1, 1]) + m + 1 - j0
            lo, hi = np.searchsorted(srow, [i - m, i + m + 1])
            col = scol[lo:hi]
            use = (col >= j0) & (col < j0 + width)
            strip = np.zeros((d, p, width, p))
            strip[srow[lo:hi][use] - (i - m), :, col[use] - j0, :] = moments[by_pos[lo:hi][use]]
            flat = strip.reshape(dp, width * p)
            c = s0
            while c < s1:  # batches of whole target cells, about `batch` queries each
                c_last = c
                while c_last + 1 < s1 and cend[c_last + 1] - cstart[c] <= batch:
                    c_last += 1
                q0, q1 = int(cstart[c]), int(cend[c_last])
                for a0 in range(q0, q1, batch):  # one huge cell is cut into slices
                    qi = order[a0 : min(a0 + batch, q1)]
                    w1 = gauss_powers(u[qi, 0, None] - offs, p).reshape(len(qi), dp)
                    w2 = gauss_powers(u[qi, 1, None] - offs, p).reshape(len(qi), dp)
                    for t in range(c, c_last + 1):
                        a = max(int(cstart[t]), a0) - a0
                        b = min(int(cend[t]), a0 + len(qi)) - a0
                        if b <= a:
                            continue
                        jj = (int(tcell[t, 1]) - m - j0) * p
                        r = w1[a:b] @ flat[:, jj : jj + dp]
                        out[qi[a:b]] = np.einsum("qa,qa->q", r, w2[a:b])
                c = c_last + 1
        return out

    def _near_weight(
        self, tcells: IntArray, m: int, table: tuple[IntArray, IntArray]
    ) -> FloatArray:
        """(T,) weight (stored units) of the cells within m cells of each target cell."""
        weight = np.append(self._weight[: self._size], 0.0)
        out = np.empty(len(tcells))
        for c0 in range(0, len(tcells), 4096):
            rows = self._neighbour_rows(tcells[c0 : c0 + 4096], m, table)
            out[c0 : c0 + 4096] = weight[rows].sum(axis=1)
        return out

    def _neighbour_rows(
        self, tcells: IntArray, m: int, table: tuple[IntArray, IntArray]
    ) -> IntArray:
        """(T, d*d) rows of the cells around each target cell (index di*d + dj); empty cells
        point at the zero row ``self._size``."""
        offs = np.arange(-m, m + 1)
        d = len(offs)
        ni = np.broadcast_to(tcells[:, 0, None, None] + offs[None, :, None], (len(tcells), d, d))
        nj = np.broadcast_to(tcells[:, 1, None, None] + offs[None, None, :], (len(tcells), d, d))
        keys = cell_keys(np.stack([ni, nj], axis=-1)).reshape(len(tcells), d * d)
        sorted_keys, by_key = table
        pos = np.minimum(np.searchsorted(sorted_keys, keys), len(sorted_keys) - 1)
        return np.where(sorted_keys[pos] == keys, by_key[pos], self._size)

    # ------------------------------------------------------------ merge, I/O
    def _compatible(self, other: GridDensity) -> None:
        same = (self.sigma, self.order, self.half_life_ns) == (
            other.sigma,
            other.order,
            other.half_life_ns,
        )
        if not same:
            raise DensityError(
                "cannot merge density states with different sigma, order or half-life: "
                f"{(self.sigma, self.order, self.half_life_ns)} vs "
                f"{(other.sigma, other.order, other.half_life_ns)}"
            )

    def _params(self) -> dict[str, Any]:
        """What the constructor was given (copy, save and load pass it on)."""
        return {k: getattr(self, k) for k in _PARAMS}

    def copy(self) -> GridDensity:
        """An independent copy of this state."""
        out = GridDensity(self.sigma, **self._params())
        n = self._size
        out._index = dict(self._index)
        out._moments = self._moments[:n].copy()
        out._cells = self._cells[:n].copy()
        out._weight = self._weight[:n].copy()
        out._size = n
        out.count = self.count
        out._t_ref, out._t_last, out._dropped = self._t_ref, self._t_last, self._dropped
        return out

    def save(self, path: str | Path) -> None:
        """Write the state to an ``.npz`` file (no pickles)."""
        n = self._size
        meta = {"sigma": self.sigma, **self._params(), "count": self.count}
        meta.update(t_ref=self._t_ref, t_last=self._t_last, dropped=self._dropped)
        cells, moments, weight = self._cells[:n], self._moments[:n], self._weight[:n]
        save_state(path, _FORMAT, meta, cells=cells, moments=moments, weight=weight)

    @classmethod
    def load(cls, path: str | Path) -> GridDensity:
        """Read a state written by :meth:`save`."""
        names = ("cells", "moments", "weight")
        meta, (cells, moments, weight) = load_state(path, _FORMAT, "density state", names)
        out = cls(meta["sigma"], **{k: meta[k] for k in _PARAMS})
        if moments.shape[1:] != (out.order, out.order) or len(cells) != len(weight):
            raise DensityError(f"{path}: inconsistent density state arrays")
        out._cells, out._moments, out._weight = cells.astype(np.int64), moments, weight
        out._size = len(cells)
        out._index = dict(zip(cell_keys(out._cells).tolist(), range(out._size), strict=True))
        out.count = int(meta["count"])
        out._t_ref, out._t_last, out._dropped = meta["t_ref"], meta["t_last"], meta["dropped"]
        return out


def merge(a: GridDensity, b: GridDensity) -> GridDensity:
    """The state of both inputs' positions together (``a`` and ``b`` are not changed)."""
    a._compatible(b)
    out = a.copy()
    other = b.copy()
    if out.half_life_ns is not None:
        ref = max(out._t_ref, other._t_ref)
        out._rebase(ref)
        other._rebase(ref)
    rows = out._rows_for(cell_keys(other._cells[: other._size]), other._cells[: other._size])
    out._moments[rows] += other._moments[: other._size]
    out._weight[rows] += other._weight[: other._size]
    out._dropped += other._dropped
    out.count += other.count
    lasts = [t for t in (a._t_last, b._t_last) if t is not None]
    out._t_last = max(lasts) if lasts else None
    return out
