"""Coverage: which cells a sensor looked at, and for how long.

Each sensor message observes a region of the floor, as a polygon in the map frame:

* a **laser scan**: the laser's origin and, along each beam, the point it hit (a beam that hit
  something at 3 m did not see what lies behind it), cut at ``view_range``; a beam with no
  return saw free space up to ``view_range``, an invalid one saw nothing;
* a **camera frame** with depth: the camera's position and, per image column, the point at the
  depth seen at the camera's height (what hides the floor is not what hides a person), cut at
  ``view_range``; without depth the frustum up to ``view_range``;
* a **robot pose** for given positions: the part of a disc of ``view_range`` round the robot
  that the map's walls do not hide (a plain disc without a map), and a person-sized square
  round every valid position the message holds (what was seen was observed).

:class:`Coverage` rasterises the polygons onto the cells of a :class:`TileGrid` (a cell is
observed when OpenCV's fill of the polygon takes it: its centre inside, or within about half a
cell of the outline) and adds the seconds each message stands for; a view covers the same
cells whichever views it is drawn with. It also sums the seconds of every view, whatever it
covered: the time the sensors looked in all, of which a cell's coverage is its share (the
rate's bound, :mod:`harstream.presence.rate`).
"""

from __future__ import annotations

import math
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from harstream.geometry.occupancy import OccupancyMap
from harstream.geometry.placement import apply_planar, planar
from harstream.geometry.tf import Transform
from harstream.observation import FloatArray, IntArray
from harstream.presence.tiles import TileGrid
from harstream.sources.convert import Scan, directions
from harstream.temporal.cells import CellBins

DISC_RAYS = 180  # rays of a robot's view disc
CAMERA_COLUMNS = 4  # a camera view's polygon takes every 4th image column
FOOTPRINT = 0.25  # metres: half-side of the square round a detection that it proves observed
GROUP_CELLS = 256  # polygons of one batch are drawn together while they span at most this
_SHIFT = 4  # fractional bits of the vertices given to OpenCV
_ANGLES = np.linspace(0.0, 2 * math.pi, DISC_RAYS, endpoint=False)
_DIRECTIONS = np.column_stack([np.cos(_ANGLES), np.sin(_ANGLES)])  # the disc's rays


def beam_reach(
    ranges: FloatArray, no_return: npt.NDArray[np.bool_], view_range: float
) -> FloatArray:
    """(B,) metres each beam observed: up to its hit (NaN: an invalid beam, nothing), all of
    ``view_range`` for a beam with no return, never beyond ``view_range``."""
    r = np.asarray(ranges, np.float64)
    reach = np.where(np.isfinite(r), np.minimum(r, view_range), 0.0)
    if len(no_return) == len(r):
        reach[no_return] = view_range
    return reach


def fan(origin: FloatArray, far: FloatArray, full_circle: bool = False) -> FloatArray:
    """(K, 2) polygon a sensor at ``origin`` (2,) observed up to the points ``far`` (B, 2), in
    angle order (a 360-degree sensor's polygon is its far points alone)."""
    return np.asarray(far if full_circle else np.vstack([origin, far]), np.float64)


def scan_view(tr: Transform, scan: Scan, view_range: float) -> FloatArray:
    """The polygon (map frame) a LaserScan observed, its laser placed by ``tr``."""
    return scan_views([tr], [scan], view_range)[0]


def scan_views(trs: list[Transform], scans: list[Scan], view_range: float) -> list[FloatArray]:
    """:func:`scan_view` of many scans, those of one beam layout (one laser) at once."""
    out: list[FloatArray] = [np.zeros((0, 2))] * len(scans)
    layouts: dict[int, list[int]] = {}
    for k, s in enumerate(scans):
        layouts.setdefault(id(s.angles), []).append(k)
    for ks in layouts.values():
        angles = scans[ks[0]].angles
        r = np.stack([beam_reach(scans[k].ranges, scans[k].no_return, view_range) for k in ks])
        cos, sin = directions(angles)
        rot, at = planar([trs[k] for k in ks])
        far = np.stack(apply_planar(rot[:, None], at[:, None], r * cos, r * sin), axis=-1)
        if not (len(angles) > 1 and np.ptp(angles) >= 2 * math.pi - 1e-3):  # not a full circle
            far = np.concatenate([at[:, None, :], far], axis=1)
        for k, poly in zip(ks, far, strict=True):
            out[k] = poly
    return out


