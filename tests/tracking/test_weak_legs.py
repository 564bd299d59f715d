"""Weak legs (segments scored under the leg threshold but at least WEAK_LEG), given in a fixed
frame: a tentative track takes them once it walks, one way, and never one on static clutter."""

from __future__ import annotations

import numpy as np

import harstream.tracking.people as tp
from harstream.tracking.people import PeopleTracker
from harstream.tracking.track import Track

DT = 100_000_000  # 10 Hz scans
NONE = np.zeros((0, 2))


def test_weak_legs_are_not_taken_on_static_clutter():
    """A lone-leg walker's tentative track reaches a spot where the scans keep seeing a
    non-leg segment (a chair's part): their weak leg there is furniture's, not theirs; without
    the grid the same weak leg is taken."""
    chair = (2.275, 2.025)  # the middle of a grid cell
    hits = {}
    for clutter in (True, False):
        tr = PeopleTracker(clutter=clutter)
        for k in range(50):  # the chair, seen as what it is, for 5 s
            tr.update(k * DT, NONE, [], NONE, [chair])
        for k in range(50, 54):  # a lone leg walking towards it at 0.8 m/s: 0.24 m
            tr.update(k * DT, [(1.95 + 0.08 * (k - 50), 2.025)], [0.6], NONE, [chair])
        (t,) = tr.tracks
        before = t.hits
        tr.update(54 * DT, NONE, [], NONE, [chair], [chair], [0.4])  # only a weak leg, there
        hits[clutter] = t.hits - before
    assert hits == {True: 0, False: 1}


def test_a_track_hopping_between_two_spots_does_not_walk():
    """Two pieces of furniture 0.55 m apart, each taken for a leg in turn, then only the
    second (as on positive_4): the track ends 0.5 m and more from where it started, but its
    detections went back and forth: it does not walk. The same distance gone one way does."""
    a, b = (2.0, 1.0), (2.55, 1.0)
    hops = Track(1, [*a, 0.0, 0.0], (0.01, 0.0, 1.0), 0.0, 1, 0, origin=a, last=a)
    for z in [b, a, b, b, b]:
        hops.took(z)
    hops.x[:2] = list(b)
    assert hops.path > 1.6 and not hops.walks(tp.WALK_M, tp.STRAIGHT)
    assert hops.walks(tp.WALK_M, 0.0)  # by the distance alone it would
    walk = Track(2, [*a, 0.0, 0.0], (0.01, 0.0, 1.0), 0.0, 1, 0, origin=a, last=a)
    for k in range(1, 12):
        walk.took((2.0 + 0.05 * k, 1.0 + (0.05 if k % 2 else -0.05)))  # legs left, right
    walk.x[:2] = [2.55, 1.0]
    assert walk.walks(tp.WALK_M, tp.STRAIGHT)


def test_a_lone_leg_walker_is_confirmed():
    tr = PeopleTracker(still=False)
    confirmed = [len(tr.update(k * DT, [(2.0 + 0.08 * k, 1.0)], [0.6], NONE).ids) > 0
                 for k in range(30)]  # fmt: skip
    assert any(confirmed[:12])
