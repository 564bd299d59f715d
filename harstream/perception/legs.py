"""Laser leg detection (thesis 4.2): segments at range jumps, 7 features each, legs paired.

Everything is vectorised over a batch of scans: the valid points of all scans are concatenated,
split into segments where consecutive points are farther apart than ``jump`` (or a new scan
starts), and every per-segment sum is a ``reduceat``. The features (Arras et al., thesis 4.2):

0. jump distance from the preceding segment (its last point to this one's first; range_max if none)
1. jump distance to the succeeding segment
2. standard deviation: sqrt(sum |p - mean|^2 / (n - 1))
3. mean average deviation from the median: mean |p - median| (coordinate-wise median)
4. width: |first - last|
5. radius of the least-squares (Kasa) circle through the points (capped at 10 m)
6. circularity: sum (radius - |p - centre|)^2

and nine more (leg_tracker's spirit), since on real scans the seven do not tell a leg from a chair
leg: 7. points, 8. range of the centroid, 9. linearity (smallest variance of the points),
10. boundary length and 11. regularity (sum and std of the gaps between consecutive points),
12./13. range difference to the neighbouring points before and after (occlusion), 14. the smallest
range and 15. the spread of ranges; and two of context, since legs come in pairs: 16. the distance
to the nearest other leg-sized segment (narrower than 0.4 m) of the same scan (5 m if none) and
17. that segment's width.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from harstream.observation import FloatArray, IntArray
from harstream.sources.convert import Scan, directions

JUMP = 0.13  # metres between consecutive points that starts a new segment (leg_tracker's value)
MIN_POINTS = 3
MAX_RADIUS = 10.0
MAX_LEG_WIDTH = 1.0  # metres: labelled legs are at most 0.46 m wide end to end
THESIS_FEATURES = ("jump_prev", "jump_next", "std", "mad_median", "width", "radius", "circularity")
# leg_tracker-style additions: the thesis's 7 alone do not separate legs from furniture legs
EXTRA_FEATURES = (
    "n_points",
    "range",
    "linearity",
    "boundary_length",
    "boundary_regularity",
    "occlusion_prev",
    "occlusion_next",
    "range_min",
    "range_spread",
    "partner_distance",
    "partner_width",
)
PARTNER_WIDTH = 0.4  # metres: a segment this narrow may be the other leg
PARTNER_FAR = 5.0
PARTNER_WINDOW = 4  # segments either side, in scan order
# a segment scored this much under the leg threshold is a leg still when another such segment
# lies within PAIR_GAP of it in the same scan (a person's two legs: see leg_mask)
PAIR_MARGIN = 0.07
PAIR_GAP = 0.5  # metres, as pair_indices pairs legs
FEATURES = THESIS_FEATURES + EXTRA_FEATURES
# named subsets a model may be trained on (the ONNX model always takes all FEATURES): the jumps
# to the neighbouring segments describe the background behind a leg, not the leg (leg_tracker
# drops them for that reason)
_BACKGROUND = ("jump_prev", "jump_next")
DEFAULT_FEATURES = "all"
FEATURE_SETS = {
    "all": tuple(range(len(FEATURES))),
    "no-jumps": tuple(i for i, f in enumerate(FEATURES) if f not in _BACKGROUND),
    "no-jumps-occlusion": tuple(
        i
        for i, f in enumerate(FEATURES)
        if f not in (*_BACKGROUND, "occlusion_prev", "occlusion_next")
    ),
}


@dataclass(frozen=True)
class Segments:
    """Segments of a batch of scans, in scan order.

    Attributes:
        scan: (S,) index of the scan each segment belongs to (non-decreasing).
        centre: (S, 2) centroid of its points, laser frame, metres.
        features: (S, 18) float32, see the module docstring.
        n_points: (S,) points per segment.
    """

    scan: IntArray
    centre: FloatArray
    features: npt.NDArray[np.float32]
    n_points: IntArray

    def of_scan(self, n_scans: int) -> list[slice]:
        """The rows of each scan's segments (segments come in scan order)."""
        bounds = np.searchsorted(self.scan, np.arange(n_scans + 1)).tolist()
        return [slice(a, b) for a, b in itertools.pairwise(bounds)]


