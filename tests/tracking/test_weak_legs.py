"""Weak legs (segments scored under the leg threshold but at least WEAK_LEG), given in a fixed
frame: a confirmed walker takes them for WEAK_KEEP_S after their last leg (someone standing
still does not), a tentative track once it walks, one way, and nobody one on static clutter."""

from __future__ import annotations

import numpy as np

import harstream.tracking.people as tp
from harstream.perception.legs import pair_indices
from harstream.tracking.people import PeopleTracker
from harstream.tracking.track import Track

DT = 100_000_000  # 10 Hz scans
NONE = np.zeros((0, 2))


def legs_of(x: float, y: float) -> np.ndarray:
    return np.array([[x, y - 0.1], [x, y + 0.1]])


def test_a_confirmed_walker_takes_weak_legs_for_keep_s_after_their_last_leg():
    """Pairs for 1 s at 0.8 m/s (confirmed), then only a weak leg per scan where they walk:
    taken, with the track's id, for WEAK_KEEP_S; then not (the track is let go rather than
    led along by what is not a leg)."""
    tr = PeopleTracker()
    pid = None
    taken: list[int] = []
    for k in range(40):
        x, y = 1.0 + 0.08 * k, 2.0
        if k < 10:
            legs = legs_of(x, y)
            out = tr.update(k * DT, legs, [0.8, 0.8], pair_indices(legs))
            pid = int(out.ids[0]) if len(out.ids) else pid
        else:
            out = tr.update(k * DT, NONE, [], NONE, None, [[x, y]], [0.4])
            taken.append(int(out.weak_ids[0]))
    assert pid is not None
    keep = round(tp.WEAK_KEEP_S * 10)
    assert taken[:keep] == [pid] * keep
    assert set(taken[keep + 1 :]) == {0}


def test_a_confirmed_person_standing_still_takes_no_weak_legs():
    """(A chair beside someone standing scores like their legs; they coast through misses.)"""
    tr = PeopleTracker()
    taken = []
    for k in range(30):
        if k < 10:
            legs = legs_of(2.0, 1.0)
            tr.update(k * DT, legs, [0.8, 0.8], pair_indices(legs))
        else:
            out = tr.update(k * DT, NONE, [], NONE, None, [[2.0, 1.05]], [0.4])
            taken.append(int(out.weak_ids[0]))
    assert set(taken) == {0}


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
