"""Static clutter: a local occupancy grid of the returns that are not people.

Where segments that are not legs keep being seen (a chair's or a table's leg the classifier
sometimes takes for a leg), no person starts. Per cell of CLUTTER_CELL metres, in the tracker's
frame, two decaying counts (half-life CLUTTER_HALF_LIFE_S): sightings of segments that are not
legs, and of legs; a cell is clutter when its non-leg sightings are at least CLUTTER_MIN and at
least CLUTTER_SHARE of all its sightings.

It is leg_tracker's local occupancy grid with one difference. There a new track may start only
where the rays saw free space, so a person seated since before the robot came, in a cell no ray
ever crossed, would never start; here a cell blocks a track only when it is seen holding
something the classifier calls no leg, more often than a leg. The grid is the segments' (the
scan's leg-sized parts: the features saw them), not every beam's: on the Moving Robot benchmark
bag the beams within 0.15 m of a false person and of a true one came from as many scans (7-62
and 1-43 of 873), so walls and raw returns do not tell them apart.

The grid is dense and local: GRID_CELLS x GRID_CELLS cells (120 m a side) centred where a scan's
segments are (their median cell), moved when that middle leaves the grid's middle half — after
30 m of travel, not every scan of a long-range scanner — and what it leaves behind is forgotten,
as a robot's local map does; a sighting beyond the grid is not counted. A
sighting at bag time t is added as 2^((t - t0) / half-life) (t0: the grid's epoch), so one
multiplication by 2^(-(now - t0) / half-life) decays a count read back, and nothing decays the
grid as time passes; the epoch moves (every count rescaled) before the weights overflow.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from harstream.observation import FloatArray

NS = 1_000_000_000
CLUTTER_CELL = 0.15  # metres
CLUTTER_HALF_LIFE_S = 30.0
CLUTTER_MIN = 5.0  # non-leg sightings (decayed) that make a cell clutter ...
CLUTTER_SHARE = 0.5  # ... when they are at least this share of all sightings there
GRID_CELLS = 800  # a side of the local grid: 120 m
_REBASE = 600.0  # half-lives after the epoch at which the epoch moves (2^600 is far from inf)


class ClutterMap:
    """Decaying counts of non-leg and of leg sightings per cell of a local grid (a scan holds
    a handful of segments: plain Python beats numpy's per-call cost here)."""

    def __init__(self) -> None:
        self._counts = np.zeros((2, GRID_CELLS, GRID_CELLS))  # [non-leg, leg]
        self._flat = self._counts.reshape(-1)
        self._corner: tuple[int, int] | None = None  # global cell of the grid's [0, 0]
        self._epoch_s = 0.0
        self.moves = 0  # times the grid was placed (the first scan's included)

    def add(
        self, t_ns: int, legs: Sequence[Sequence[float]], others: Sequence[Sequence[float]]
    ) -> None:
        """One scan's legs and other segments (centres [x, y], the tracker's frame)."""
        cells = [
            (k, math.floor(x / CLUTTER_CELL), math.floor(y / CLUTTER_CELL))
            for k, pts in ((0, others), (1, legs))
            for x, y in pts
        ]
        if not cells:
            return
        t = t_ns / NS
        if self._corner is None:
            self._epoch_s = t
        elif (t - self._epoch_s) / CLUTTER_HALF_LIFE_S > _REBASE:
            self._counts *= 0.5 ** ((t - self._epoch_s) / CLUTTER_HALF_LIFE_S)
            self._epoch_s = t
        mid = (_median([c[1] for c in cells]), _median([c[2] for c in cells]))
        half = GRID_CELLS // 2
        if self._corner is None or any(
            abs(m - (c + half)) > half // 2 for m, c in zip(mid, self._corner, strict=True)
        ):  # the scan's middle left the grid's middle half: the grid moves, centred there
            self._move((mid[0] - half, mid[1] - half))
        assert self._corner is not None
        ci, cj = self._corner
        n, flat = GRID_CELLS, self._flat
        weight = 2.0 ** ((t - self._epoch_s) / CLUTTER_HALF_LIFE_S)
        for k, i, j in cells:  # a sighting beyond the grid is not counted
            i, j = i - ci, j - cj
            if 0 <= i < n and 0 <= j < n:
                flat[(k * n + i) * n + j] += weight

    def _move(self, corner: tuple[int, int]) -> None:
        """Put the grid's [0, 0] at the global cell ``corner``, keeping what both hold."""
        n = GRID_CELLS
        self.moves += 1
        if self._corner is None:  # the first scan: the grid is still empty
            self._corner = corner
            return
        moved = np.zeros(self._counts.shape)  # (calloc: pages touched only where written)
        di, dj = corner[0] - self._corner[0], corner[1] - self._corner[1]
        if abs(di) < n and abs(dj) < n:  # the overlap of the old grid and the new
            moved[:, max(0, -di) : n - max(0, di), max(0, -dj) : n - max(0, dj)] = self._counts[
                :, max(0, di) : n - max(0, -di), max(0, dj) : n - max(0, -dj)
            ]
        self._counts, self._flat, self._corner = moved, moved.reshape(-1), corner

    def at(self, xy: FloatArray, t_ns: int) -> npt.NDArray[np.bool_]:
        """(N,) which points lie on clutter at bag time ``t_ns``."""
        return np.array(self.on(np.asarray(xy, np.float64).reshape(-1, 2).tolist(), t_ns), bool)

    def on(self, pts: Sequence[Sequence[float]], t_ns: int) -> list[bool]:
        """:meth:`at` for a list of points, as a list (a scan's handful, in plain Python)."""
        if self._corner is None:
            return [False] * len(pts)
        ci, cj = self._corner
        n, flat = GRID_CELLS, self._flat
        decay = 0.5 ** ((t_ns / NS - self._epoch_s) / CLUTTER_HALF_LIFE_S)
        out = []
        for x, y in pts:
            i, j = math.floor(x / CLUTTER_CELL) - ci, math.floor(y / CLUTTER_CELL) - cj
            if 0 <= i < n and 0 <= j < n:
                non, leg = flat[i * n + j] * decay, flat[(n + i) * n + j] * decay
                out.append(non >= CLUTTER_MIN and non >= CLUTTER_SHARE * (non + leg))
            else:
                out.append(False)
        return out


def _median(v: list[int]) -> int:
    return sorted(v)[len(v) // 2]
