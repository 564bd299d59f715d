"""HAR ids and events, exactly: which event, at which time, for which HAR (and which other),
the areas at the growth threshold, noise among the labels, and the k-distance knee's values.
Written against the mutants ``make mutation`` found surviving in clustering/."""

from __future__ import annotations

import math

import numpy as np
import pytest

from harstream.clustering.eps import k_distances, knee_eps
from harstream.clustering.hars import GROWTH, HarTracker, build_hars
from harstream.errors import ParameterError

S = 10**9


def rect(x0: float, y0: float, x1: float, y1: float, n: int = 5) -> np.ndarray:
    """An n x n grid of points filling the rectangle: its convex hull is the rectangle."""
    gx, gy = np.meshgrid(np.linspace(x0, x1, n), np.linspace(y0, y1, n))
    return np.column_stack([gx.ravel(), gy.ravel()])


def clustering(*parts: tuple[int, np.ndarray], noise: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Points and labels of (label, points) parts, with ``noise`` points labelled -1 between
    every part."""
    xy, labels = [], []
    for k, (label, pts) in enumerate(parts):
        if noise:
            xy.append(np.full((noise, 2), 100.0 + k))
            labels.append(np.full(noise, -1))
        xy.append(pts)
        labels.append(np.full(len(pts), label))
    return np.concatenate(xy), np.concatenate(labels)


def step(tracker: HarTracker, t_s: int, *parts: tuple[int, np.ndarray], noise: int = 0):
    xy, labels = clustering(*parts, noise=noise)
    hars, events = tracker.update(xy, np.full(len(xy), t_s * S, np.int64), labels, t_s * S)
    return {h.id: h for h in hars}, [(e.t_ns // S, e.kind, e.har_id, e.other) for e in events]


def test_build_hars_with_noise_between_labels_out_of_order():
    a, b, c = rect(0, 0, 1, 2.5), rect(10, 0, 12, 1), np.array([[20.0, 20.0]])
    xy, labels = clustering((2, c), (0, a), (1, b), noise=3)
    t = np.arange(len(xy), dtype=np.int64)
    hars = build_hars(xy, t, labels)
    assert [h.id for h in hars] == [1, 2, 3]  # label + 1, in label order
    assert [h.n_positions for h in hars] == [25, 25, 1]
    assert [round(h.area_m2, 9) for h in hars[:2]] == [2.5, 2.0]
    assert hars[2].first_seen_ns == hars[2].last_seen_ns == 3  # the single point, after noise
    assert (hars[0].first_seen_ns, hars[0].last_seen_ns) == (7, 31)
    (one,) = build_hars(np.array([[1.0, 2.0]]), np.array([5]), np.array([0]))
    assert (one.id, one.n_positions, one.first_seen_ns) == (1, 1, 5)


def test_every_event_with_its_time_ids_and_other():
    tr = HarTracker()
    a, b, c = rect(0, 0, 1, 2.5), rect(10, 0, 11, 2.5), rect(20, 0, 21, 1)
    hars, ev = step(tr, 10, (1, b), (0, a), (2, c), noise=4)
    assert ev == [(10, "appeared", 1, None), (10, "appeared", 2, None), (10, "appeared", 3, None)]
    assert tr.label_ids == [1, 2, 3]
    # exactly GROWTH bigger and smaller: neither grew nor shrank; c is gone; labels swapped
    assert GROWTH == (3.0 - 2.5) / 2.5 and -GROWTH == (2.0 - 2.5) / 2.5
    hars, ev = step(tr, 20, (1, rect(0, 0, 1, 3.0)), (0, rect(10, 0, 11, 2.0)))
    assert ev == [(20, "vanished", 3, None)]
    assert tr.label_ids == [2, 1]
    assert hars[1].first_seen_ns == 10 * S and hars[2].first_seen_ns == 10 * S
    # a grows, b shrinks, a new cluster labelled 2 gets the next id (4), not label + 1
    hars, ev = step(
        tr, 30, (0, rect(0, 0, 1, 4.0)), (1, rect(10, 0, 11, 1.4)), (2, rect(40, 0, 41, 1))
    )
    assert ev == [(30, "grew", 1, None), (30, "shrank", 2, None), (30, "appeared", 4, None)]
    # c comes back where it was (its id and first time); a splits in two: the larger part
    # keeps a's id; b continues after the split part's skipped overlap
    upper, lower = rect(0, 2.2, 1, 4.0, n=6), rect(0, 0, 1, 1.8, n=5)
    hars, ev = step(
        tr, 40, (0, upper), (1, lower), (2, rect(10, 0, 11, 1.4, n=4)), (3, c), (4, hars[4].polygon)
    )
    assert ev == [
        (40, "shrank", 1, None),
        (40, "split", 5, 1),
        (40, "reappeared", 3, None),
    ]
    assert hars[3].first_seen_ns == 10 * S and hars[5].first_seen_ns == 40 * S
    assert tr.label_ids == [1, 5, 2, 3, 4]
    # b and the new one merge into one cluster (most of it in b): 4 merged into 2; the lower
    # part of a drifts, one point still inside its old outline: it keeps its id
    both = np.concatenate([rect(10, 0, 11, 1.4, n=4), rect(10, 1.5, 11, 1.6, n=2), hars[4].polygon])
    drifted = np.concatenate([rect(0.5, -1.8, 1.5, 0.0, n=5)[:-1], [[0.5, 0.0]]])
    hars, ev = step(tr, 50, (0, upper), (1, drifted), (2, both), (3, c))
    assert (50, "merged", 4, 2) in ev and (50, "vanished", 5, None) not in ev
    assert sorted(hars) == [1, 2, 3, 5]


def test_a_split_inside_a_vanished_region_is_a_split_not_a_return():
    tr = HarTracker()
    step(tr, 1, (0, rect(0, 0, 4, 1)), (1, rect(0, 3, 1, 4)))
    step(tr, 2, (0, rect(0, 0, 4, 1)))  # the upper one vanishes
    # the lower one splits; its split part lies inside the vanished one's outline too
    part = np.concatenate([rect(0, 0, 1, 1, n=2), rect(0.2, 3.2, 0.8, 3.8, n=3)])
    _, ev = step(tr, 3, (0, rect(1.5, 0, 4, 1)), (1, part))
    assert ev == [(3, "shrank", 1, None), (3, "split", 3, 1)]


def test_returning_needs_a_point_inside_and_takes_the_first_of_equals():
    tr = HarTracker()
    step(tr, 1, (0, rect(0, 0, 1, 1)), (1, rect(5, 0, 6, 1)), (2, rect(9, 0, 10, 1)))
    step(tr, 2, (0, rect(9, 0, 10, 1)))  # 1 and 2 vanish, in that order
    # a cluster with one point in each vanished region: the first vanished comes back
    _, ev = step(tr, 3, (0, rect(9, 0, 10, 1)), (1, np.array([[0.5, 0.5], [5.5, 0.5], [3, 3]])))
    assert ev == [(3, "reappeared", 1, None)]
    # a cluster with one point inside the other vanished region: it comes back too
    _, ev = step(tr, 4, (0, rect(9, 0, 10, 1)), (1, np.array([[5.5, 0.5], [7.0, 3.0]])))
    assert (4, "reappeared", 2, None) in ev
    # nothing vanished holds these: a new HAR
    tr2 = HarTracker()
    step(tr2, 1, (0, rect(0, 0, 1, 1)), (1, rect(5, 0, 6, 1)))
    step(tr2, 2, (0, rect(5, 0, 6, 1)))
    _, ev = step(tr2, 3, (0, rect(5, 0, 6, 1)), (1, rect(20, 20, 21, 21)))
    assert ev == [(3, "appeared", 3, None)]


def test_a_region_below_one_square_metre_grows_by_its_own_area():
    tr = HarTracker()
    step(tr, 1, (0, rect(0, 0, 0.5, 0.5)))  # 0.25 m²
    _, ev = step(tr, 2, (0, rect(0, 0, 0.5, 0.6)))  # 0.30 m²: +20 % is not growth, +20.0...1 is
    assert ev == []
    _, ev = step(tr, 3, (0, rect(0, 0, 0.5, 0.8)))  # 0.40 m²: +33 %
    assert ev == [(3, "grew", 1, None)]


def test_k_distances_are_to_the_kth_point_counting_itself():
    xy = np.column_stack([[0.0, 1.0, 3.0, 6.0, 10.0], np.zeros(5)])
    assert k_distances(xy, 3).tolist() == [2.0, 3.0, 3.0, 4.0, 7.0]
    assert k_distances(xy, 2).tolist() == [1.0, 1.0, 2.0, 3.0, 4.0]
    assert len(k_distances(xy[:4], 3)) == 4  # min_pts + 1 points are enough
    with pytest.raises(ParameterError, match="more than min_pts=3 positions"):
        k_distances(xy[:3], 3)
    with pytest.raises(ParameterError, match="min_pts=4"):
        k_distances(xy[:4], 4)


def _kneedle(d: np.ndarray) -> float:
    """The rule written out independently: farthest below the chord, axes scaled to [0, 1]."""
    n = len(d)
    best, at = -np.inf, 0
    for k in range(n):
        gap = k / (n - 1) - (d[k] - d.min()) / (d.max() - d.min())
        if gap > best:
            best, at = gap, k
    return float(d[at])


def test_knee_eps_is_the_kneedle_point(rng):
    xy = np.concatenate([rng.normal(0, 0.3, (200, 2)), rng.uniform(-8, 8, (40, 2))])
    d = k_distances(xy, 4)
    assert knee_eps(xy, 4) == _kneedle(d)
    assert 0 < knee_eps(xy, 4) < d[-2]


def test_knee_eps_at_a_zero_distance_takes_the_smallest_positive_one():
    pile = np.zeros((50, 2))  # many positions at one spot: k-distance 0 up to the knee
    rest = np.column_stack([[0.1, 0.25, 0.45, 0.7, 0.95], np.zeros(5)])
    xy = np.concatenate([pile, rest])
    d = k_distances(xy, 3)
    positive = d[d > 0]
    assert _kneedle(d) == 0.0 and positive[0] < positive[1] < 1
    assert knee_eps(xy, 3) == positive[0]


def test_knee_eps_refuses_a_flat_curve():
    lattice = np.column_stack([np.arange(10.0), np.zeros(10)])
    ends = k_distances(lattice, 2)
    assert ends[0] == ends[-1] == 1.0
    with pytest.raises(ParameterError, match=r"^eps=auto: every point has the same k-distance; gi"):
        knee_eps(lattice, 2)


def test_knee_eps_on_a_gentle_bend_is_its_middle():
    """Gaps growing as k²: the sorted k-distances bend like a parabola, whose kneedle point is
    half-way — a curve on which the axes' scaling matters (a sharp L hides it)."""
    gaps = np.arange(1, 41, dtype=np.float64) ** 2
    line = np.column_stack([np.concatenate([[0.0], np.cumsum(gaps)]), np.zeros(41)])
    d = k_distances(line, 2)
    eps = knee_eps(line, 2)
    assert eps == _kneedle(d)
    assert eps == 400.0  # the 20th gap, 20²: half-way along, as for y = x² on [0, 1]
    offset = np.column_stack([np.concatenate([[0.0], np.cumsum(400 + gaps)]), np.zeros(41)])
    d = k_distances(offset, 2)  # the same bend lifted: d[0] is no longer ~0
    assert d[0] == 401 and knee_eps(offset, 2) == _kneedle(d)
    d3 = k_distances(line, 3)  # second neighbours: the curve's first two values differ
    assert d3[0] < d3[1] < d3[-2] < d3[-1]
    assert knee_eps(line, 3) == _kneedle(d3)


def test_ties_in_overlap_are_matched_in_order():
    """Equal overlaps are taken in (new cluster, old HAR) order: a sort that is not stable
    matches this clustering differently (found by search; the greedy match depends on it)."""
    overlap = [[0, 2, 4, 0, 4], [0, 0, 4, 2, 2], [0, 0, 2, 2, 2], [4, 2, 2, 4, 4], [2, 0, 4, 2, 4]]
    tr = HarTracker()
    step(tr, 1, *[(j, rect(4 * j, 0, 4 * j + 1, 1)) for j in range(5)])  # ids 1..5
    parts = []
    for i, row in enumerate(overlap):  # row[j] points of new cluster i inside old HAR j
        pts = [(4 * j + 0.1 + 0.15 * i, 0.1 + 0.2 * k) for j, n in enumerate(row) for k in range(n)]
        parts.append((i, np.array(pts)))
    _, ev = step(tr, 2, *parts)
    assert tr.label_ids == [3, 4, 6, 1, 5]
    assert (2, "split", 6, 3) in ev


def test_knee_eps_when_only_the_last_point_stands_out():
    """A flat curve but for its last value is not flat: the knee is the common spacing."""
    xy = np.column_stack([np.r_[np.arange(10.0), 14.0], np.zeros(11)])
    d = k_distances(xy, 2)
    assert d[0] == d[-2] == 1.0 < d[-1] == 5.0
    assert knee_eps(xy, 2) == 1.0


def test_knee_eps_is_the_kneedle_point_on_many_small_clouds():
    """Small clouds whose first k-distances differ: the scaling uses both ends exactly."""
    for seed in range(30):
        r = np.random.default_rng(seed)
        xy = np.concatenate([r.normal(0, 0.2, (12, 2)), r.uniform(-5, 5, (6, 2))])
        assert knee_eps(xy, 3) == _kneedle(k_distances(xy, 3)), seed


def test_knee_eps_when_only_the_first_point_is_closer():
    """A regular pentagon round its centre: the centre's 2nd neighbour is 1 m away, every
    corner's 1.18 m. Not a flat curve: the knee is the centre's distance."""
    a = np.linspace(0, 2 * np.pi, 5, endpoint=False)
    xy = np.vstack([np.column_stack([np.cos(a), np.sin(a)]), [[0.0, 0.0]]])
    d = k_distances(xy, 3)
    assert d[0] < d[1] == pytest.approx(d[-1])
    assert knee_eps(xy, 3) == pytest.approx(1.0)


def test_knee_eps_scales_by_the_whole_span_of_the_curve():
    """A cloud whose two smallest k-distances differ a lot (seed found by search): the y
    axis is scaled by last minus first, not by last minus second."""
    r = np.random.default_rng(628)
    xy = np.concatenate([r.normal(0, 0.2, (8, 2)), r.uniform(-5, 5, (4, 2))])
    d = k_distances(xy, 3)
    assert knee_eps(xy, 3) == _kneedle(d) == d[10]


def test_knee_eps_when_all_but_the_first_are_equal():
    """A square round its centre: the centre's 2nd neighbour is 1 m away, every corner's
    exactly sqrt(2) m. Not a flat curve: the knee is the centre's distance."""
    xy = np.array([[0.0, 0.0], [1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
    d = k_distances(xy, 3)
    assert d[0] == 1.0 and d[1] == d[-1] == math.sqrt(2)
    assert knee_eps(xy, 3) == 1.0