def camera_view(
    tr: Transform,
    K: FloatArray,
    width: int,
    depth_m: npt.NDArray[np.floating[Any]] | None,
    view_range: float,
) -> FloatArray:
    """The polygon (map frame) a camera frame observed, its optical frame placed by ``tr``: per
    every CAMERA_COLUMNS-th column, out to the depth seen at the camera's height (or to
    ``view_range`` without depth)."""
    if depth_m is not None:
        width = depth_m.shape[1]
    u = np.arange(0, width, CAMERA_COLUMNS, dtype=np.float64)
    if depth_m is not None:
        d = column_depths(depth_m, float(K[1, 2]), view_range)[u.astype(np.int64)]
    else:
        d = np.full(len(u), view_range)
    pts = np.column_stack([d * (u - K[0, 2]) / K[0, 0], np.zeros(len(u)), d])
    return fan(tr.translation[:2], tr.apply(pts)[:, :2])


def column_depths(
    depth_m: npt.NDArray[np.floating[Any]], cy: float, view_range: float, band: float = 0.1
) -> FloatArray:
    """(W,) per image column the farthest valid depth (m) in the rows within ``band`` of the
    image height around the principal point's row (what the camera sees at its own height),
    cut at ``view_range``; 0 where a column has no valid depth there."""
    h = depth_m.shape[0]
    r0 = max(int(cy - band * h), 0)
    r1 = min(int(cy + band * h) + 1, h)
    rows = np.asarray(depth_m[r0:r1], np.float64)
    rows = np.where(np.isfinite(rows) & (rows > 0), rows, 0.0)
    return np.minimum(rows.max(axis=0), view_range) if len(rows) else np.zeros(depth_m.shape[1])


def disc_reach(
    centre: FloatArray, view_range: float, occupancy: OccupancyMap | None = None
) -> FloatArray:
    """(DISC_RAYS,) how far a robot at ``centre`` sees along rays at 0, 2, 4, ... degrees (map
    frame) within ``view_range``: rays marched through the map stop at its first occupied cell."""
    reach = np.full(DISC_RAYS, view_range)
    if occupancy is not None:
        d = _DIRECTIONS
        step = occupancy.resolution
        s = np.arange(step, view_range + step / 2, step)
        pts = centre + d[:, None, :] * s[None, :, None]
        cells = occupancy.lookup(pts.reshape(-1, 2)).reshape(DISC_RAYS, len(s))
        hit = cells >= occupancy.occupied_threshold
        first = np.where(hit.any(axis=1), hit.argmax(axis=1), len(s) - 1)
        reach = s[first]
    return reach


def sector_polygon(
    centre: FloatArray, reach: FloatArray, rays: npt.NDArray[np.bool_]
) -> FloatArray:
    """(K, 2) the polygon of the rays (DISC_RAYS,) in view: their far points in angle order,
    the centre before each separate run of rays (all rays: the whole disc)."""
    far = centre + reach[:, None] * _DIRECTIONS
    if rays.all():
        return np.asarray(far)
    start = int(np.flatnonzero(rays & ~np.roll(rays, 1))[0])
    order = np.roll(np.arange(DISC_RAYS), -start)
    r = rays[order]
    sel = order[r]
    first = (r & ~np.roll(r, 1))[r]  # the rays that open a run
    out = np.empty((len(sel) + int(first.sum()), 2))
    at = np.arange(len(sel)) + np.cumsum(first)
    out[at] = far[sel]
    out[at[first] - 1] = centre
    return out


View = FloatArray | list[FloatArray]


