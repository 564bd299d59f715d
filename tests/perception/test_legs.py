"""Leg segments, their 7 features, pairing, and the classifier's training/ONNX plumbing."""

from __future__ import annotations

import math

import numpy as np
import pytest

from harstream.perception import leg_model as L
from harstream.perception.legs import FEATURES, pair_legs, segment
from harstream.sources.convert import Scan
from tests.conftest import shared


def scan_of(points: np.ndarray, n: int = 721) -> Scan:
    """A scan (0.25 degree beams over 180 degrees) seeing exactly the given points' beams."""
    angles = np.linspace(-math.pi / 2, math.pi / 2, n)
    ranges = np.full(n, np.nan)
    for x, y in points:
        k = round((math.atan2(y, x) + math.pi / 2) / (math.pi / (n - 1)))
        ranges[k] = math.hypot(x, y)
    return Scan(0, "laser", angles, ranges)


def arc(cx: float, cy: float, r: float, n: int) -> np.ndarray:
    """Points on the laser-facing half of a circle (what a scanner sees of a leg)."""
    face = math.atan2(-cy, -cx)
    a = face + np.linspace(-1.2, 1.2, n)
    return np.column_stack([cx + r * np.cos(a), cy + r * np.sin(a)])


def test_features_of_a_leg_and_a_wall():
    leg = arc(2.0, 0.0, 0.06, 9)
    wall = np.column_stack([np.full(40, 3.0), np.linspace(0.6, 1.5, 40)])
    s = scan_of(np.vstack([leg, wall]))
    seg = segment([s])
    assert len(seg.scan) == 2
    f = dict(zip(FEATURES, seg.features[0], strict=True))  # the leg comes first (lower angle)
    assert f["radius"] == pytest.approx(0.06, abs=0.01)
    assert f["circularity"] < 1e-3
    pts = s.points[np.isfinite(s.ranges)][:9]  # the leg as the beams saw it
    assert f["width"] == pytest.approx(np.hypot(*(pts[0] - pts[-1])), rel=1e-4)
    assert f["std"] == pytest.approx(np.sqrt(((pts - pts.mean(0)) ** 2).sum(1).sum() / 8), rel=1e-4)
    med = np.median(pts, axis=0)
    assert f["mad_median"] == pytest.approx(np.hypot(*(pts - med).T).mean(), rel=1e-4)
    assert f["jump_prev"] == 30.0  # nothing before it in the scan
    assert f["jump_next"] == pytest.approx(
        np.hypot(*(pts[-1] - s.points[np.isfinite(s.ranges)][9])), rel=1e-4
    )
    w = dict(zip(FEATURES, seg.features[1], strict=True))
    assert w["radius"] > 1.0  # a (nearly) straight wall: a huge radius, 10 m at most
    assert w["width"] == pytest.approx(np.hypot(0.9, 0.0), abs=0.05)


def test_segments_split_at_jumps_and_drop_tiny_ones():
    a = arc(2.0, -0.5, 0.06, 8)
    b = arc(2.0, 0.5, 0.06, 8)
    lone = np.array([[4.0, 0.0], [4.0, 0.01]])  # two points only
    seg = segment([scan_of(np.vstack([a, lone, b]))])
    assert len(seg.scan) == 2 and seg.n_points.tolist() == [8, 8]
    assert np.allclose(seg.centre[0], a.mean(0), atol=0.01)


def test_batches_equal_one_scan_at_a_time():
    scans = [scan_of(arc(1.5 + 0.3 * k, 0.2 * k, 0.06, 7 + k)) for k in range(5)]
    batch = segment(scans)
    single = [segment([s]) for s in scans]
    assert batch.scan.tolist() == list(range(5))
    assert np.allclose(batch.features, np.vstack([s.features for s in single]))


def test_empty_scans():
    s = Scan(0, "laser", np.zeros(3), np.full(3, np.nan))
    assert len(segment([s]).scan) == 0 and len(segment([]).scan) == 0


