"""When each cell was watched and used: seconds per cell per time bin, kept sparse, from which a
place's :class:`~harstream.temporal.series.BinSeries` is read once its outline is known.

A run does not know its HARs until the end (a watch never does: they change as it goes), so
what it keeps is per bin of wall-clock time (``bin_ns``, aligned on the Unix epoch like
:class:`BinSeries`):

* **observed**: seconds the sensors watched, per cell of ``observed_cell`` metres (1 m: a view
  is metres wide, so a coarse cell loses little), the mean over its fine cells;
* **dwell**: person-seconds of dwell, per cell of the presence grid (0.2 m: a desk's dwell must
  not be read as its neighbour's).

Only the cells a bin touched are held (a 20-minute patrol of a 1,000 m² floor at 5 m range: a
few hundred observed cells per bin, 16 bytes each; ``benchmarks/month.py``: about 100 kB a
patrolled day). Nothing decays: a series is the record,
whatever half-life the regions use. Two runs' bins add (:meth:`CellBins.merge`), and the sum
is the same as one object fed both.

>>> b = CellBins(cell=0.2, bin_ns=900 * NS)
>>> b.add_observed(0, 0, np.full((10, 10), 4.0), t_ns=10 * NS)  # 2 m x 2 m seen 4 s
>>> b.add_dwell(np.array([[0.5, 0.5]]), np.array([3.0]), np.array([20 * NS]))
>>> s = b.series(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]))
>>> s.first, s.observed_s.tolist(), s.dwell_s.tolist()
(0, [4.0], [3.0])
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

from harstream.errors import ParameterError
from harstream.geometry.polygon import centroid, contains
from harstream.observation import FloatArray, IntArray
from harstream.temporal.series import BIN_NS, NS, BinSeries

OBSERVED_CELL = 1.0  # metres: the side of a cell whose observed seconds a bin keeps
PENDING = 200_000  # rows added before they are summed into the kept table
PARTS = 32  # pending arrays joined (not summed) into one when there are this many
_OFF = 1 << 31


def _codes(i: IntArray, j: IntArray) -> IntArray:
    """One int64 per cell (i, j)."""
    return ((np.asarray(i, np.int64) + _OFF) << 32) | (np.asarray(j, np.int64) + _OFF)


class _Table:
    """Rows (bin, cell code, seconds), summed per (bin, code) once PENDING rows wait (so when
    it is summed depends on what was added, never on when it is read: a watch resumed from a
    snapshot sums as the run that never stopped). Kept rows are 16 bytes: int32 bin, int64
    code, float32 seconds."""

    def __init__(self) -> None:
        self.bin = np.zeros(0, np.int32)
        self.code = np.zeros(0, np.int64)
        self.value = np.zeros(0, np.float32)
        self._parts: list[tuple[IntArray, IntArray, FloatArray]] = []
        self._pending = 0

    def add(self, b: IntArray, code: IntArray, value: FloatArray) -> None:
        if len(code) == 0:
            return
        self._parts.append((np.broadcast_to(b, code.shape).astype(np.int32), code, value))
        self._pending += len(code)
        if self._pending >= PENDING:
            self.compact()
        elif len(self._parts) >= PARTS:  # a few arrays, not thousands, in a snapshot
            b, c, v = (np.concatenate(a) for a in zip(*self._parts, strict=True))
            self._parts = [(b, c, v)]

    def rows(self) -> tuple[IntArray, IntArray, FloatArray]:
        """Every row, kept and pending (bin, code, seconds; a (bin, code) may repeat)."""
        if not self._parts:
            return self.bin, self.code, self.value.astype(np.float64)
        return (
            np.concatenate([self.bin, *(p[0] for p in self._parts)]),
            np.concatenate([self.code, *(p[1] for p in self._parts)]),
            np.concatenate([self.value.astype(np.float64), *(p[2] for p in self._parts)]),
        )

    def compact(self) -> None:
        """Sum every pending row into the kept table (sorted by bin, then code)."""
        if not self._parts:
            return
        b, c, v = self.rows()
        self._parts, self._pending = [], 0
        if len(b) == 0:
            return
        order = np.lexsort((c, b))
        b, c, v = b[order], c[order], v[order]
        start = np.flatnonzero(np.r_[True, (b[1:] != b[:-1]) | (c[1:] != c[:-1])])
        self.bin, self.code = b[start], c[start]
        self.value = np.add.reduceat(v, start).astype(np.float32)

    def merged(self, other: _Table) -> _Table:
        out = _Table()
        for t in (self, other):
            t.compact()
            out._parts.append((t.bin, t.code, t.value))
        out.compact()
        return out

    def nbytes(self) -> int:
        pending = sum(p[0].nbytes + p[1].nbytes + p[2].nbytes for p in self._parts)
        return int(self.bin.nbytes + self.code.nbytes + self.value.nbytes + pending)


class CellBins:
    """Observed and dwell seconds per cell per bin (see the module docstring).

    Args:
        cell: the dwell cells' side (m): the presence grid's.
        bin_ns: the bins' length (ns).
        observed_cell: the observed cells' side (m), rounded to a whole number of ``cell``.
    """

    def __init__(
        self, cell: float, bin_ns: int = BIN_NS, observed_cell: float = OBSERVED_CELL
    ) -> None:
        if not (isinstance(bin_ns, int) and bin_ns > 0):
            raise ParameterError(f"bin_ns must be an integer > 0, got {bin_ns!r}")
        if not (math.isfinite(cell) and cell > 0):
            raise ParameterError(f"cell must be a finite number > 0, got {cell!r}")
        self.cell = float(cell)
        self.bin_ns = bin_ns
        self.factor = max(1, round(observed_cell / cell))  # fine cells per observed cell side
        self.observed = _Table()
        self.dwell = _Table()

    def add_observed(self, i0: int, j0: int, seconds: FloatArray, t_ns: int) -> None:
        """Fine cells (i0 + a, j0 + b) watched for ``seconds[a, b]``, at ``t_ns``."""
        a, b = np.nonzero(seconds > 0)
        if len(a) == 0:
            return
        k = self.factor
        code = _codes((i0 + a) // k, (j0 + b) // k)
        u, inv = np.unique(code, return_inverse=True)
        total = np.bincount(inv.reshape(-1), weights=seconds[a, b], minlength=len(u))
        self.observed.add(np.int64(t_ns // self.bin_ns), u, total / (k * k))

    def add_span(self, lo: FloatArray, hi: FloatArray, t0_ns: int, t1_ns: int) -> None:
        """Every cell of the box lo..hi (m) watched continuously from t0_ns to t1_ns (a fixed
        observer), each bin for its share of the span."""
        if t1_ns <= t0_ns:
            return
        c = self.cell * self.factor
        i0, j0 = np.floor(np.asarray(lo, np.float64) / c).astype(np.int64).tolist()
        i1, j1 = np.floor(np.asarray(hi, np.float64) / c).astype(np.int64).tolist()
        ii, jj = np.meshgrid(np.arange(i0, i1 + 1), np.arange(j0, j1 + 1), indexing="ij")
        code = np.sort(_codes(ii.reshape(-1), jj.reshape(-1)))
        for b in range(t0_ns // self.bin_ns, (t1_ns - 1) // self.bin_ns + 1):
            start, end = max(t0_ns, b * self.bin_ns), min(t1_ns, (b + 1) * self.bin_ns)
            self.observed.add(np.int64(b), code, np.full(len(code), (end - start) / NS))

    def add_dwell(self, xy: FloatArray, seconds: FloatArray, t_ns: IntArray) -> None:
        """Person-seconds of dwell at map positions (N, 2), at their times."""
        ij = np.floor(np.asarray(xy, np.float64) / self.cell).astype(np.int64)
        t = np.asarray(t_ns, np.int64)
        self.dwell.add(t // self.bin_ns, _codes(ij[:, 0], ij[:, 1]), np.asarray(seconds, float))

    def merge(self, other: CellBins) -> CellBins:
        """The sum of two runs' bins (same cells and bins; neither is changed)."""
        if (other.cell, other.bin_ns, other.factor) != (self.cell, self.bin_ns, self.factor):
            raise ParameterError("cannot add bins of different cells or lengths")
        out = CellBins(self.cell, self.bin_ns, self.cell * self.factor)
        out.observed = self.observed.merged(other.observed)
        out.dwell = self.dwell.merged(other.dwell)
        return out

    def nbytes(self) -> int:
        """Bytes held."""
        return self.observed.nbytes() + self.dwell.nbytes()

    def span(self) -> tuple[int, int] | None:
        """The first and last bin anything was added to (None: none)."""
        bins = np.concatenate([self.observed.rows()[0], self.dwell.rows()[0]])
        return (int(bins.min()), int(bins.max())) if len(bins) else None

    def series(self, outline: FloatArray) -> BinSeries:
        """The place inside ``outline`` (K, 2 map metres): per bin, its dwell person-seconds
        (dwell cells whose centre is inside) and the seconds it was watched (the observed
        cells' seconds, weighted by the share of the place's fine cells in each; the cell
        under its centroid when the outline holds no fine cell's centre)."""
        poly = np.asarray(outline, np.float64).reshape(-1, 2)
        fine = _inside(poly, self.cell)
        if len(fine) == 0:
            fine = np.floor(centroid(poly) / self.cell).astype(np.int64)[None, :]
        k = self.factor
        coarse, share = np.unique(_codes(fine[:, 0] // k, fine[:, 1] // k), return_counts=True)
        out = BinSeries(self.bin_ns)
        span = self.span()
        if span is None:
            return out
        first, last = span
        n = last - first + 1
        observed = np.zeros(n)
        b, code, value = self.observed.rows()
        rows = np.isin(code, coarse)
        weight = share[np.searchsorted(coarse, code[rows])] / len(fine)
        np.add.at(observed, b[rows] - first, value[rows] * weight)
        dwell = np.zeros(n)
        b, code, value = self.dwell.rows()
        rows = np.isin(code, _codes(fine[:, 0], fine[:, 1]))
        np.add.at(dwell, b[rows] - first, value[rows])
        return BinSeries(self.bin_ns, first, dwell, observed)


def _inside(poly: FloatArray, cell: float) -> npt.NDArray[np.int64]:
    """(M, 2) cells whose centre is inside the polygon."""
    lo = np.floor(poly.min(axis=0) / cell).astype(np.int64)
    hi = np.floor(poly.max(axis=0) / cell).astype(np.int64)
    ii, jj = np.meshgrid(np.arange(lo[0], hi[0] + 1), np.arange(lo[1], hi[1] + 1), indexing="ij")
    ij = np.column_stack([ii.reshape(-1), jj.reshape(-1)])
    return ij[contains(poly, (ij + 0.5) * cell)]


def series_json(bins: CellBins | None, hars: list[Any]) -> dict[str, Any] | None:
    """Each HAR's series as JSON-ready data (a run's summary): the bin length, and per HAR its
    first bin's start and the observed and dwell seconds of every bin from there (None
    without bins: the thesis method keeps none)."""
    if bins is None:
        return None
    out = []
    for h in hars:
        s = bins.series(h.polygon)
        out.append(
            {
                "id": h.id,
                "first_ns": int(s.first * s.bin_ns),
                "observed_s": np.round(s.observed_s, 3).tolist(),
                "dwell_s": np.round(s.dwell_s, 3).tolist(),
            }
        )
    return {"bin_s": bins.bin_ns // NS, "hars": out}
