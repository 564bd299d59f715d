"""Eps = auto, HAR building and stable ids."""

from __future__ import annotations

import numpy as np
import pytest

from harstream.clustering.eps import k_distances, knee_eps
from harstream.clustering.hars import HarTracker, build_hars
from harstream.errors import ParameterError


def test_knee_separates_cluster_spacing_from_gaps(rng):
    dense = np.concatenate([rng.normal(c, 0.2, (300, 2)) for c in ((0, 0), (10, 0), (0, 10))])
    noise = rng.uniform(-20, 30, (30, 2))
    eps = knee_eps(np.concatenate([dense, noise]), 3)
    d = k_distances(dense, 3)
    assert np.quantile(d, 0.9) <= eps < 3.0


def test_knee_needs_enough_points():
    with pytest.raises(ParameterError):
        knee_eps(np.zeros((3, 2)), 3)


def _square(cx, cy, n, rng, size=1.0):
    return np.column_stack([rng.uniform(cx, cx + size, n), rng.uniform(cy, cy + size, n)])


def test_build_hars_polygon_area_centroid(rng):
    xy = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0], [1.0, 0.5], [9.0, 9.0]])
    t = np.arange(6, dtype=np.int64) * 10**9
    (har,) = build_hars(xy, t, np.array([0, 0, 0, 0, 0, -1]))
    assert har.id == 1
    assert har.area_m2 == pytest.approx(2.0)
    assert har.centroid.tolist() == pytest.approx([1.0, 0.5])
    assert har.n_positions == 5
    assert (har.first_seen_ns, har.last_seen_ns) == (0, 4 * 10**9)
    assert len(har.polygon) == 4


def test_collinear_cluster_still_gets_a_polygon():
    xy = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    (har,) = build_hars(xy, np.zeros(3, np.int64), np.zeros(3, np.int64))
    assert har.area_m2 > 0


def test_ids_stay_stable_and_events_are_reported(rng):
    tracker = HarTracker()
    a, b = _square(0, 0, 50, rng), _square(10, 0, 50, rng)
    xy = np.concatenate([a, b])
    labels = np.repeat([0, 1], 50)
    hars, events = tracker.update(xy, np.zeros(100, np.int64), labels, 0)
    assert [h.id for h in hars] == [1, 2]
    assert [e.kind for e in events] == ["appeared", "appeared"]
    # next time the clusters come out in the other order, the right one grew, a third appeared
    b2 = _square(10, 0, 80, rng, size=1.5)
    c = _square(20, 20, 30, rng)
    xy2 = np.concatenate([b2, a, c])
    labels2 = np.repeat([0, 1, 2], [80, 50, 30])
    hars2, events2 = tracker.update(xy2, np.ones(160, np.int64), labels2, 5)
    by_centre = {round(float(h.centroid[0])): h.id for h in hars2}
    assert by_centre[11] == 2 and by_centre[0] == 1 and by_centre[20] == 3
    assert {(e.kind, e.har_id) for e in events2} == {("grew", 2), ("appeared", 3)}
    assert next(h for h in hars2 if h.id == 2).first_seen_ns == 0
    # then the two left-hand regions merge into one cluster, and region 3 disappears
    merged = np.concatenate([a, _square(1, 0, 60, rng, size=10.0)])
    hars3, events3 = tracker.update(merged, np.full(110, 2, np.int64), np.zeros(110, np.int64), 9)
    kinds = {(e.kind, e.har_id, e.other) for e in events3}
    assert ("vanished", 3, None) in kinds
    assert any(k == "merged" for k, _, _ in kinds)
    assert len(hars3) == 1


def test_no_clusters_no_hars():
    assert build_hars(np.zeros((3, 2)), np.zeros(3, np.int64), np.full(3, -1)) == []


def test_a_vanished_har_comes_back_with_its_id():
    rng = np.random.default_rng(3)
    desk = rng.normal([2.0, 2.0], 0.2, (30, 2))
    sofa = rng.normal([9.0, 2.0], 0.2, (30, 2))
    t = np.zeros(30, np.int64)
    tracker = HarTracker()
    both = np.vstack([desk, sofa])
    first, _ = tracker.update(both, np.zeros(60, np.int64), np.repeat([0, 1], 30), 1)
    ids = {round(h.centroid[0]): h.id for h in first}
    _, events = tracker.update(sofa, t, np.zeros(30, np.int64), 2)  # the desk is filtered away
    assert [(e.kind, e.har_id) for e in events] == [("vanished", ids[2])]
    back = rng.normal([2.0, 2.0], 0.2, (30, 2))
    hars, events = tracker.update(
        np.vstack([back, sofa]), np.zeros(60, np.int64), np.repeat([0, 1], 30), 3
    )
    assert ("reappeared", ids[2]) in [(e.kind, e.har_id) for e in events]
    assert sorted(h.id for h in hars) == sorted(ids.values())
    assert tracker.next_id == 3