def test_pairing_legs_into_people():
    legs = np.array([[1.0, 0.0], [1.2, 0.1], [3.0, 3.0]])
    people, scores = pair_legs(legs, np.array([0.9, 0.7, 0.8]))
    assert people.tolist() == [[1.1, 0.05]] and scores.tolist() == pytest.approx([0.8])
    people, _ = pair_legs(legs, np.array([0.9, 0.7, 0.8]), lone=True)
    assert len(people) == 2
    assert len(pair_legs(np.empty((0, 2)), np.empty(0))[0]) == 0


def test_training_exports_onnx_that_matches_sklearn(tmp_path, rng):
    legs = [
        scan_of(
            np.vstack(
                [
                    arc(2 + rng.uniform(-0.5, 0.5), rng.uniform(-1, 1), 0.06, 8),
                    np.column_stack([np.full(30, 4.0), np.linspace(1.5, 2.5, 30)]),
                ]
            )
        )
        for _ in range(40)
    ]
    labels = []
    for s in legs:
        seg = segment([s])
        labels.append(seg.centre[:1])
    data = L.LabelledScans(legs, labels)
    seg, y = L.features_of(data)
    assert (y == 1).sum() == 40 and (y == 0).sum() == 40
    model = L.train(seg.features, y, estimators=10)
    path = tmp_path / "legs.onnx"
    L.export_onnx(model, path)
    clf = L.LegClassifier(path)
    assert np.allclose(clf.scores(seg.features), model.predict_proba(seg.features)[:, 1], atol=1e-5)
    scores = clf.scores(seg.features)
    assert (scores[y == 1] >= 0.5).all() and (scores[y == 0] < 0.5).all()
    score = L.evaluate(seg, scores, data.labels)
    assert score.tp == 40 and score.fn == 0


def test_evaluate_counts_negative_scans_as_false_positives():
    seg = segment([scan_of(arc(2.0, 0.0, 0.06, 8)), scan_of(arc(2.0, 1.0, 0.06, 8))])
    res = L.evaluate(seg, np.array([0.9, 0.9]), [np.array([[2.0, 0.05]]), None])
    assert (res.tp, res.fp, res.fn) == (1, 1, 0)
    res = L.evaluate(seg, np.array([0.1, 0.9]), [np.array([[2.0, 0.05]]), None])
    assert (res.tp, res.fp, res.fn) == (0, 1, 1)


def test_bad_model_file(tmp_path):
    bad = tmp_path / "x.onnx"
    bad.write_bytes(b"not onnx")
    from harstream.errors import SourceError

    with pytest.raises(SourceError, match="not a usable ONNX"):
        L.LegClassifier(bad)


def test_labelled_leg_tracker_bags_line_up_with_our_segments():
    from tests.conftest import shared

    pos = L.read_labelled(shared("laser/leg_tracker/positive_2_extracted.bag"))
    neg = L.read_labelled(shared("laser/leg_tracker/negative_2.bag"), negative=True)
    assert len(pos.scans) == 83 and all(lab is not None for lab in pos.labels)
    assert len(neg.scans) == 1304 and all(lab is None for lab in neg.labels)
    _seg, y = L.features_of(pos)
    n_labels = sum(len(lab) for lab in pos.labels)
    assert (y == 1).sum() >= 0.95 * n_labels  # leg_tracker's clusters are our segments
    _, y_neg = L.features_of(L.LabelledScans(neg.scans[:50], neg.labels[:50]))
    assert (y_neg == 0).all()


