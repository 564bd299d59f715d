"""People tracked in the world from a batch of scans' scored segments."""

from __future__ import annotations

import itertools
import math

import numpy as np

from harstream.geometry.placement import apply2
from harstream.geometry.tf import Transform
from harstream.perception.legs import pair_indices, split_pairs
from harstream.perception.people import ScoredSegments
from harstream.tracking.laser import track_scans
from harstream.tracking.people import PeopleTracker


def _batch(rng: np.random.Generator, n_scans: int) -> tuple[ScoredSegments, list]:
    """Two people walking past a laser on a turning robot, clutter, scans without legs and
    scans without TF."""
    scan, centre, scores = [], [], []
    for k in range(n_scans):
        for p in range(2):
            if (k + p) % 4 == 3:
                continue  # nobody seen in some scans
            mid = np.array([2.0 + 0.05 * k, -1.0 + 2.0 * p])
            for side in (-0.12, 0.12):
                scan.append(k)
                centre.append(mid + np.array([0.0, side]) + rng.normal(0, 0.01, 2))
                scores.append(rng.uniform(0.6, 1.0))
        for _ in range(int(rng.integers(0, 4))):
            scan.append(k)
            centre.append(rng.uniform(-4, 4, 2))
            scores.append(rng.uniform(0.0, 0.3))
    scan_a = np.array(scan, np.int64)
    sc = np.array(scores)
    bounds = np.searchsorted(scan_a, np.arange(n_scans + 1)).tolist()
    rows = [slice(a, b) for a, b in itertools.pairwise(bounds)]
    placed = []
    for k in range(n_scans):
        yaw = 0.02 * k
        rot = np.array(
            [[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0], [0, 0, 1]]
        )
        placed.append(None if k % 10 == 7 else Transform(rot, np.array([0.1 * k, 0.5, 0.3])))
    return ScoredSegments(scan_a, np.array(centre), sc, sc >= 0.5, rows), placed


def test_a_batch_is_tracked_as_scan_by_scan_with_each_scans_transform():
    """track_scans() against the tracker fed scan by scan with each scan's legs and other
    segments placed by apply2 (the way it was done one scan at a time): the same track ids,
    the same people and scores; a scan without TF gives its pairs at NaN, untracked."""
    rng = np.random.default_rng(4)
    found, placed = _batch(rng, 60)
    stamps = [k * 100_000_000 for k in range(60)]
    got = track_scans(PeopleTracker(), found, stamps, placed)
    ref = PeopleTracker()
    n_tracked = 0
    for rows, t, tr, (xy, sc, ids) in zip(found.rows, stamps, placed, got, strict=True):
        legs = found.centre[rows][found.is_leg[rows]]
        leg_sc = found.scores[rows][found.is_leg[rows]]
        pairs = pair_indices(legs)
        if tr is None:
            assert np.isnan(xy).all() and (ids == -1).all() and len(xy) == len(pairs)
            continue
        others = found.centre[rows][~found.is_leg[rows]]
        world = apply2(tr, legs) if len(legs) else legs
        r = ref.update(t, world, leg_sc, pairs, apply2(tr, others) if len(others) else None)
        mid, msc, lone = split_pairs(world, leg_sc, pairs)
        take_p, take_l = r.pair_ids > 0, r.leg_ids > 0
        want_xy = np.concatenate([mid[take_p], world[lone][take_l]])
        assert np.allclose(xy, want_xy, rtol=0, atol=1e-12)
        assert np.array_equal(sc, np.concatenate([msc[take_p], leg_sc[lone][take_l]]))
        assert ids.tolist() == [*r.pair_ids[take_p].tolist(), *r.leg_ids[take_l].tolist()]
        n_tracked += len(ids)
    assert n_tracked > 50 and len({i for _, _, ids in got for i in ids.tolist()} - {-1}) == 2


def test_earlier_hands_on_what_each_track_saw_before_it_was_confirmed():
    """track_scans(earlier=...): one entry per scan; the scans that confirmed a track give its
    tentative detections (world positions, bag times before the scan's, its id); every
    person's first reported position is then at the scan the track started, not where it was
    confirmed."""
    rng = np.random.default_rng(4)
    found, placed = _batch(rng, 60)
    stamps = [k * 100_000_000 for k in range(60)]
    earlier: list = []
    got = track_scans(PeopleTracker(), found, stamps, placed, earlier=earlier)
    assert len(earlier) == len(got) == 60
    handed = [(k, e) for k, e in enumerate(earlier) if len(e[0])]
    assert handed  # both walkers were confirmed after a few scans
    for k, (t, xy, sc, ids) in handed:
        assert (t < stamps[k]).all() and np.isfinite(xy).all() and (sc >= 0.5).all()
        first = {int(i): int(t[ids == i].min()) for i in np.unique(ids)}
        for i, t0 in first.items():
            shown = [stamps[j] for j, (_, _, g) in enumerate(got) if i in g.tolist()]
            assert t0 < min(shown)  # reported earlier than the scans alone would