_NO_SEGMENTS = Segments(
    np.empty(0, np.int64),
    np.empty((0, 2)),
    np.empty((0, len(FEATURES)), np.float32),
    np.empty(0, np.int64),
)


def segment(
    scans: list[Scan],
    jump: float = JUMP,
    min_points: int = MIN_POINTS,
    range_max: float = 30.0,
    max_width: float | None = None,
) -> Segments:
    """Segments with at least ``min_points`` points of every scan, with their features.

    ``max_width`` (metres, end to end) drops wider segments before their features are
    computed: detection passes MAX_LEG_WIDTH, which no labelled leg comes near, so walls
    (most of a scan's points) cost nothing; training keeps every segment."""
    if not scans:
        return _NO_SEGMENTS
    pts, sid, rng_all = _points_of(scans)
    n = len(pts)
    if n == 0:
        return _NO_SEGMENTS
    step = np.hypot(*np.diff(pts, axis=0).T)
    new = np.r_[True, (step > jump) | (sid[1:] != sid[:-1])]
    start = np.flatnonzero(new)
    end = np.r_[start[1:], n]  # exclusive
    count = end - start
    # jumps to neighbouring segments of the same scan (before dropping small segments)
    first, last = pts[start], pts[end - 1]
    same_prev = np.r_[False, sid[start[1:]] == sid[start[:-1]]]
    same_next = np.r_[sid[start[:-1]] == sid[start[1:]], False]
    jump_prev = np.full(len(start), range_max)
    jump_next = np.full(len(start), range_max)
    jump_prev[same_prev] = np.hypot(*(first[same_prev] - last[np.flatnonzero(same_prev) - 1]).T)
    jump_next[same_next] = np.hypot(*(last[same_next] - first[np.flatnonzero(same_next) + 1]).T)
    occl_prev = np.zeros(len(start))
    occl_next = np.zeros(len(start))
    occl_prev[same_prev] = (
        rng_all[start[same_prev]] - rng_all[end[np.flatnonzero(same_prev) - 1] - 1]
    )
    occl_next[same_next] = (
        rng_all[end[same_next] - 1] - rng_all[start[np.flatnonzero(same_next) + 1]]
    )
    keep = count >= min_points
    rank = np.cumsum(keep) - 1  # order among the segments of enough points, before any gate
    if max_width is not None:
        keep &= np.hypot(*(first - last).T) <= max_width
    if not keep.any():
        return _NO_SEGMENTS
    rank = rank[keep]
    p = pts[np.repeat(keep, count)]
    rp = rng_all[np.repeat(keep, count)]
    start, end, count = start[keep], end[keep], count[keep]
    jump_prev, jump_next = jump_prev[keep], jump_next[keep]
    occl_prev, occl_next = occl_prev[keep], occl_next[keep]
    seg_of = np.repeat(np.arange(len(start)), count)
    offsets = np.r_[0, np.cumsum(count)[:-1]]
    cnt = count.astype(np.float64)
    mean = np.add.reduceat(p, offsets, axis=0) / cnt[:, None]
    d = p - mean[seg_of]
    std = np.sqrt(np.add.reduceat((d * d).sum(axis=1), offsets) / np.maximum(cnt - 1, 1))
    median = np.column_stack([_segment_median(p[:, c], seg_of, offsets, count) for c in (0, 1)])
    mad = np.add.reduceat(np.hypot(*(p - median[seg_of]).T), offsets) / cnt
    width = np.hypot(*(pts[start] - pts[end - 1]).T)
    radius, centre_c = _kasa(d, offsets, cnt)
    circ = np.add.reduceat((radius[seg_of] - np.hypot(*(d - centre_c[seg_of]).T)) ** 2, offsets)
    extra = _extra_features(p, rp, d, offsets, count, mean, occl_prev, occl_next)
    scan_of = sid[start]
    partner = _partners(mean, scan_of, width, rank)
    feats = np.column_stack([jump_prev, jump_next, std, mad, width, radius, circ, extra, partner])
    return Segments(scan_of, mean, feats.astype(np.float32), count)