def test_extra_features_of_a_leg_and_a_wall():
    leg = arc(2.0, 0.0, 0.06, 9)
    wall = np.column_stack([np.full(40, 3.0), np.linspace(0.6, 1.5, 40)])
    s = scan_of(np.vstack([leg, wall]))
    seg = segment([s])
    pts = s.points[np.isfinite(s.ranges)]
    f = dict(zip(FEATURES, seg.features[0], strict=True))
    assert f["n_points"] == 9
    assert f["range"] == pytest.approx(np.hypot(*pts[:9].mean(0)), rel=1e-5)
    gaps = np.hypot(*np.diff(pts[:9], axis=0).T)
    assert f["boundary_length"] == pytest.approx(gaps.sum(), rel=1e-5)
    assert f["boundary_regularity"] == pytest.approx(gaps.std(), rel=1e-3, abs=1e-6)
    r = np.hypot(*pts.T)
    assert f["range_min"] == pytest.approx(r[:9].min(), rel=1e-5)
    assert f["occlusion_next"] == pytest.approx(r[8] - r[9], rel=1e-5)  # the wall is behind it
    assert f["occlusion_prev"] == 0.0
    w = dict(zip(FEATURES, seg.features[1], strict=True))
    assert w["linearity"] < f["linearity"] * 10 and w["linearity"] < 1e-4  # a line: tiny variance


def test_the_shipped_model_on_held_out_real_scans():
    """LEGS_MODEL.md's numbers: the last 30 % of each labelled bag, which training never saw."""
    clf = L.LegClassifier("real")  # harstream/perception/models/legs.onnx
    assert clf.path.name == "legs.onnx"
    parts = [
        L.split(L.read_labelled(shared(f"laser/leg_tracker/positive_{k}_extracted.bag")), 0.3)[1]
        for k in (1, 2, 3, 4)
    ]
    held_out = L.LabelledScans(
        [s for p in parts for s in p.scans], [x for p in parts for x in p.labels]
    )
    seg, _ = L.features_of(held_out)
    score = L.evaluate(seg, clf.scores(seg.features), held_out.labels)  # p >= 0.49, 0.25 m
    assert (score.tp, score.fp, score.fn) == (316, 63, 48), score
    assert score.precision >= 0.83 and score.recall >= 0.86


def test_compact_adaboost_onnx_is_sklearn_on_real_scans(tmp_path):
    """The single tree-ensemble export gives scikit-learn's probabilities on real features."""
    data = L.read_labelled(shared("laser/leg_tracker/positive_1_extracted.bag"))
    seg, y = L.features_of(data)
    model = L.train(seg.features, y, estimators=60)
    L.export_onnx(model, tmp_path / "legs.onnx")
    ours = L.LegClassifier(tmp_path / "legs.onnx").scores(seg.features)
    theirs = model.predict_proba(seg.features)[:, 1]
    assert np.abs(ours - theirs).max() < 1e-5
    assert ((ours >= 0.5) == (theirs >= 0.5)).all()


def test_gradient_boosting_onnx_is_sklearn_on_real_scans(tmp_path):
    """The gbdt export (leaf values plus the baseline) gives scikit-learn's probabilities on
    real features, for a model of a feature subset reading its columns of all (every feature:
    the NaN test below)."""
    from harstream.perception.legs import FEATURE_SETS

    data = L.read_labelled(shared("laser/leg_tracker/positive_1_extracted.bag"))
    seg, y = L.features_of(data)
    cols = list(FEATURE_SETS["no-jumps"])
    model = L.train(seg.features[:, cols], y, estimators=30, kind="gbdt", depth=3)
    assert model.max_leaf_nodes == 7 and model.min_samples_leaf == L.GBDT_MIN_LEAF
    L.export_onnx(model, tmp_path / "g.onnx", cols)
    ours = L.LegClassifier(tmp_path / "g.onnx").scores(seg.features)
    theirs = model.predict_proba(seg.features[:, cols])[:, 1]
    assert np.abs(ours - theirs).max() < 1e-5
    assert 0.05 < theirs.mean() < 0.95  # a fitted model, not a constant
    known = y >= 0
    assert ((ours[known] >= 0.5) == (y[known] == 1)).mean() > 0.9