def footprints(xy: FloatArray) -> list[FloatArray]:
    """Squares of FOOTPRINT round detections (N, 2): whoever was seen there was observed,
    whatever the map says about walls in between (glass, an open door, a map error)."""
    sq = FOOTPRINT * np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    return [np.asarray(p + sq) for p in np.asarray(xy, np.float64).reshape(-1, 2)]


def _filled(q: npt.NDArray[np.int32], value: float) -> tuple[int, int, FloatArray]:
    """A polygon's pixels: (row, column) of the first, and ``value`` where OpenCV fills it
    (vertices (K, 2) in fixed point, _SHIFT fractional bits). OpenCV rounds a span's ends to
    the nearest pixel, so it fills pixels up to half a pixel beyond the polygon: each polygon is
    drawn on a layer of its own extent and a pixel more (the batch's raster has more), so
    that a view covers the same cells whatever views it comes with (before, those beyond it
    counted only where another view of the batch had stretched the raster)."""
    c0, r0 = (int(q[:, 0].min()) >> _SHIFT) - 1, (int(q[:, 1].min()) >> _SHIFT) - 1
    c1, r1 = (int(q[:, 0].max()) >> _SHIFT) + 2, (int(q[:, 1].max()) >> _SHIFT) + 2
    layer = np.zeros((r1 - r0, c1 - c0))
    origin = np.array([c0 << _SHIFT, r0 << _SHIFT], np.int32)
    cv2.fillPoly(layer, [(q - origin).reshape(-1, 1, 2)], value, cv2.LINE_8, shift=_SHIFT)
    return r0, c0, layer


def _union(parts: list[tuple[int, int, FloatArray]]) -> tuple[int, int, FloatArray]:
    """Filled polygons (:func:`_filled`) as one layer: overlaps count once."""
    if len(parts) == 1:
        return parts[0]
    r0 = min(r for r, _, _ in parts)
    c0 = min(c for _, c, _ in parts)
    r1 = max(r + m.shape[0] for r, _, m in parts)
    c1 = max(c + m.shape[1] for _, c, m in parts)
    union = np.zeros((r1 - r0, c1 - c0))
    for r, c, m in parts:
        here = union[r - r0 : r - r0 + m.shape[0], c - c0 : c - c0 + m.shape[1]]
        np.maximum(here, m, out=here)
    return r0, c0, union


def _extent(p: FloatArray) -> tuple[float, float, float, float]:
    """(x min, y min, x max, y max) of (N, 2) points (a column at a time: numpy reduces the
    long axis of an (N, 2) array many times slower)."""
    x, y = p[:, 0], p[:, 1]
    return float(x.min()), float(y.min()), float(x.max()), float(y.max())


