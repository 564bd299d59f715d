"""DBSCAN (thesis Algorithm 2) on a grid: scikit-learn's labels, without its neighbourhood lists.

Conventions follow ``sklearn.cluster.DBSCAN`` exactly:

* the Eps-neighbourhood is inclusive (distance <= eps) and ``min_pts`` counts the point itself
  (scikit-learn's ``min_samples``);
* clusters are numbered in the order of their lowest-index core point;
* a border point (not core, within eps of a core point) joins the lowest-numbered cluster among
  its core neighbours, which is where scikit-learn's index-order expansion puts it;
* noise is -1.

How: points are hashed into cells of side < eps/sqrt(2), so that two points of one cell are always
neighbours. A cell holding >= min_pts points is all core; only points of lighter cells need a
k-nearest query (k = min_pts), which also yields every neighbour of a non-core point. Core cells
are connected when some pair of their core points lies within eps; components of that cell graph
are the clusters. Memory is O(n), and time is near-linear for dense data, where scikit-learn keeps
every neighbourhood (O(n k) memory).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from harstream.errors import ParameterError
from harstream.observation import FloatArray, IntArray

if TYPE_CHECKING:
    from scipy.spatial import cKDTree

_SLACK = 1e-9  # relative: tree queries look slightly beyond eps, exact tests decide


@dataclass(frozen=True)
class DbscanResult:
    """Labels (N,) int64 (-1 = noise) and the (N,) core-point mask."""

    labels: IntArray
    core: npt.NDArray[np.bool_]

    @property
    def n_clusters(self) -> int:
        """Number of clusters."""
        return int(self.labels.max()) + 1 if len(self.labels) else 0


MAX_EPS = 1000.0  # metres: beyond any building
MAX_MIN_PTS = 1_000_000


def check_params(eps: float, min_pts: int) -> tuple[float, int]:
    """Validated (eps, min_pts), or a ParameterError naming the bad one."""
    if not (isinstance(eps, int | float) and math.isfinite(eps) and eps > 0):
        raise ParameterError(f"eps must be a finite number > 0, got {eps!r}")
    if not (isinstance(eps, int | float) and eps <= MAX_EPS):
        raise ParameterError(f"eps must be at most {MAX_EPS:g} m, got {eps!r}")
    if (
        isinstance(min_pts, bool)
        or not isinstance(min_pts, int | np.integer)
        or not 1 <= min_pts <= MAX_MIN_PTS
    ):
        raise ParameterError(
            f"min_pts must be an integer from 1 to {MAX_MIN_PTS:,}, got {min_pts!r}"
        )
    return float(eps), int(min_pts)


def dbscan(xy: FloatArray, eps: float, min_pts: int) -> DbscanResult:
    """Cluster (N, 2) positions (metres) with DBSCAN(eps, min_pts); see the module docstring.

    >>> dbscan(np.array([[0.0, 0], [1, 0], [2, 0], [9, 9]]), eps=1.0, min_pts=3).labels.tolist()
    [0, 0, 0, -1]
    """
    eps, min_pts = check_params(eps, min_pts)
    pts = np.ascontiguousarray(xy, dtype=np.float64).reshape(-1, 2)
    n = len(pts)
    if n == 0:
        return DbscanResult(np.empty(0, np.int64), np.zeros(0, bool))
    if not np.isfinite(pts).all():
        raise ParameterError("DBSCAN needs finite positions")
    eps2 = eps * eps
    side = eps / math.sqrt(2.0) * (1.0 - 1e-9)
    cell = np.floor((pts - pts.min(axis=0)) / side).astype(np.int64)
    key = cell[:, 0] * (int(cell[:, 1].max()) + 1) + cell[:, 1]
    ukey, cell_of, cell_count = np.unique(key, return_inverse=True, return_counts=True)
    core = cell_count[cell_of] >= min_pts

    from scipy.spatial import cKDTree  # scipy's trees and graphs: only when clustering

    tree = cKDTree(pts)
    light = np.flatnonzero(~core)
    border_nbrs = np.empty((0, min_pts), dtype=np.int64)
    border_idx = np.empty(0, dtype=np.int64)
    if len(light):
        within = _neighbours_within(tree, pts, light, eps, min_pts)
        counts = within.sum(axis=1)
        core[light] = counts >= min_pts
        noncore = counts < min_pts
        _, idx = tree.query(pts[light[noncore]], k=min_pts, distance_upper_bound=eps * (1 + _SLACK))
        idx = np.asarray(idx).reshape(-1, min_pts)
        border_nbrs = np.where(within[noncore], idx, n)
        border_idx = light[noncore]

    labels = np.full(n, -1, dtype=np.int64)
    core_idx = np.flatnonzero(core)
    if len(core_idx) == 0:
        return DbscanResult(labels, core)
    comp = _core_cell_components(pts, core, cell, cell_of, len(ukey), eps2)
    # number the clusters by their lowest core index, as scikit-learn does
    comp_of_core = comp[cell_of[core_idx]]
    first = np.full(comp.max() + 1, n, dtype=np.int64)
    np.minimum.at(first, comp_of_core, core_idx)
    used = np.flatnonzero(first < n)
    rank = np.empty(comp.max() + 1, dtype=np.int64)
    rank[used[np.argsort(first[used])]] = np.arange(len(used))
    labels[core_idx] = rank[comp_of_core]
    if len(border_idx):
        padded = np.append(labels, -1)
        nbr_core = np.append(core, False)[border_nbrs]
        cand = np.where(nbr_core, padded[border_nbrs], np.iinfo(np.int64).max)
        best = cand.min(axis=1)
        hit = best != np.iinfo(np.int64).max
        labels[border_idx[hit]] = best[hit]
    return DbscanResult(labels, core)


def _neighbours_within(
    tree: cKDTree, pts: FloatArray, rows: IntArray, eps: float, k: int
) -> npt.NDArray[np.bool_]:
    """(len(rows), k) mask: which of each row's k nearest lie within eps (exact d^2 test)."""
    dist, idx = tree.query(pts[rows], k=k, distance_upper_bound=eps * (1 + _SLACK))
    dist = np.asarray(dist).reshape(-1, k)
    idx = np.asarray(idx).reshape(-1, k)
    found = np.isfinite(dist)
    safe = np.where(found, idx, 0)
    d = pts[safe] - pts[rows][:, None, :]
    within = found & (d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1] <= eps * eps)
    # a k-th neighbour right at eps may hide an equally near one the tree ordered differently
    close = found[:, -1] & (np.abs(dist[:, -1] - eps) <= 4 * _SLACK * eps)
    for r in np.flatnonzero(close).tolist():
        ball = np.asarray(tree.query_ball_point(pts[rows[r]], eps * (1 + _SLACK)))
        dd = pts[ball] - pts[rows[r]]
        hits = int((dd[:, 0] * dd[:, 0] + dd[:, 1] * dd[:, 1] <= eps * eps).sum())
        within[r] = np.arange(k) < min(hits, k)
    return np.asarray(within, dtype=bool)