def test_the_width_gate_keeps_every_detection():
    """Dropping segments wider than MAX_LEG_WIDTH before features changes no detection."""
    from harstream.perception.legs import MAX_LEG_WIDTH

    data = L.read_labelled(shared("laser/leg_tracker/negative_2.bag"), negative=True)
    clf = L.LegClassifier("real")
    full = segment(data.scans)
    gated = segment(data.scans, max_width=MAX_LEG_WIDTH)
    assert len(gated.scan) < 0.95 * len(full.scan)
    a, b = clf.scores(full.features) >= 0.5, clf.scores(gated.features) >= 0.5
    assert np.array_equal(full.centre[a], gated.centre[b])


def test_one_default_leg_model_for_real_and_simulated_scans():
    """No switch on what the scans look like: the default (None, ``auto``) is real+sim on
    real scans and on simulated ones, and says nothing; it finds the simulated legs that the
    real-scan model takes for furniture."""
    import warnings

    from harstream.perception.legs import MAX_LEG_WIDTH
    from harstream.sim.labelled import simulated_labelled

    real = L.read_labelled(shared("laser/leg_tracker/positive_4_extracted.bag"))
    seg = segment(real.scans, max_width=MAX_LEG_WIDTH)
    want = L.LegClassifier("real+sim").scores(seg.features)
    sim_scans, _ = simulated_labelled(60.0, seed=4)
    sim = segment(sim_scans, max_width=MAX_LEG_WIDTH)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for spec in (None, "auto"):
            clf = L.leg_classifier(spec)
            assert clf.name == "real+sim"
            assert np.array_equal(clf.scores(seg.features), want)
    found = (L.leg_classifier(None).scores(sim.features) >= L.THRESHOLD).sum()
    real_only = (L.LegClassifier("real").scores(sim.features) >= L.THRESHOLD).sum()
    assert found > 3 * real_only


def test_legs_pair_nearest_first_each_once_within_the_gap():
    """pair_indices / split_legs / pair_legs exactly (mutation survivors of legs.py)."""
    from harstream.perception.legs import pair_indices, pair_legs, split_legs

    empty = pair_indices(np.zeros((1, 2)))
    assert empty.shape == (0, 2) and empty.dtype == np.int64
    two = np.array([[0.0, 0.0], [0.5, 0.0]])
    assert pair_indices(two).tolist() == [[0, 1]]  # exactly the gap: paired
    assert pair_indices(np.array([[0.0, 0.0], [0.6, 0.0]])).tolist() == []  # default gap 0.5
    assert pair_indices(np.array([[0.0, 0.0], [0.8, 0.0]]), 1.0).tolist() == [[0, 1]]
    three = np.array([[5.0, 5.0], [0.0, 0.0], [0.5, 0.0]])  # exactly the gap, with a third
    assert pair_indices(three).tolist() == [[1, 2]]
    far = pair_indices(np.array([[0.0, 0.0], [3.0, 0.0], [6.0, 0.0]]))
    assert far.shape == (0, 2) and far.dtype == np.int64
    row = np.array([[0.0, 0.0], [0.3, 0.0], [0.6, 0.0]])  # (0, 1) and (1, 2) tie: leg 1 once
    assert pair_indices(row).tolist() == [[0, 1]]
    huddle = np.array([[0.0, 0.0], [0.1, 0.0], [0.0, 0.1]])  # all within the gap: one lone leg
    assert pair_indices(huddle).tolist() == [[0, 1]]
    chain = np.array([[0.0, 0.0], [0.1, 0.0], [0.3, 0.0], [0.6, 0.0]])  # skip (1, 2), take (2, 3)
    assert pair_indices(chain).tolist() == [[0, 1], [2, 3]]
    scores = np.array([0.9, 0.7, 0.5, 0.3])
    mid, sc, lone, lone_sc = split_legs(chain, scores)
    assert mid.tolist() == [[0.05, 0.0], [pytest.approx(0.45), 0.0]]
    assert sc.tolist() == [pytest.approx(0.8), pytest.approx(0.4)]
    assert lone.shape == (0, 2) and lone_sc.shape == (0,)
    mid, sc, lone, lone_sc = split_legs(np.array([[0.0, 0.0], [3.0, 0.0]]), scores[:2])
    assert mid.shape == (0, 2) and sc.shape == (0,) and lone.tolist() == [[0.0, 0.0], [3.0, 0.0]]
    wide = np.array([[0.0, 0.0], [0.8, 0.0]])
    assert pair_legs(wide, scores[:2])[0].shape == (0, 2)
    assert pair_legs(wide, scores[:2], max_gap=1.0)[0].tolist() == [[0.4, 0.0]]
    assert split_legs(wide, scores[:2], max_gap=1.0)[0].tolist() == [[0.4, 0.0]]
    people, sc = pair_legs(np.vstack([chain[:2], [[4.0, 4.0]]]), scores[:3], lone=True)
    assert people.tolist() == [[0.05, 0.0], [4.0, 4.0]]
    assert sc.tolist() == [pytest.approx(0.8), 0.5]