class Coverage:
    """Seconds observed per cell, from view polygons (see the module docstring), and the
    seconds looked in all (``looked``: every view's seconds, summed, observed or not, in one
    cell of a grid like ``grid``: it decays, merges and is saved the same way)."""

    def __init__(
        self, grid: TileGrid, looked: TileGrid | None = None, bins: CellBins | None = None
    ) -> None:
        self.grid = grid
        if looked is None:
            looked = TileGrid(grid.cell, half_life_ns=grid.half_life_ns)
        self.looked = looked
        self.bins = bins  # also, per time bin, the seconds each cell was watched
        self._discs: dict[tuple[int, int, float], FloatArray] = {}
        self._discs_map: OccupancyMap | None = None

    def __getstate__(self) -> dict[str, Any]:
        """A run's saved state holds the grids, not the ray-cast cache (made again as needed)."""
        return {
            "grid": self.grid,
            "looked": self.looked,
            "bins": self.bins,
            "_discs": {},
            "_discs_map": None,
        }

    @property
    def looked_s(self) -> float:
        """Seconds looked in all (decayed like the grid): the sensors' time, summed."""
        return self.looked.total()

    def look(self, seconds: FloatArray, t_ns: npt.ArrayLike) -> None:
        """Count views' seconds (> 0) as looked, at their bag times."""
        s = np.asarray(seconds, np.float64).reshape(-1)
        t = np.broadcast_to(np.asarray(t_ns, np.int64), s.shape)
        keep = s > 0
        if keep.any():
            self.looked.add_points(np.zeros((int(keep.sum()), 2)), s[keep], t[keep])

    def add(self, views: list[View], seconds: FloatArray, t_ns: IntArray) -> None:
        """Each view (a polygon, or a list of polygons: their union; map-frame metres) observed
        its cells for its seconds, at its bag time."""
        if not views:
            return
        if self.bins is not None:  # views of different time bins are drawn apart
            b = np.asarray(t_ns, np.int64) // self.bins.bin_ns
            if len(b) > 1 and b[0] != b[-1]:
                for part in np.split(np.arange(len(b)), np.flatnonzero(np.diff(b)) + 1):
                    idx = part.tolist()
                    at = np.asarray(t_ns)[part]
                    self.add([views[i] for i in idx], np.asarray(seconds)[part], at)
                return
        groups = [[v] if isinstance(v, np.ndarray) else list(v) for v in views]
        secs = np.asarray(seconds, np.float64)
        allp = np.vstack([p for g in groups for p in g]) / self.grid.cell
        x0, y0, x1, y1 = _extent(allp)
        if max(x1 - x0, y1 - y0) <= GROUP_CELLS:
            self._draw(groups, secs, int(np.max(t_ns)), allp)
            self.look(secs, int(np.max(t_ns)))
            return
        for g, s, t in zip(groups, secs.tolist(), np.asarray(t_ns).tolist(), strict=True):
            self._draw([g], np.array([s]), int(t), np.vstack(g) / self.grid.cell)
        self.look(secs, t_ns)

    def _draw(
        self, groups: list[list[FloatArray]], seconds: FloatArray, t_ns: int, allp: FloatArray
    ) -> None:
        """Rasterise the groups (their points ``allp`` in cell units) and add their seconds:
        each polygon drawn over its own extent (:func:`_filled`), then added to the batch's
        raster."""
        cell = self.grid.cell
        x0, y0, x1, y1 = _extent(allp)  # two cells of margin round it: see _filled
        i0, j0 = math.floor(x0) - 2, math.floor(y0) - 2
        i1, j1 = math.floor(x1) + 2, math.floor(y1) + 2
        acc = np.zeros((j1 - j0 + 1, i1 - i0 + 1))
        scale = float(1 << _SHIFT)
        offset = np.array([i0 + 0.5, j0 + 0.5])
        for g, s in zip(groups, seconds.tolist(), strict=True):
            if s <= 0:
                continue
            # pixel (col, row) = cell (i0 + col, j0 + row), its centre at integer coordinates
            px = [
                np.round((p / cell - offset) * scale).astype(np.int32).reshape(-1, 2)
                for p in g
                if len(p) >= 3
            ]
            if px:
                r0, c0, layer = _union([_filled(v, s) for v in px])
                acc[r0 : r0 + layer.shape[0], c0 : c0 + layer.shape[1]] += layer
        self.grid.add_raster(i0, j0, acc.T, t_ns)
        if self.bins is not None:
            self.bins.add_observed(i0, j0, acc.T, t_ns)

    def disc(
        self,
        centre: FloatArray,
        view_range: float,
        occupancy: OccupancyMap | None,
        rays: npt.NDArray[np.bool_] | None = None,
    ) -> FloatArray:
        """The view polygon of a robot at ``centre`` (from the centre of its cell; the map
        ray-cast is cached per cell and view range for one map), over the rays in view (None:
        all). The range is part of the key: a given detector's reach is learnt as it goes, and
        a robot parked in one cell would otherwise keep its first, shorter disc for good."""
        if occupancy is not self._discs_map or len(self._discs) > 100_000:
            self._discs, self._discs_map = {}, occupancy
        i, j = self.grid.cell_of(np.asarray(centre)[None, :])[0].tolist()
        c = (np.array([i, j], np.float64) + 0.5) * self.grid.cell
        key = (i, j, float(view_range))
        reach = self._discs.get(key)
        if reach is None:
            reach = self._discs[key] = disc_reach(c, view_range, occupancy)
        return sector_polygon(c, reach, np.ones(DISC_RAYS, bool) if rays is None else rays)
