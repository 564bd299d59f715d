"""A sparse grid of per-cell sums: square cells hashed by tile, for coverage and presence.

Cells of side ``cell`` metres are grouped in tiles of ``TILE`` x ``TILE`` cells; a tile is a
dense float64 block that exists once anything touched one of its cells, found by hashing its
index (the density grid's idea, one level up: a ray-cast scan touches hundreds of neighbouring
cells at once, so whole blocks are the unit of storage). Hence:

* adding a raster (a scan's observed cells) or points is O(1) per cell, vectorised per tile;
* memory is O(occupied tiles), never O(extent): a second building 1 km away costs its tiles;
* two grids merge by adding tiles (the grid of two recordings is the sum of theirs);
* with a half-life h (bag-time ns), a value added at t weighs 2^-((T - t)/h) at time T. Values
  are stored relative to a reference time and rescaled now and then, so decay costs nothing per
  update; tiles whose values all fall below ``prune`` are dropped;
* ``save`` / ``load`` write ``.npz`` without pickles.

``reduce="min"`` or ``"max"`` keeps the smallest or largest value per cell instead of the sum
(int64 bag times: when a place was first and last seen); those grids do not decay and merge by
min / max.

Cell (i, j) covers x in [i c, (i + 1) c), y in [j c, (j + 1) c) in the map frame.

>>> g = TileGrid(0.5)
>>> g.add_points(np.array([[0.1, 0.1], [0.2, 0.3], [3.0, -1.0]]), np.array([1.0, 2.0, 5.0]))
>>> g.total(), g.n_tiles
(8.0, 2)
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from harstream.density.state import decay_factor, load_state, save_state
from harstream.errors import DensityError, ParameterError
from harstream.observation import FloatArray, IntArray

TILE = 32  # cells per tile side
_RESCALE_AT = 64.0  # rebase once the decay exponent reaches this many halvings
_MAX_TILE = 1 << 28
_FORMAT = "harstream.tile-grid/1"
Values = npt.NDArray[Any]  # float64 for sum grids, int64 for min / max grids
_FILL: dict[str, int | float] = {
    "sum": 0.0,
    "min": np.iinfo(np.int64).max,
    "max": np.iinfo(np.int64).min,
}


class TileGrid:
    """Sums per cell of side ``cell`` metres, in hashed dense tiles.

    Args:
        cell: cell side in metres (> 0).
        half_life_ns: bag-time half-life of what is added; None = no decay.
        prune: with decay, tiles whose largest value falls below this are forgotten.
        reduce: ``sum`` (float64), or ``min`` / ``max`` (int64, no decay).
    """

    def __init__(
        self,
        cell: float,
        *,
        half_life_ns: int | None = None,
        prune: float = 1e-6,
        reduce: str = "sum",
    ) -> None:
        if not (isinstance(cell, int | float) and math.isfinite(cell) and cell > 0):
            raise ParameterError(f"cell must be a finite number > 0, got {cell!r}")
        if half_life_ns is not None and half_life_ns <= 0:
            raise ParameterError(f"half_life_ns must be > 0, got {half_life_ns!r}")
        if reduce not in _FILL:
            raise ParameterError(f"reduce must be one of {', '.join(_FILL)}, got {reduce!r}")
        if reduce != "sum" and half_life_ns is not None:
            raise ParameterError("only a sum grid can decay")
        self.cell = float(cell)
        self.half_life_ns = None if half_life_ns is None else int(half_life_ns)
        self.prune = float(prune)
        self.reduce = reduce
        self._fill = _FILL[reduce]
        self._dtype = np.float64 if reduce == "sum" else np.int64
        self._index: dict[tuple[int, int], int] = {}
        self._data: Values = np.zeros((0, TILE, TILE), self._dtype)
        self._ij = np.zeros((0, 2), np.int64)
        self._t_ref: int | None = None  # stored values are in units of weight at t_ref
        self._t_last: int | None = None

    # ------------------------------------------------------------------ state
    @property
    def n_tiles(self) -> int:
        """Tiles held (memory is proportional to it: TILE * TILE * 8 bytes each)."""
        return len(self._index)

    @property
    def t_last_ns(self) -> int | None:
        """The latest bag time added (ns), or None."""
        return self._t_last

    def nbytes(self) -> int:
        """Bytes of the tile blocks."""
        return int(self.n_tiles * TILE * TILE * 8)

    def total(self) -> float:
        """Sum of every cell (at the latest time; sum grids)."""
        n = self.n_tiles
        return float(self._data[:n].sum()) * self._factor()

    def tile_keys(self) -> list[tuple[int, int]]:
        """The indices of the tiles held."""
        return list(self._index)

    def tiles(self) -> Iterator[tuple[tuple[int, int], Values]]:
        """(tile index, (TILE, TILE) values at the latest time) for every tile held."""
        for key, row in self._index.items():
            yield key, self._read(self._data[row])

    def values_at(self, ij: IntArray) -> Values:
        """(N,) values of cells (N, 2) (the empty value where no tile is held)."""
        cells = np.asarray(ij, np.int64).reshape(-1, 2)
        out = np.full(len(cells), self._fill, self._dtype)
        if len(cells) == 0:
            return out
        tile = np.floor_divide(cells, TILE)
        local = cells - tile * TILE
        codes, inverse = np.unique(_tile_code(tile), return_inverse=True)
        rows = np.array([self._index.get(k, -1) for k in _tile_keys(codes)], np.int64)
        r = rows[inverse.reshape(-1)]
        ok = r >= 0
        out[ok] = self._data[r[ok], local[ok, 0], local[ok, 1]]
        return self._read(out)

    def window(self, i0: int, j0: int, width: int, height: int) -> Values:
        """(width, height) dense block of cells [i0, i0 + width) x [j0, j0 + height)."""
        out = np.full((width, height), self._fill, self._dtype)
        for ti in range(i0 // TILE, (i0 + width - 1) // TILE + 1):
            for tj in range(j0 // TILE, (j0 + height - 1) // TILE + 1):
                row = self._index.get((ti, tj))
                if row is None:
                    continue
                a0, b0 = max(i0, ti * TILE), max(j0, tj * TILE)
                a1, b1 = min(i0 + width, (ti + 1) * TILE), min(j0 + height, (tj + 1) * TILE)
                out[a0 - i0 : a1 - i0, b0 - j0 : b1 - j0] = self._data[
                    row, a0 - ti * TILE : a1 - ti * TILE, b0 - tj * TILE : b1 - tj * TILE
                ]
        return self._read(out)

    # ----------------------------------------------------------------- update
    def cell_of(self, xy: FloatArray) -> IntArray:
        """(N, 2) cell indices of map-frame points (N, 2)."""
        c = np.floor(np.asarray(xy, np.float64).reshape(-1, 2) / self.cell)
        if len(c) and np.abs(c).max() >= _MAX_TILE * TILE:
            raise ParameterError("positions are too far from the origin for this grid")
        return c.astype(np.int64)

    def add_points(
        self, xy: FloatArray, weights: npt.ArrayLike, t_ns: npt.ArrayLike | None = None
    ) -> None:
        """Add each weight to the cell of its point (finite (N, 2) metres).

        With decay, ``t_ns`` (N,) says when each weight was added."""
        pts = np.asarray(xy, np.float64).reshape(-1, 2)
        if len(pts) == 0:
            return
        w: Values = np.asarray(weights, self._dtype).reshape(len(pts))
        if self.reduce == "sum":
            w = self._scaled(w, t_ns)
        self._scatter(self.cell_of(pts), w)

    def add_raster(self, i0: int, j0: int, values: FloatArray, t_ns: int | None = None) -> None:
        """Add a dense block (W, H) to cells [i0, i0 + W) x [j0, j0 + H) (at bag time t)."""
        if self.reduce != "sum":
            raise ParameterError("rasters add to sum grids only")
        v = np.asarray(values, np.float64)
        if v.size == 0:
            return
        scale = float(self._scaled(np.ones(1), None if t_ns is None else [t_ns])[0])
        w, h = v.shape
        for ti in range(i0 // TILE, (i0 + w - 1) // TILE + 1):
            for tj in range(j0 // TILE, (j0 + h - 1) // TILE + 1):
                a0, b0 = max(i0, ti * TILE), max(j0, tj * TILE)
                a1, b1 = min(i0 + w, (ti + 1) * TILE), min(j0 + h, (tj + 1) * TILE)
                part = v[a0 - i0 : a1 - i0, b0 - j0 : b1 - j0]
                if not part.any():
                    continue
                row = self._row((ti, tj))
                self._data[
                    row, a0 - ti * TILE : a1 - ti * TILE, b0 - tj * TILE : b1 - tj * TILE
                ] += part * scale

    def _scatter(self, cells: IntArray, w: Values) -> None:
        tile = np.floor_divide(cells, TILE)
        local = cells - tile * TILE
        codes, inverse = np.unique(_tile_code(tile), return_inverse=True)
        rows = np.array([self._row(k) for k in _tile_keys(codes)], np.int64)
        flat = (rows[inverse.reshape(-1)] * TILE + local[:, 0]) * TILE + local[:, 1]
        op = {"sum": np.add, "min": np.minimum, "max": np.maximum}[self.reduce]
        op.at(self._data.reshape(-1), flat, w)

    def _row(self, key: tuple[int, int]) -> int:
        row = self._index.get(key)
        if row is not None:
            return row
        row = len(self._index)
        if row == len(self._data):
            grown = np.full((max(8, 2 * row), TILE, TILE), self._fill, self._dtype)
            grown[:row] = self._data
            ij = np.zeros((len(grown), 2), np.int64)
            ij[:row] = self._ij
            self._data, self._ij = grown, ij
        self._index[key] = row
        self._ij[row] = key
        return row

    # ------------------------------------------------------------------ decay
    def _scaled(self, w: Values, t_ns: npt.ArrayLike | None) -> Values:
        """Weights in stored units (times 2^((t - t_ref) / h) with decay)."""
        if self.half_life_ns is None:
            if t_ns is not None and len(w):
                t_max = int(np.max(t_ns))
                self._t_last = t_max if self._t_last is None else max(self._t_last, t_max)
            return w
        if t_ns is None:
            raise ParameterError("t_ns is required when the grid decays")
        t = np.asarray(t_ns, np.int64).reshape(-1)
        if self._t_ref is None:
            self._t_ref = int(t.min())
        t_max = int(t.max())
        if (t_max - self._t_ref) / self.half_life_ns > _RESCALE_AT:
            self._rebase(t_max)
        self._t_last = t_max if self._t_last is None else max(self._t_last, t_max)
        return np.asarray(w * np.exp2((t - self._t_ref) / self.half_life_ns))

    def _read(self, block: Values) -> Values:
        """Stored values as of the latest time (decayed sum grids are rescaled)."""
        f = self._factor()
        return block if f == 1.0 else np.asarray(block * f)

    def _factor(self, at_ns: int | None = None) -> float:
        t = self._t_last if at_ns is None else at_ns
        return decay_factor(t, self._t_ref, self.half_life_ns)

    def _rebase(self, t_new: int) -> None:
        """Move the reference time to ``t_new``; forget tiles that became negligible."""
        f = self._factor(t_new)
        n = self.n_tiles
        self._data[:n] *= f
        self._t_ref = t_new
        keep = np.flatnonzero(self._data[:n].max(axis=(1, 2)) >= self.prune)
        if len(keep) < n:
            self._data = self._data[keep].copy()
            self._ij = self._ij[keep].copy()
            self._index = {(int(a), int(b)): k for k, (a, b) in enumerate(self._ij.tolist())}

    def decay_to(self, t_ns: int) -> None:
        """Age the grid to bag time ``t_ns`` (no data needed): values read later are as of t."""
        if self.half_life_ns is None:
            return
        if self._t_ref is None:
            self._t_ref = int(t_ns)
        self._t_last = int(t_ns) if self._t_last is None else max(self._t_last, int(t_ns))
        if (self._t_last - self._t_ref) / self.half_life_ns > _RESCALE_AT:
            self._rebase(self._t_last)

    # ------------------------------------------------------------ merge, I/O
    def copy(self) -> TileGrid:
        """An independent copy."""
        out = TileGrid(
            self.cell, half_life_ns=self.half_life_ns, prune=self.prune, reduce=self.reduce
        )
        n = self.n_tiles
        out._data, out._ij = self._data[:n].copy(), self._ij[:n].copy()
        out._index = dict(self._index)
        out._t_ref, out._t_last = self._t_ref, self._t_last
        return out

    def merge(self, other: TileGrid) -> TileGrid:
        """The grid of both (neither input changes): cell-wise sums."""
        mine = (self.cell, self.half_life_ns, self.reduce)
        theirs = (other.cell, other.half_life_ns, other.reduce)
        if mine != theirs:
            raise DensityError(
                f"cannot merge grids with different cells, half-lives or kinds: {mine} vs {theirs}"
            )
        out, b = self.copy(), other.copy()
        if out.half_life_ns is not None and out._t_ref is not None and b._t_ref is not None:
            ref = max(out._t_ref, b._t_ref)
            out._rebase(ref)
            b._rebase(ref)
        elif out._t_ref is None:
            out._t_ref = b._t_ref
        op = {"sum": np.add, "min": np.minimum, "max": np.maximum}[self.reduce]
        for key, row in b._index.items():
            k = out._row(key)
            out._data[k] = op(out._data[k], b._data[row])
        lasts = [t for t in (self._t_last, other._t_last) if t is not None]
        out._t_last = max(lasts) if lasts else None
        return out

    def save(self, path: str | Path) -> None:
        """Write the grid to an ``.npz`` file (no pickles)."""
        meta = {
            "cell": self.cell,
            "half_life_ns": self.half_life_ns,
            "prune": self.prune,
            "reduce": self.reduce,
            "t_ref": self._t_ref,
            "t_last": self._t_last,
        }
        n = self.n_tiles
        save_state(path, _FORMAT, meta, ij=self._ij[:n], data=self._data[:n])

    @classmethod
    def load(cls, path: str | Path) -> TileGrid:
        """Read a grid written by :meth:`save`."""
        meta, (ij, data) = load_state(path, _FORMAT, "grid", ("ij", "data"))
        ij = ij.astype(np.int64)
        if data.shape[1:] != (TILE, TILE) or ij.shape != (len(data), 2):
            raise DensityError(f"{path}: inconsistent grid arrays")
        out = cls(
            meta["cell"],
            half_life_ns=meta["half_life_ns"],
            prune=meta["prune"],
            reduce=meta.get("reduce", "sum"),
        )
        out._data, out._ij = data.astype(out._dtype), ij
        out._index = {(int(a), int(b)): k for k, (a, b) in enumerate(ij.tolist())}
        out._t_ref, out._t_last = meta["t_ref"], meta["t_last"]
        return out


def _tile_code(tile: IntArray) -> IntArray:
    """One int64 per tile index (N, 2) (|index| < _MAX_TILE), in the order of the indices: a
    1-D unique of them is many times faster than a unique of rows."""
    return np.asarray((tile[:, 0] + _MAX_TILE) * (4 * _MAX_TILE) + (tile[:, 1] + _MAX_TILE))


def _tile_keys(codes: IntArray) -> list[tuple[int, int]]:
    """The tile indices of codes from :func:`_tile_code`."""
    ti, tj = np.divmod(codes, 4 * _MAX_TILE)
    return list(zip((ti - _MAX_TILE).tolist(), (tj - _MAX_TILE).tolist(), strict=True))