def test_legs_tied_in_distance_pair_in_index_order():
    """Eight legs a quarter metre apart (exact ties): nearest first, ties by index, gives four
    pairs; a sort that is not stable paired (0, 1), (3, 4), (5, 6) and left two alone."""
    from harstream.perception.legs import pair_indices

    line = np.column_stack([np.arange(8) * 0.25, np.zeros(8)])
    assert pair_indices(line).tolist() == [[0, 1], [2, 3], [4, 5], [6, 7]]


def _cluttered_scans(seed: int, n_scans: int = 5, beams: int = 720):
    """Scans of a round room with leg-sized blobs and invalid beams (NaN), one layout: all
    the way round, so that one scan's last point is next to the following scan's first."""
    from harstream.sources.convert import Scan

    rng = np.random.default_rng(seed)
    angles = np.linspace(-np.pi, np.pi, beams, endpoint=False)
    out = []
    for k in range(n_scans):
        r = np.full(beams, 6.0) + 0.02 * rng.standard_normal(beams)
        for c in rng.integers(10, beams - 10, 6):  # blobs in front of the wall
            r[c - 3 : c + 3] = rng.uniform(1.0, 4.0) + 0.01 * rng.standard_normal(6)
        r[rng.random(beams) < 0.05] = np.nan
        r[[0, -1]] = 6.0  # the ends valid: the seam between two scans is 5 cm wide
        out.append(Scan(k, "laser", angles, r))
    return out


def test_a_batch_of_scans_segments_as_the_scans_one_by_one():
    """segment() over a batch (the fast path: one beam layout) equals each scan on its own
    (and _points_of equals the per-scan points), segment ids following the scans."""
    from harstream.perception.legs import _points_of, segment
    from harstream.sources.convert import Scan

    scans = _cluttered_scans(0)
    pts, sid, rng = _points_of(scans)
    assert sid.dtype == np.int64
    for k, s in enumerate(scans):
        ok = np.isfinite(s.ranges)
        assert np.array_equal(pts[sid == k], s.points[ok]) and np.array_equal(
            rng[sid == k], s.ranges[ok]
        )
    mixed = [*scans[:2], Scan(9, "laser", scans[0].angles[:300], scans[0].ranges[:300])]
    pm, sm, _ = _points_of(mixed)  # another layout: the per-scan path
    assert np.array_equal(pm[sm == 2], mixed[2].points[np.isfinite(mixed[2].ranges)])
    assert sm.dtype == np.int64 and sorted(set(sm.tolist())) == [0, 1, 2]
    for kw in ({}, {"max_width": 0.6}):
        batch = segment(scans, **kw)
        alone = [segment([s], **kw) for s in scans]
        assert batch.scan.tolist() == [k for k, a in enumerate(alone) for _ in a.scan]
        assert np.array_equal(batch.n_points, np.concatenate([a.n_points for a in alone]))
        assert np.allclose(batch.centre, np.concatenate([a.centre for a in alone]))
        assert np.allclose(
            batch.features, np.concatenate([a.features for a in alone]), equal_nan=True
        )
        assert len(batch.scan) > 10
    empty = segment([])
    assert empty.features.shape[0] == 0 and empty.scan.dtype == np.int64