def _partners(centre: FloatArray, scan: IntArray, width: FloatArray, rank: IntArray) -> FloatArray:
    """(S, 2): distance to the nearest leg-sized segment (narrower than PARTNER_WIDTH) among the
    PARTNER_WINDOW segments before and after in the same scan (segments come in bearing order,
    and a person's two legs are neighbours there), capped at PARTNER_FAR; and that segment's
    width (0 if none). ``rank``: each segment's place among all segments of enough points, so
    that dropping wide ones first (``max_width``, never leg-sized) changes nothing."""
    n = len(centre)
    best = np.full(n, PARTNER_FAR)
    best_w = np.zeros(n)
    cand = np.flatnonzero(width < PARTNER_WIDTH)
    if n == 0 or len(cand) == 0:
        return np.column_stack([best, best_w])
    me = np.arange(n)
    cand_rank = rank[cand]
    lo = np.searchsorted(cand_rank, rank - PARTNER_WINDOW)
    hi = np.searchsorted(cand_rank, rank + PARTNER_WINDOW, side="right")
    for k in range(2 * PARTNER_WINDOW + 1):
        at = lo + k
        ok = at < hi
        j = cand[np.minimum(at, len(cand) - 1)]
        ok &= (j != me) & (scan[j] == scan)
        d = np.hypot(*(centre[j] - centre).T)
        better = ok & (d < best)
        best[better] = d[better]
        best_w[better] = width[j[better]]
    return np.column_stack([best, best_w])


def _extra_features(
    p: FloatArray,
    rp: FloatArray,
    d: FloatArray,
    offsets: IntArray,
    count: IntArray,
    mean: FloatArray,
    occl_prev: FloatArray,
    occl_next: FloatArray,
) -> FloatArray:
    """(S, 9) EXTRA_FEATURES of segments (points p, their ranges rp, centred d)."""
    cnt = count.astype(np.float64)
    sxx = np.add.reduceat(d[:, 0] * d[:, 0], offsets)
    syy = np.add.reduceat(d[:, 1] * d[:, 1], offsets)
    sxy = np.add.reduceat(d[:, 0] * d[:, 1], offsets)
    linearity = 0.5 * ((sxx + syy) - np.sqrt((sxx - syy) ** 2 + 4 * sxy * sxy)) / cnt
    gaps = np.r_[np.hypot(*np.diff(p, axis=0).T), 0.0]
    gaps[offsets + count - 1] = 0.0  # the step out of a segment is not part of it
    n_gaps = np.maximum(cnt - 1, 1)
    boundary = np.add.reduceat(gaps, offsets)
    mean_gap = boundary / n_gaps
    regularity = np.sqrt(
        np.clip(np.add.reduceat(gaps * gaps, offsets) / n_gaps - mean_gap**2, 0, None)
    )
    rmin = np.minimum.reduceat(rp, offsets)
    rmax = np.maximum.reduceat(rp, offsets)
    return np.column_stack(
        [
            cnt,
            np.hypot(mean[:, 0], mean[:, 1]),
            linearity,
            boundary,
            regularity,
            occl_prev,
            occl_next,
            rmin,
            rmax - rmin,
        ]
    )


