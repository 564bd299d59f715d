"""From coverage and dwell grids to regions: the smoothed rate, the cells that pass, outlines.

With a Gaussian kernel K of width σ (K(0) = 1), at every observed cell c:

* observed(c) = Σ K·coverage / Σ K·[observed]: the seconds the neighbourhood was watched
  (a normalised convolution: walls and furniture, never observed, do not dilute it);
* dwell(c) = Σ K·dwell: person-seconds of dwell within about σ (a person staying exactly at c
  for the whole time counts 1 per second: rate 1);
* rate(c) = dwell / observed, and its lower credible bound (:mod:`harstream.presence.rate`:
  what was not seen of the time the sensors looked is what is uncertain).

Smoothing runs on the block of occupied tiles with a halo of 3σ (tile by tile where that block
would be mostly empty), so its cost and memory follow the occupied tiles.
A cell **passes** when its bound exceeds ``rate_min``, it was observed ``min_observed_s``, and
people there were mostly staying: dwell is at least ``DWELL_SHARE`` of the person-seconds of
dwell and transit within about σ. Where people are mostly seen walking it is a passage, however
often someone stops in it (a corridor chat, a queue at a door): on harstream's random floors
(tuning seeds) the corridor regions that passed the bound had 0.37-0.68 of dwell, the seats
0.93-1.00; ETH hotel's east tram-stop spot, where people wait while others walk past to the
tram, 0.72-0.75 (0.8 lost it).
A region grows from a group of passing cells over connected cells (8-neighbours) whose rate is
at least ``outline`` times the group's highest rate (shared with neighbouring groups by a
watershed): the decision is absolute, the outline relative to the place itself (so a desk's
region is desk-sized however busy it is, and one busy place never hides another). The outline
is the boundary of the region's cells. A region is kept when, over all its cells together,
dwell is at least ``REGION_SHARE`` of dwell and transit: a corridor spot where someone stopped
passes by itself, but the corridor around it, where people walked, is part of its region (in
heavy traffic on the dev seeds, every transit HAR was such a region; 0.6 dropped them all and
no place, on the tuning seeds too; 0.7 lost two places there).
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import gaussian_filter, label

from harstream.geometry.polygon import area
from harstream.observation import FloatArray, IntArray
from harstream.presence.rate import lower_bound
from harstream.presence.tiles import TILE, TileGrid

RASTER_CELLS = 1 << 22  # cells' components are labelled on a raster of their extent up to this
MIN_SUPPORT = 0.1  # share of a cell's kernel that must be observed for its rate to count
DWELL_SHARE = 0.7  # a place is where people mostly stay: dwell's share of dwell + transit
REGION_SHARE = 0.6  # ... and over a region's cells together, at least this (see above)


@dataclass(frozen=True)
class Field:
    """The smoothed grids on every observed cell (M of them).

    Attributes:
        cell: cell side (m).
        ij: (M, 2) int64 cell indices.
        observed: (M,) seconds observed (kernel-weighted over observed cells).
        dwell: (M,) kernel sum of dwell person-seconds.
        rate: (M,) dwell / observed.
        low: (M,) lower credible bound of the rate.
        share: (M,) dwell / (dwell + transit) of the kernel sums (1 without transit).
    """

    cell: float
    ij: IntArray
    observed: FloatArray
    dwell: FloatArray
    rate: FloatArray
    low: FloatArray
    share: FloatArray | None = None  # None: no transit known (every cell's share is 1)

    def centres(self, index: IntArray | None = None) -> FloatArray:
        """(M, 2) map-frame centres of the cells (or of those indexed)."""
        ij = self.ij if index is None else self.ij[index]
        return np.asarray((ij + 0.5) * self.cell)


def smooth(
    coverage: TileGrid,
    dwell: TileGrid,
    sigma: float,
    *,
    tau_s: float,
    credible: float,
    looked_s: float | None = None,
    transit: TileGrid | None = None,
) -> Field:
    """The rate field of the observed cells (see the module docstring); ``looked_s``: the
    seconds the sensors looked in all (None: endless), of which the bound knows a cell's share;
    ``transit``: the transit person-seconds (None: none)."""
    s = sigma / coverage.cell
    h = max(1, math.ceil(3.0 * s))
    norm = 2.0 * math.pi * s * s  # sum of the unnormalised kernel over the lattice
    parts: list[tuple[IntArray, FloatArray, FloatArray, FloatArray]] = []
    for i0, j0, w, hh, tiles in _blocks(coverage.tile_keys(), h):
        cov = coverage.window(i0, j0, w, hh)
        seen = (cov > 0).astype(np.float64)
        corners = [(ti * TILE - i0, tj * TILE - j0) for ti, tj in tiles]
        corners = [(a, b) for a, b in corners if seen[a : a + TILE, b : b + TILE].any()]
        if not corners:
            continue
        k_cov = gaussian_filter(cov, s, mode="constant", truncate=3.0)
        k_seen = gaussian_filter(seen, s, mode="constant", truncate=3.0)
        k_dwell = gaussian_filter(dwell.window(i0, j0, w, hh), s, mode="constant", truncate=3.0)
        k_transit = (
            np.zeros_like(k_dwell)
            if transit is None
            else gaussian_filter(transit.window(i0, j0, w, hh), s, mode="constant", truncate=3.0)
        )
        for a, b in corners:
            here = (slice(a, a + TILE), slice(b, b + TILE))
            ok = k_seen[here] >= MIN_SUPPORT
            r, c = np.nonzero(ok)
            ij = np.column_stack([r + (i0 + a), c + (j0 + b)]).astype(np.int64)
            d, tr = k_dwell[here][ok], k_transit[here][ok]
            share = np.where(d > 0, d / np.maximum(d + np.maximum(tr, 0.0), 1e-300), 1.0)
            parts.append((ij, k_cov[here][ok] / k_seen[here][ok], d * norm, share))
    if not parts:
        z = np.zeros(0)
        return Field(coverage.cell, np.zeros((0, 2), np.int64), z, z, z, z, z)
    ij = np.vstack([p[0] for p in parts])
    observed = np.concatenate([p[1] for p in parts])
    dw = np.maximum(np.concatenate([p[2] for p in parts]), 0.0)
    rate = dw / np.maximum(observed, 1e-12)
    low = lower_bound(dw, observed, looked_s=looked_s, tau_s=tau_s, credible=credible)
    share = np.concatenate([p[3] for p in parts])
    return Field(coverage.cell, ij, observed, dw, rate, low, share)


def _blocks(
    keys: list[tuple[int, int]], halo: int
) -> list[tuple[int, int, int, int, list[tuple[int, int]]]]:
    """Blocks of cells to smooth at once, (i0, j0, width, height, the tiles in it, in the
    grid's order), each with a ``halo`` of cells round its tiles: one block round every tile
    when that wastes little (a kernel's sums do not depend on how far the block reaches beyond
    it, so either way every cell's value is the same, to the bit), else one per tile."""
    if not keys:
        return []
    ti, tj = np.array(keys, np.int64).T
    lo_i, lo_j = int(ti.min()), int(tj.min())
    w = (int(ti.max()) - lo_i + 1) * TILE + 2 * halo
    hh = (int(tj.max()) - lo_j + 1) * TILE + 2 * halo
    if w * hh <= 2 * len(keys) * (TILE + 2 * halo) ** 2:
        return [(lo_i * TILE - halo, lo_j * TILE - halo, w, hh, keys)]
    size = TILE + 2 * halo
    return [(i * TILE - halo, j * TILE - halo, size, size, [(i, j)]) for i, j in keys]


def regions(f: Field, *, rate_min: float, min_observed_s: float, outline: float) -> list[IntArray]:
    """Indices into ``f`` of each region's cells, in order of their first cell.

    Every connected group of passing cells is a place with its own peak rate. Cells that could
    belong to a region (rate at least ``outline * rate_min``) are shared out among the places
    they connect to by flooding from each place downhill, highest rate first (a watershed), so
    that a quiet place next to a busy one keeps its own outline; each place then keeps its
    connected cells at ``outline`` times its own peak or more."""
    seed = passes(f, rate_min, min_observed_s)
    if not seed.any():
        return []
    cand = np.flatnonzero(f.rate >= outline * rate_min)
    out: list[IntArray] = []
    labels = components(f.ij[cand])
    for lab in np.unique(labels[seed[cand]]):
        comp = cand[labels == lab]
        places = components(f.ij[comp[seed[comp]]])
        owner = np.zeros(len(comp), np.int64)  # one place: all of the component is its own
        if places.max() > 0:
            owner = _watershed(f, comp, seed[comp], places)
        for k in range(int(places.max()) + 1):
            mine = comp[owner == k]
            peak = float(f.rate[mine[seed[mine]]].max())
            keep = mine[f.rate[mine] >= outline * peak]
            sub = components(f.ij[keep])
            out += [np.sort(keep[sub == s]) for s in np.unique(sub[seed[keep]])]
    out = [r for r in out if _region_share(f, r) >= REGION_SHARE]
    return sorted(out, key=lambda idx: (int(f.ij[idx[0], 0]), int(f.ij[idx[0], 1])))


def _region_share(f: Field, idx: IntArray) -> float:
    """Dwell's share of dwell + transit over a region's cells (1 without transit). Each cell's
    transit is dwell (1 - share) / share: every cell of a region has dwell (its rate is at
    least the outline's share of the peak), so its share is never 0."""
    if f.share is None:
        return 1.0
    d = f.dwell[idx]
    share = np.maximum(f.share[idx], 1e-9)
    return float(d.sum() / max(float((d / share).sum()), 1e-12))


def passes(f: Field, rate_min: float, min_observed_s: float) -> np.ndarray:
    """(M,) the cells that pass (see the module docstring)."""
    ok = (f.low > rate_min) & (f.observed >= min_observed_s)
    return ok if f.share is None else ok & (f.share >= DWELL_SHARE)


def _watershed(f: Field, comp: IntArray, is_seed: np.ndarray, places: IntArray) -> IntArray:
    """(C,) the place each cell of a component floods to, highest rate first (-1: none)."""
    where = {(int(i), int(j)): k for k, (i, j) in enumerate(f.ij[comp].tolist())}
    rate = f.rate[comp]
    owner = np.full(len(comp), -1, np.int64)
    owner[np.flatnonzero(is_seed)] = places
    heap: list[tuple[float, int, int]] = []

    def push_neighbours(k: int) -> None:
        i, j = f.ij[comp[k]]
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                n = where.get((int(i) + di, int(j) + dj))
                if n is not None and owner[n] < 0:
                    heapq.heappush(heap, (-float(rate[n]), n, int(owner[k])))

    for k in np.flatnonzero(owner >= 0).tolist():
        push_neighbours(k)
    while heap:
        _, n, place = heapq.heappop(heap)
        if owner[n] >= 0:
            continue
        owner[n] = place
        push_neighbours(n)
    return owner


def components(ij: IntArray) -> IntArray:
    """(M,) connected-component label of each cell (8-neighbourhood) of a set of cells, the
    components numbered in the order of their first cell in ``ij``."""
    n = len(ij)
    if n == 0:
        return np.zeros(0, np.int64)
    lo = ij.min(axis=0)
    span = ij.max(axis=0) - lo + 1
    if int(span[0]) * int(span[1]) > max(RASTER_CELLS, 64 * n):  # far apart: as a graph
        return _graph_components(ij)
    grid = np.zeros((int(span[0]), int(span[1])), bool)
    a, b = (ij - lo).T
    grid[a, b] = True
    raster, _ = label(grid, structure=np.ones((3, 3), bool))
    lab = raster[a, b]
    first = np.unique(lab, return_index=True)[1]  # renumber: by each one's first cell
    rank = np.empty(int(lab.max()) + 1, np.int64)
    rank[lab[np.sort(first)]] = np.arange(len(first))
    return np.asarray(rank[lab], np.int64)


def _graph_components(ij: IntArray) -> IntArray:
    """:func:`components` of cells spread far apart: a graph of 8-neighbours."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    n = len(ij)
    key = (ij[:, 0] << 32) + ij[:, 1]
    order = np.argsort(key)
    skey = key[order]
    rows, cols = [], []
    for di, dj in ((1, -1), (1, 0), (1, 1), (0, 1)):
        nk = key + (di << 32) + dj
        pos = np.minimum(np.searchsorted(skey, nk), n - 1)
        hit = skey[pos] == nk
        rows.append(np.flatnonzero(hit))
        cols.append(order[pos[hit]])
    r, c = np.concatenate(rows), np.concatenate(cols)
    graph = coo_matrix((np.ones(len(r)), (r, c)), shape=(n, n))
    return np.asarray(connected_components(graph, directed=False)[1], np.int64)


def outline(ij: IntArray, cell: float) -> FloatArray:
    """(K, 2) counter-clockwise outline (map-frame metres) of a connected set of cells: the
    cells' own boundary (its area is theirs; a notch stays a notch), the outer one if the set
    has holes. Where two cells touch only at a corner the outline passes through it."""
    cells = {(int(a), int(b)) for a, b in np.asarray(ij).tolist()}
    nxt: dict[tuple[int, int], list[tuple[int, int]]] = {}
    for i, j in cells:  # boundary edges with the cells on their left
        for (di, dj), a, b in _SIDES:
            if (i + di, j + dj) not in cells:
                start = (i + a[0], j + a[1])
                nxt.setdefault(start, []).append((i + b[0], j + b[1]))
    loops: list[list[tuple[int, int]]] = []
    while nxt:
        first = min(nxt)
        loop, here, heading = [first], first, (1, 0)
        while True:
            ends = nxt[here]
            # at a corner two cells share, turn right first: one loop round the 8-connected set
            end = min(ends, key=lambda e: _turn(heading, (e[0] - here[0], e[1] - here[1])))
            ends.remove(end)
            if not ends:
                del nxt[here]
            heading, here = (end[0] - here[0], end[1] - here[1]), end
            if here == first:
                break
            loop.append(here)
        loops.append(loop)
    best = max(loops, key=lambda lp: area(np.asarray(lp, np.float64)))
    pts = np.asarray(best, np.float64)
    keep = np.ones(len(pts), bool)  # drop vertices in the middle of straight runs
    prev, after = np.roll(pts, 1, axis=0), np.roll(pts, -1, axis=0)
    cross = (pts[:, 0] - prev[:, 0]) * (after[:, 1] - pts[:, 1]) - (pts[:, 1] - prev[:, 1]) * (
        after[:, 0] - pts[:, 0]
    )
    keep &= cross != 0
    return np.asarray(pts[keep] * cell)


# neighbour offset, and the side's start and end corners (counter-clockwise round the cell)
_SIDES = (
    ((0, -1), (0, 0), (1, 0)),
    ((1, 0), (1, 0), (1, 1)),
    ((0, 1), (1, 1), (0, 1)),
    ((-1, 0), (0, 1), (0, 0)),
)


def _turn(heading: tuple[int, int], step: tuple[int, int]) -> int:
    """0 for a right turn, 1 straight on, 2 left (3 back)."""
    cross = heading[0] * step[1] - heading[1] * step[0]
    if cross < 0:
        return 0
    if cross == 0:
        return 1 if heading == step else 3
    return 2