def test_the_circle_fit_recovers_circles_per_segment():
    """_kasa: two arcs of known circles in one batch (off-centre, so every term counts), and
    gently curved segments: radius 4 m, 8 m, and 20 m (capped at MAX_RADIUS, 10 m)."""
    from harstream.perception.legs import _kasa

    arcs = []
    for (cx, cy, r), (a0, a1) in (
        ((0.3, -0.2, 0.06), (0.2, 2.5)),
        ((-1.0, 0.5, 0.12), (-1.0, 1.8)),
    ):
        a = np.linspace(a0, a1, 9)
        arcs.append(np.column_stack([cx + r * np.cos(a), cy + r * np.sin(a)]))
    for big in (4.0, 8.0, 20.0):  # flat arcs; one beyond MAX_RADIUS
        a = np.linspace(-0.05, 0.05, 5)
        arcs.append(np.column_stack([big * np.sin(a), big - big * np.cos(a)]))
    d = np.vstack(arcs)
    offsets = np.array([0, 9, 18, 23, 28])
    cnt = np.array([9.0, 9.0, 5.0, 5.0, 5.0])
    radius, centre = _kasa(d, offsets, cnt)
    assert radius[:2] == pytest.approx([0.06, 0.12], abs=1e-9)
    assert centre[:2].tolist() == [
        pytest.approx([0.3, -0.2], abs=1e-9),
        pytest.approx([-1.0, 0.5], abs=1e-9),
    ]
    assert radius[2:].tolist() == [pytest.approx(4.0, rel=1e-6), pytest.approx(8.0, rel=1e-6), 10.0]


def test_scans_of_one_length_but_other_beams_use_their_own_angles():
    """Mutation survivors of _points_of: the shared-layout path only when the angles agree."""
    from harstream.perception.legs import _points_of

    a = np.linspace(-1.0, 1.0, 50)
    r = np.linspace(1.0, 3.0, 50)
    scans = [Scan(0, "laser", a, r), Scan(1, "laser", a + 0.1, r), Scan(2, "laser", a.copy(), r)]
    pts, sid, _ = _points_of(scans)
    for k, s in enumerate(scans):
        assert np.allclose(pts[sid == k], s.points)


def test_the_width_gate_keeps_exactly_the_segments_up_to_it():
    """max_width keeps a segment exactly max_width wide, drops wider ones, and still drops
    segments of too few points; when nothing is left the batch is empty, not an error."""
    leg = arc(2.0, -0.5, 0.06, 8)
    wall = np.column_stack([np.full(40, 3.0), np.linspace(0.2, 1.4, 40)])
    tiny = np.array([[4.0, 2.5], [4.0, 2.51]])
    s = scan_of(np.vstack([leg, tiny, wall]))
    every = segment([s])
    assert every.n_points.tolist() == [8, 40]
    ok = np.isfinite(s.ranges)
    p = s.points[ok]
    width = float(np.hypot(*(p[0] - p[7])))  # the leg's first and last point, as segment() has it
    gated = segment([s], max_width=width)
    assert gated.n_points.tolist() == [8]
    assert np.array_equal(gated.features, every.features[:1])
    assert segment([s], max_width=np.nextafter(width, 0)).n_points.tolist() == []
    for none in (segment([s], max_width=0.01), segment([scan_of(tiny)])):
        assert none.features.shape == (0, len(FEATURES)) and none.features.dtype == np.float32
        assert none.centre.shape == (0, 2) and none.n_points.dtype == np.int64
    assert every.features.dtype == np.float32 and every.centre.dtype == np.float64