def _core_cell_components(
    pts: FloatArray,
    core: npt.NDArray[np.bool_],
    cell: IntArray,
    cell_of: IntArray,
    n_cells: int,
    eps2: float,
) -> IntArray:
    """Connected component of every cell, linking cells whose core points come within eps."""
    core_idx = np.flatnonzero(core)
    ccell = cell_of[core_idx]
    order = np.argsort(ccell, kind="stable")
    members = core_idx[order]
    cells_sorted = ccell[order]
    occupied = np.unique(cells_sorted)
    start = np.searchsorted(cells_sorted, occupied)
    stop = np.searchsorted(cells_sorted, occupied, side="right")
    ij = cell[members[start]]
    width = int(cell[:, 1].max()) + 3
    code = (ij[:, 0] + 2) * width + (ij[:, 1] + 2)
    # half of the 5 x 5 block: every unordered pair of cells that can hold points within eps
    offsets = [(di, dj) for di in range(0, 3) for dj in range(-2, 3) if (di, dj) > (0, 0)]
    pa, pb = [], []
    for di, dj in offsets:
        pos = np.searchsorted(code, code + di * width + dj)
        pos = np.minimum(pos, len(code) - 1)
        ok = code[pos] == code + di * width + dj
        pa.append(np.flatnonzero(ok))
        pb.append(pos[ok])
    a = np.concatenate(pa)
    b = np.concatenate(pb)
    size = stop - start
    parent = np.arange(len(occupied))

    def find(x: int) -> int:
        root = x
        while parent[root] != root:
            root = parent[root]
        while parent[x] != root:
            parent[x], x = root, parent[x]
        return root

    small = size[a] * size[b] <= 64
    linked = _linked_small(pts, members, start, size, a[small], b[small], eps2)
    for x, y in zip(a[small][linked].tolist(), b[small][linked].tolist(), strict=True):
        rx, ry = find(x), find(y)
        if rx != ry:
            parent[rx] = ry
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    trees: dict[int, cKDTree] = {}
    eps = math.sqrt(eps2)
    for x, y in zip(a[~small].tolist(), b[~small].tolist(), strict=True):
        rx, ry = find(x), find(y)
        if rx == ry:
            continue
        if size[x] > size[y]:
            x, y = y, x
        if y not in trees:
            trees[y] = cKDTree(pts[members[start[y] : stop[y]]])
        q = pts[members[start[x] : stop[x]]]
        dist, idx = trees[y].query(q, k=1, distance_upper_bound=eps * (1 + _SLACK))
        found = np.isfinite(dist)
        if not found.any():
            continue
        other = pts[members[start[y] : stop[y]]][idx[found]]
        d = other - q[found]
        if (d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] <= eps2).any() or _linked_exact(
            q[found], pts[members[start[y] : stop[y]]], eps2
        ):
            parent[rx] = ry
    roots = np.array([find(i) for i in range(len(occupied))], dtype=np.int64)
    graph = coo_matrix((np.ones(len(roots)), (np.arange(len(roots)), roots)), (len(roots),) * 2)
    _, comp_occ = connected_components(graph, directed=False)
    comp = np.full(n_cells, -1, dtype=np.int64)
    comp[occupied] = comp_occ
    return comp


def _linked_small(
    pts: FloatArray,
    members: IntArray,
    start: IntArray,
    size: IntArray,
    a: IntArray,
    b: IntArray,
    eps2: float,
) -> npt.NDArray[np.bool_]:
    """For cell pairs with few core points: does any pair lie within eps? (vectorised brute)"""
    if len(a) == 0:
        return np.zeros(0, dtype=bool)
    na, nb = size[a], size[b]
    combos = na * nb
    pair = np.repeat(np.arange(len(a)), combos)
    within = np.arange(len(pair)) - np.repeat(np.cumsum(combos) - combos, combos)
    ia = members[start[a][pair] + within // nb[pair]]
    ib = members[start[b][pair] + within % nb[pair]]
    d = pts[ia] - pts[ib]
    close = d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] <= eps2
    return np.asarray(np.logical_or.reduceat(close, np.cumsum(combos) - combos))


def _linked_exact(q: FloatArray, other: FloatArray, eps2: float) -> bool:
    """Rounding-proof fallback: brute force over the candidates the tree found near eps."""
    for s in range(0, len(q), 256):
        d = q[s : s + 256, None, :] - other[None, :, :]
        if (d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1] <= eps2).any():
            return True
    return False
