"""Leave-one-bag-out never trains on what it scores; raw bags join the labelled bag they were
extracted from; augmentation perturbs scans the way other scanners would."""

from __future__ import annotations

import math

import numpy as np

from harstream.perception import leg_model as L
from harstream.perception import leg_training as T
from harstream.perception.legs import segment
from harstream.sources.convert import Scan
from tests.conftest import shared


def _scans(seed: int, n: int = 6, legs: bool = True) -> tuple[list[Scan], list[np.ndarray | None]]:
    """Scans of a wall and (maybe) two legs, each bag its own distances (so its own features)."""
    rng = np.random.default_rng(seed)
    angles = np.linspace(-math.pi / 2, math.pi / 2, 361)
    scans, labels = [], []
    for k in range(n):
        r = np.full(361, 4.0 + seed * 0.37 + rng.normal(0, 0.01, 361))
        centres = []
        if legs:
            for a0 in (150, 165):
                r[a0 : a0 + 6] = 1.5 + 0.1 * seed + 0.02 * k
                b = angles[a0 + 3]
                centres.append((r[a0] * math.cos(b), r[a0] * math.sin(b)))
        scans.append(Scan(k, "laser", angles, r))
        labels.append(np.array(centres) if legs else None)
    return scans, labels


def test_leave_one_bag_out_never_trains_on_the_recording_it_scores():
    a_scans, a_labels = _scans(1)
    bags = [
        T.TrainingBag("a", "a", "labelled", L.LabelledScans(a_scans, a_labels)),
        T.TrainingBag(  # the raw recording "a" was extracted from: same group
            "a_raw",
            "a",
            "raw",
            L.LabelledScans(a_scans + _scans(1, 3)[0], [None] * 9),
            (np.array([0.5, -1.5]), np.array([2.5, 1.5])),
        ),
        T.TrainingBag("b", "b", "labelled", L.LabelledScans(*_scans(2))),
        T.TrainingBag("c", "c", "negative", L.LabelledScans(_scans(3, legs=False)[0], [None] * 6)),
        T.TrainingBag("sim", "sim", "labelled", L.LabelledScans(*_scans(4)), held_out=False),
    ]
    rows = {b.name: {r.tobytes() for r in b.segments()[0]} for b in bags}
    seen: dict[str, set[bytes]] = {}

    def fit(x, y, w):
        fold = {r.tobytes() for r in x}
        held = next(g for g in ("a", "b", "c") if not any(rows[n] & fold for n in _names(g)))
        seen[held] = fold
        return lambda f: np.full(len(f), 0.9)

    def _names(g):
        return [b.name for b in bags if b.group == g]

    folds = T.leave_one_bag_out(bags, fit)
    assert [f.group for f in folds] == ["a", "b", "c"]  # "sim" is never held out
    for g, fold in seen.items():
        for b in bags:
            inside = b.group == g
            assert bool(rows[b.name] & fold) != inside, (g, b.name)
    a = folds[0]
    assert a.score is not None and a.score.tp == 12  # both legs of every "a" scan (p = 0.9)
    assert a.empty_scans == 9  # the raw bag's scans, scored outside the box


def test_a_fold_without_legs_to_train_on_is_skipped():
    bags = [
        T.TrainingBag("a", "a", "labelled", L.LabelledScans(*_scans(1))),
        T.TrainingBag("c", "c", "negative", L.LabelledScans(_scans(3, legs=False)[0], [None] * 6)),
    ]
    folds = T.leave_one_bag_out(bags, lambda x, y, w: lambda f: np.zeros(len(f)))
    assert [(f.group, f.skipped) for f in folds] == [("a", True), ("c", False)]
    assert T.pooled(folds).tp == 0


def test_raw_bags_join_the_labelled_bag_they_were_extracted_from():
    d = "laser/leg_tracker/"
    bags = T.load_bags(
        [shared(d + "positive_2_extracted.bag")],
        [],
        [shared(d + "raw_positive_2.bag"), shared(d + "raw_positive_5.bag")],
    )
    by_name = {b.name: b for b in bags}
    assert by_name["raw_positive_2.bag"].group == "positive_2_extracted.bag"
    assert by_name["raw_positive_5.bag"].group == "raw_positive_5.bag"
    lo, hi = by_name["raw_positive_2.bag"].box
    labels = np.vstack([x for x in by_name["positive_2_extracted.bag"].data.labels if len(x)])
    assert (labels >= lo).all() and (labels <= hi).all()
    _, y = by_name["raw_positive_2.bag"].segments()
    assert (y == 0).sum() > 1000 and (y == -1).sum() > 0 and not (y == 1).any()


def test_augmented_scans_look_like_other_scanners():
    scans, labels = _scans(1, n=40)
    rng = np.random.default_rng(0)
    copies = [T.perturb(s, rng) for s in scans]
    halved = sum(len(c.angles) < len(s.angles) for c, s in zip(copies, scans, strict=True))
    assert 5 < halved < 35  # about half at half the resolution
    for c, s in zip(copies, scans, strict=True):
        assert np.isnan(c.ranges).any() and len(c.ranges) == len(c.angles)
        same = np.isfinite(c.ranges)
        if len(c.angles) == len(s.angles):
            assert 0 < np.abs(c.ranges[same] - s.ranges[same]).max() < 0.06
    # the legs are still legs after the copy
    bag = T.TrainingBag("a", "a", "labelled", L.LabelledScans(scans, labels))
    _, y = bag.segments(augment=1, seed=0)
    n_orig = len(segment(scans).scan)
    assert (y[:n_orig] == 1).sum() == 80 and (y[n_orig:] == 1).sum() >= 70