def test_partners_are_the_nearest_narrow_segment_within_the_window(rng):
    """_partners against a direct search: same scan, another segment, rank within
    PARTNER_WINDOW, narrower than PARTNER_WIDTH, nearest (capped at PARTNER_FAR)."""
    from harstream.perception.legs import PARTNER_FAR, _partners

    n = 300
    scan = np.sort(rng.integers(0, 6, n))
    gapped = np.sort(rng.choice(2 * n, n, replace=False))  # segments dropped by the gate
    for rank in (gapped, np.arange(n)):  # and none dropped: every window slot filled
        _check_partners(rng, n, scan, rank)
    # two narrow segments equally far on either side: the one earlier in the scan wins
    tie = _partners(
        np.array([[-1.0, 0.0], [0.0, 0.0], [1.0, 0.0]]),
        np.zeros(3, np.int64),
        np.array([0.1, 0.9, 0.3]),
        np.arange(3),
    )
    assert tie[1].tolist() == [1.0, 0.1]
    none = _partners(np.zeros((3, 2)), np.zeros(3, np.int64), np.full(3, 0.9), np.arange(3))
    assert none.tolist() == [[PARTNER_FAR, 0.0]] * 3


def _check_partners(rng, n, scan, rank):
    from harstream.perception.legs import PARTNER_FAR, PARTNER_WIDTH, PARTNER_WINDOW, _partners

    centre = rng.uniform(-4, 4, (n, 2))
    width = rng.choice([0.1, 0.3, PARTNER_WIDTH, 0.7], n, p=[0.4, 0.4, 0.1, 0.1])
    got = _partners(centre, scan, width, rank)
    for i in range(n):
        j = np.flatnonzero(
            (scan == scan[i])
            & (np.arange(n) != i)
            & (np.abs(rank - rank[i]) <= PARTNER_WINDOW)
            & (width < PARTNER_WIDTH)
        )
        d = np.hypot(*(centre[j] - centre[i]).T)
        near = d < PARTNER_FAR
        want = (d[near].min(), width[j[near]][np.argmin(d[near])]) if near.any() else (5.0, 0.0)
        assert got[i].tolist() == pytest.approx(list(want))


def test_legs_split_at_the_default_gap_of_half_a_metre():
    from harstream.perception.legs import split_legs

    legs = np.array([[0.0, 0.0], [0.49, 0.0], [5.0, 0.0], [5.51, 0.0]])
    mid, sc, lone, lone_sc = split_legs(legs, np.array([0.6, 0.8, 0.9, 0.7]))
    assert mid.tolist() == [pytest.approx([0.245, 0.0])] and sc.tolist() == [pytest.approx(0.7)]
    assert lone.tolist() == [[5.0, 0.0], [5.51, 0.0]] and lone_sc.tolist() == [0.9, 0.7]
    two = split_legs(legs[2:] + np.array([0.0, 0.02]), np.array([0.9, 0.7]))  # two legs, far out
    assert len(two[0]) == 0 and len(two[2]) == 2  # 0.51 m apart: not a pair
    pair = split_legs(np.array([[5.0, 2.0], [5.3, 2.0]]), np.array([0.9, 0.7]))
    assert pair[0].tolist() == [pytest.approx([5.15, 2.0])] and len(pair[2]) == 0


def test_a_jump_of_exactly_the_threshold_stays_in_the_segment_and_three_points_are_enough():
    """Points 0.125 m apart along one bearing with jump = 0.125: one segment (a new one starts
    only beyond the threshold); a segment of exactly min_points points is kept; with
    min_points = 2 a pair's spread is its half-distance times sqrt(2)."""
    one = Scan(0, "laser", np.zeros(3), np.array([1.0, 1.125, 1.25]))
    assert segment([one], jump=0.125).n_points.tolist() == [3]
    assert segment([one], jump=0.1).n_points.tolist() == []
    pair = Scan(0, "laser", np.zeros(2), np.array([2.0, 2.125]))
    got = segment([pair], jump=0.125, min_points=2)
    assert got.features[0, FEATURES.index("std")] == pytest.approx(0.125 / math.sqrt(2))
    assert (
        got.features[0, FEATURES.index("boundary_regularity")] == 0.0
    )  # one gap: no spread of gaps
    assert got.scan.dtype == np.int64