def _segment_median(
    v: FloatArray, seg_of: IntArray, offsets: IntArray, count: IntArray
) -> FloatArray:
    """Median of v within each segment: one sort of (segment * 1000 + v + 500) keys."""
    s = np.sort(seg_of * 1000.0 + (np.clip(v, -499.0, 499.0) + 500.0))
    s -= seg_of * 1000.0 + 500.0  # seg_of is sorted, so it lines up with the sorted keys
    lo = offsets + (count - 1) // 2
    hi = offsets + count // 2
    return np.asarray(0.5 * (s[lo] + s[hi]))


def _kasa(d: FloatArray, offsets: IntArray, cnt: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Least-squares circle per segment (points already centred): radius (S,), centre (S, 2)."""
    x, y = d[:, 0], d[:, 1]
    z = x * x + y * y

    def s(v: FloatArray) -> FloatArray:
        return np.asarray(np.add.reduceat(v, offsets))

    sxx, sxy, syy, sx, sy = s(x * x), s(x * y), s(y * y), s(x), s(y)
    a = np.column_stack([sxx, sxy, sx, sxy, syy, sy, sx, sy, cnt]).reshape(-1, 3, 3)
    b = -np.stack([s(x * z), s(y * z), s(z)], axis=-1)
    a = a + np.eye(3)[None] * 1e-12  # collinear points: a huge, capped radius instead of an error
    sol = np.linalg.solve(a, b[..., None])[..., 0]
    centre = -0.5 * sol[:, :2]
    r2 = (centre * centre).sum(axis=1) - sol[:, 2]  # |centre|^2 + mean z >= 0 (centred points)
    return np.sqrt(np.minimum(r2, MAX_RADIUS**2)), centre


def _points_of(scans: list[Scan]) -> tuple[FloatArray, IntArray, FloatArray]:
    """Valid points (laser frame), their scan index and range, for a (non-empty) batch of
    scans. Scans that share one beam layout (the usual case) are done in one go."""
    a0 = scans[0].angles
    if all(len(s.angles) == len(a0) for s in scans) and all(
        s.angles is a0 or np.array_equal(s.angles, a0) for s in scans
    ):
        r = np.stack([s.ranges for s in scans])
        ok = np.isfinite(r)
        rows, cols = np.nonzero(ok)
        rr = r[rows, cols]
        cos, sin = directions(a0)
        pts = np.column_stack([rr * cos[cols], rr * sin[cols]])
        return pts, rows, rr
    pts_list, sid_list, rng_list = [], [], []
    for k, s in enumerate(scans):
        ok = np.isfinite(s.ranges)
        pts_list.append(s.points[ok])
        sid_list.append(np.full(int(ok.sum()), k, dtype=np.int64))
        rng_list.append(s.ranges[ok])
    return np.concatenate(pts_list), np.concatenate(sid_list), np.concatenate(rng_list)


def leg_mask(
    scan: IntArray, centre: FloatArray, scores: FloatArray, threshold: float
) -> npt.NDArray[np.bool_]:
    """(S,) which segments of a batch (in scan order) are legs: those scored ``threshold`` or
    more, and those scored ``threshold`` - PAIR_MARGIN or more with another such segment of the
    same scan within PAIR_GAP metres (among PARTNER_WINDOW neighbours either side in scan
    order). Two leg-like segments side by side are a person more often than one alone: the
    legs of someone walking towards a moving robot score just under the threshold, both of
    them. PAIR_MARGIN 0.07 was chosen on leg_tracker_benchmarks' Moving Robot bag (0.05, 0.07,
    0.09, 0.11 and 0.19 tried: misses 101, 98, 98, 97 and 96 of 133, false people 10, 10, 10,
    17 and 35; none: 101 and 7), so that bag's figure is not held out for it. Only the
    world-frame tracker (``harstream run``, ``eval-people`` with TF) takes these legs, as it
    takes weak ones: in a moving laser's own frame furniture walks, and there they made false
    people 28 -> 41 on that bag (``harstream legs`` keeps the threshold alone)."""
    legs = scores >= threshold
    near = scores >= threshold - PAIR_MARGIN
    n = len(scores)
    paired = np.zeros(n, bool)
    for k in range(1, min(PARTNER_WINDOW, n - 1) + 1):
        hit = (scan[k:] == scan[:-k]) & near[k:] & near[:-k]
        hit &= np.hypot(*(centre[k:] - centre[:-k]).T) <= PAIR_GAP
        paired[k:] |= hit
        paired[:-k] |= hit
    return np.asarray(legs | paired)


def pair_legs(
    legs: FloatArray, scores: FloatArray, max_gap: float = 0.5, lone: bool = False
) -> tuple[FloatArray, FloatArray]:
    """People from leg candidates of one scan: nearest pairs closer than ``max_gap`` become a
    person at their midpoint (score = mean); with ``lone``, unpaired legs count as people too.

    Returns ((P, 2) positions, (P,) scores)."""
    people, sc, single, single_sc = split_legs(legs, scores, max_gap)
    if lone:
        return np.vstack([people, single]), np.r_[sc, single_sc]
    return people, sc


def split_legs(
    legs: FloatArray, scores: FloatArray, max_gap: float = 0.5
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Leg candidates of one scan as pairs (people at their midpoints, mean scores) and the
    legs left unpaired: ((P, 2), (P,), (L, 2), (L,))."""
    mid, sc, lone = split_pairs(legs, scores, pair_indices(legs, max_gap))
    return mid, sc, legs[lone].reshape(-1, 2), scores[lone]