def test_two_leg_like_segments_side_by_side_are_legs_under_the_threshold():
    from harstream.perception.legs import PAIR_GAP, PAIR_MARGIN, leg_mask

    t = 0.49
    low = t - PAIR_MARGIN + 0.01  # under the threshold, within the margin
    scan = np.array([0, 0, 0, 0, 1, 1, 2, 2, 2])
    centre = np.array(
        [
            [1.0, 0.0], [1.0, 0.3],  # a pair of low ones: legs
            [3.0, 0.0],  # a low one alone: not
            [5.0, 0.0],  # scored over the threshold, alone: a leg
            [1.0, 0.0], [1.0, PAIR_GAP + 0.05],  # low ones too far apart: not
            [2.0, 0.0], [2.0, 0.2], [2.0, 0.4],  # under the margin beside a low one: not
        ]
    )  # fmt: skip
    scores = np.array([low, low, low, t, low, low, low, t - PAIR_MARGIN - 0.01, 0.1])
    got = leg_mask(scan, centre, scores, t)
    assert got.tolist() == [True, True, False, True, False, False, False, False, False]
    # the same two low segments in two scans are no pair
    assert not leg_mask(np.array([0, 1]), centre[:2], scores[:2], t).any()
    # the margin follows the threshold a user gives
    assert leg_mask(scan[:2], centre[:2], scores[:2] + 0.2, t + 0.2).all()
    assert not leg_mask(scan[:2], centre[:2], scores[:2], t + 0.2).any()
    assert leg_mask(np.zeros(0, np.int64), np.zeros((0, 2)), np.zeros(0), t).shape == (0,)
    one = leg_mask(np.zeros(1, np.int64), np.zeros((1, 2)), np.array([low]), t)
    assert one.tolist() == [False]


def test_gradient_boosting_onnx_sends_missing_values_where_sklearn_does(rng):
    """Splits learnt with NaNs (one side takes them; some split "missing or not" at +inf)."""
    import onnxruntime as ort
    from sklearn.ensemble import HistGradientBoostingClassifier

    from harstream.perception.leg_onnx import gbdt_to_onnx

    x = rng.normal(size=(4000, len(FEATURES))).astype(np.float32)
    y = (x[:, 0] + x[:, 3] * x[:, 5] > 0).astype(int)
    x[rng.random(x.shape) < 0.1] = np.nan
    model = HistGradientBoostingClassifier(max_iter=30, early_stopping=False).fit(x, y)
    nodes = np.concatenate([p.nodes for (p,) in model._predictors])
    branch = nodes[nodes["is_leaf"] == 0]
    assert branch["missing_go_to_left"].any() and not branch["missing_go_to_left"].all()
    onx = gbdt_to_onnx(model).SerializeToString()
    session = ort.InferenceSession(onx, providers=["CPUExecutionProvider"])
    ours = session.run(None, {"features": x})[0][:, 1]
    assert np.abs(ours - model.predict_proba(x)[:, 1]).max() < 1e-5


def test_few_legs_pair_in_plain_python_as_numpy_pairs_them(monkeypatch):
    """pair_indices pairs up to _FEW legs in plain Python (faster there): the same pairs as its
    numpy path, nearest first, ties to the lower indices."""
    from harstream.perception import legs as lg

    rng = np.random.default_rng(5)
    cases = [rng.uniform(-1, 1, (n, 2)) for n in range(2, 15) for _ in range(20)]
    cases.append(np.array([[0.0, 0.0], [0.3, 0.0], [0.6, 0.0], [0.9, 0.0]]))  # ties
    fast = [lg.pair_indices(c).tolist() for c in cases]
    monkeypatch.setattr(lg, "_FEW", 1)
    slow = [lg.pair_indices(c).tolist() for c in cases]
    assert fast == slow and sum(map(len, fast)) > 200
    assert fast[-1] == [[0, 1], [2, 3]]