def split_pairs(
    legs: FloatArray, scores: FloatArray, pairs: IntArray
) -> tuple[FloatArray, FloatArray, npt.NDArray[np.bool_]]:
    """The people of leg pairs (P, 2 indices): midpoints (P, 2), mean scores (P,), and which
    legs (L,) are in no pair."""
    lone = np.ones(len(legs), bool)
    lone[pairs.reshape(-1)] = False
    if len(pairs) == 0:
        return np.empty((0, 2)), np.empty(0), lone
    a, b = pairs[:, 0], pairs[:, 1]
    return (legs[a] + legs[b]) * 0.5, (scores[a] + scores[b]) * 0.5, lone


def pair_indices(legs: FloatArray, max_gap: float = 0.5) -> IntArray:
    """(P, 2) indices of the legs (L, 2) of one scan paired greedily, nearest first, while
    closer than ``max_gap`` metres."""
    n = len(legs)
    if n < 2:
        return np.empty((0, 2), np.int64)
    if n <= _FEW:
        return np.array(pair_list(legs.tolist(), max_gap), np.int64).reshape(-1, 2)
    d = np.hypot(*(legs[:, None, :] - legs[None, :, :]).transpose(2, 0, 1))
    d[np.tril_indices(n)] = np.inf  # each pair once (i < j); ties: the lower indices first
    used = np.zeros(n, dtype=bool)
    out: list[tuple[int, int]] = []
    for flat in np.argsort(d, axis=None, kind="stable").tolist():
        i, j = divmod(flat, n)
        if d[i, j] > max_gap:
            break
        if used[i] or used[j]:
            continue
        used[i] = used[j] = True
        out.append((i, j))
    return np.array(out, np.int64).reshape(-1, 2)


_FEW = 16  # legs in a scan up to which plain Python pairs them faster than numpy


def pair_list(legs: list[list[float]], max_gap: float = 0.5) -> list[tuple[int, int]]:
    """:func:`pair_indices` of a few legs given as [x, y] lists, in plain Python."""
    n = len(legs)
    near = sorted(
        (d, i, j)
        for i in range(n)
        for j in range(i + 1, n)
        if (d := math.hypot(legs[i][0] - legs[j][0], legs[i][1] - legs[j][1])) <= max_gap
    )
    used: set[int] = set()
    out = []
    for _, i, j in near:
        if i not in used and j not in used:
            used.update((i, j))
            out.append((i, j))
    return out
