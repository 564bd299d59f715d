"""The people tracker on scripted motions: crossing people keep their ids, a seated person shown
one leg or none for a while keeps hers, static clutter starts no track."""

from __future__ import annotations

import numpy as np
import pytest

from harstream.errors import ParameterError
from harstream.perception.legs import pair_indices
from harstream.tracking.people import SHOW_MISSES, PeopleTracker
from harstream.tracking.track import Track

NS = 1_000_000_000
DT = 100_000_000  # 10 Hz scans


def legs_of(centres: list[tuple[float, float]], spread: float = 0.1) -> np.ndarray:
    """Two legs per person, side by side along y."""
    return np.array([(x, y + s * spread) for x, y in centres for s in (-1, 1)]).reshape(-1, 2)


def step(tr: PeopleTracker, k: int, legs: np.ndarray, others: np.ndarray | None = None):
    legs = np.asarray(legs, np.float64).reshape(-1, 2)
    return tr.update(k * DT, legs, np.full(len(legs), 0.8), pair_indices(legs), others)


def test_crossing_people_keep_their_ids() -> None:
    tr = PeopleTracker()
    seen: dict[int, set[int]] = {0: set(), 1: set()}
    for k in range(60):  # 6 s at 1.2 m/s towards each other, 0.7 m apart sideways
        a = (-3.6 + 1.2 * k * 0.1, 0.0)
        b = (3.6 - 1.2 * k * 0.1, 0.7)
        out = step(tr, k, legs_of([a, b]))
        if k >= 3:
            assert len(out.ids) == 2
            for who, (x, y) in enumerate((a, b)):
                near = np.hypot(out.xy[:, 0] - x, out.xy[:, 1] - y).argmin()
                seen[who].add(int(out.ids[near]))
    assert len(seen[0]) == 1 and len(seen[1]) == 1 and seen[0] != seen[1]


def test_a_seated_person_stays_tracked_with_one_leg_or_none() -> None:
    rng = np.random.default_rng(3)
    tr = PeopleTracker()
    ids: set[int] = set()
    tracked = hidden_shown = 0
    for k in range(600):  # a minute
        phase = (k // 50) % 4
        legs = legs_of([(2.0, 1.0)]) + rng.normal(0, 0.02, (2, 2))
        hidden = phase == 3 and k % 50 < 20
        if phase == 1:
            legs = legs[:1]  # seen side-on: one leg
        elif hidden:
            legs = legs[:0]  # hidden for 2 s: kept, reported for SHOW_MISSES scans
        out = step(tr, k, legs)
        if k >= 2 and not hidden:
            tracked += len(out.ids) == 1
        hidden_shown += hidden and len(out.ids) == 1
        ids.update(out.ids.tolist())
    assert ids == {1}
    assert tracked == 600 - 2 - 3 * 20
    assert hidden_shown == 3 * SHOW_MISSES
    assert len(out.xy) == 1 and np.hypot(*(out.xy[0] - (2.0, 1.0))) < 0.1


def test_a_lone_leg_is_confirmed_only_once_it_moves_and_confirmation_takes_hits() -> None:
    tr = PeopleTracker(confirm_hits=3)
    for k in range(10):  # a chair's leg: one leg-like segment that stays put
        out = tr.update(k * DT, np.array([[1.0, 1.0]]), np.array([0.9]), np.zeros((0, 2)))
        assert len(out.ids) == 0 and out.leg_ids.tolist() == [0]
    assert tr.n_tracks == 1  # tentative
    walker = []  # someone whose legs the laser sees as one segment, walking at 1 m/s
    for k in range(10, 20):
        out = tr.update(k * DT, np.array([[-2.0 + 0.1 * (k - 10), 3.0]]), np.array([0.9]), [])
        walker.append(len(out.ids))
    # confirmed once its filtered position is 0.5 m from where it started (a scan after the
    # raw one: the filter lags)
    assert walker == [0] * 6 + [1] * 4
    tr = PeopleTracker(confirm_hits=3)
    got = [len(step(tr, k, legs_of([(3.0, 0.0)])).ids) for k in range(4)]
    assert got == [0, 0, 1, 1]  # a pair: confirmed after three hits, without moving


def test_static_clutter_starts_no_track() -> None:
    chair = legs_of([(1.0, -1.0)], spread=0.2)
    for clutter, expected in ((True, 0), (False, 1)):
        tr = PeopleTracker(clutter=clutter)
        for k in range(100):  # the chair's legs are mostly seen as what they are ...
            seen_as_legs = k % 10 >= 7  # ... and now and then taken for legs
            out = step(tr, k, chair) if seen_as_legs else step(tr, k, np.zeros((0, 2)), chair)
        assert len(out.ids) == expected
    # a person walking through the same room is tracked all the same
    for k in range(100, 120):
        out = step(tr, k, legs_of([(-2.0 + 0.12 * (k - 100), 2.0)]))
    assert len(out.ids) >= 1


def test_a_track_is_dropped_after_it_is_gone() -> None:
    tr = PeopleTracker(drop_s=1.0, drop_still_s=4.0)
    for k in range(20):
        step(tr, k, legs_of([(0.1 * k, 0.0)]))  # walking at 1 m/s
    assert tr.n_tracks == 1
    for k in range(20, 32):
        step(tr, k, np.zeros((0, 2)))
    assert tr.n_tracks == 0


def test_bad_parameters() -> None:
    with pytest.raises(ParameterError):
        PeopleTracker(gate_m=0.0)
    with pytest.raises(ParameterError):
        PeopleTracker(confirm_hits=0)


def _full(p: tuple[float, float, float]) -> np.ndarray:
    """The 4 x 4 covariance (x, y, vx, vy) of a track's per-axis (a, b, c)."""
    return np.kron(np.array([[p[0], p[1]], [p[1], p[2]]]), np.eye(2))


def _per_axis(rng: np.random.Generator) -> tuple[float, float, float]:
    m = rng.normal(size=(2, 2))
    q = m @ m.T + 0.1 * np.eye(2)
    return float(q[0, 0]), float(q[0, 1]), float(q[1, 1])


def test_the_prediction_is_the_constant_velocity_model():
    """x <- F x, P <- F P F' + Q (white-noise acceleration), checked against the matrices."""
    from harstream.tracking import people as tp

    rng = np.random.default_rng(0)
    tr = PeopleTracker()
    step(tr, 0, legs_of([(1.0, 0.0), (3.0, 1.0)]))
    p0 = [_per_axis(rng) for _ in range(2)]
    x0 = rng.normal(size=(2, 4))
    assert tr.n_tracks == 2
    for t, x, p in zip(tr.tracks, x0, p0, strict=True):
        t.x, t.p, t.seen = x.tolist(), p, 0
    dt = 0.1
    tr._predict(int(dt * NS))
    F = np.eye(4)
    F[0, 2] = F[1, 3] = dt
    q = tp.ACCEL * np.array(
        [
            [dt**3 / 3, 0, dt**2 / 2, 0],
            [0, dt**3 / 3, 0, dt**2 / 2],
            [dt**2 / 2, 0, dt, 0],
            [0, dt**2 / 2, 0, dt],
        ]
    )
    np.testing.assert_allclose([t.x for t in tr.tracks], x0 @ F.T, atol=1e-12)
    got = np.array([_full(t.p) for t in tr.tracks])
    np.testing.assert_allclose(got, F @ np.array([_full(p) for p in p0]) @ F.T + q, atol=1e-12)


def test_the_correction_is_the_kalman_update():

    rng = np.random.default_rng(1)
    p3 = _per_axis(rng)
    p = _full(p3)
    x = rng.normal(size=4)
    t = Track(1, x.tolist(), p3, 0.0, 1, 0)
    z = np.array([0.3, -0.2])
    t.correct((0.3, -0.2), 0.1)
    H = np.eye(2, 4)
    S = H @ p @ H.T + 0.01 * np.eye(2)
    K = p @ H.T @ np.linalg.inv(S)
    np.testing.assert_allclose(t.x, x + K @ (z - H @ x), atol=1e-12)
    np.testing.assert_allclose(_full(t.p), p - K @ H @ p, atol=1e-12)


def _walk(weak: bool, still: bool = False) -> tuple[list[int], int]:
    """A walker (1 m/s; legs seen as one segment) whose segment the classifier scores 0.6 in
    every fourth scan and 0.4 (under the leg threshold, over WEAK_LEG) in the others; or, with
    ``still``, the same scores on a spot that stays put. The scans at which a person is shown,
    and the tracker's hits on its one track."""
    from harstream.tracking.people import WEAK_LEG

    assert WEAK_LEG <= 0.4  # the in-between scores are weak legs
    tr = PeopleTracker()
    shown = []
    for k in range(30):
        at = np.array([[1.0 if still else -2.0 + 0.1 * k, 3.0]])
        strong = k % 4 == 0
        none = np.zeros((0, 2))
        legs, sc = (at, np.array([0.6])) if strong else (none, np.zeros(0))
        w = (none if strong else at) if weak else None
        out = tr.update(
            k * DT,
            legs,
            sc,
            np.zeros((0, 2)),
            None,
            w,
            np.full(len(w), 0.4) if w is not None else None,
        )
        shown.append(len(out.ids))
    return shown, max((t.hits for t in tr.tracks), default=0)


def test_a_walking_tentative_track_takes_weak_legs_a_still_one_does_not() -> None:
    """Hysteresis for walkers: between its strong legs a walking track takes the weak ones and
    is confirmed sooner; without them, later (or never: its confidence decays in between); a
    spot that does not move takes none (furniture scored near the threshold)."""
    with_weak, _ = _walk(True)
    without, _ = _walk(False)
    assert sum(with_weak) > sum(without)
    assert with_weak.index(1) < (without.index(1) if 1 in without else 30)
    _, hits_still = _walk(True, still=True)
    _, hits_still_none = _walk(False, still=True)
    assert hits_still == hits_still_none  # the weak legs added no hit


def test_a_confirmed_track_hands_on_what_it_saw_while_tentative() -> None:
    """The scan that confirms a track gives its earlier detections (bag time, position,
    score), once: a person glimpsed for a few seconds keeps the seconds before the tracker was
    sure. A pair is confirmed on its third hit and hands on the first two."""
    tr = PeopleTracker(confirm_hits=3)
    handed = []
    for k in range(12):  # one leg-like segment walking at 1 m/s: confirmed once it moved 0.5 m
        xy = np.array([[-2.0 + 0.1 * k, 3.0]])
        out = tr.update(k * DT, xy, np.array([0.9]), np.zeros((0, 2)))
        handed.append(out.history)
    first = next(k for k, h in enumerate(handed) if h)
    assert [len(h) for h in handed[first + 1 :]] == [0] * (11 - first)  # once
    ((track, seen),) = handed[first]
    assert track == 1  # the one track there is
    assert [t for t, *_ in seen] == [k * DT for k in range(first)]  # every earlier scan's
    assert [round(x, 6) for _, x, _, _ in seen] == [round(-2.0 + 0.1 * k, 6) for k in range(first)]
    assert all(s == 0.9 for *_, s in seen)
    tr = PeopleTracker(confirm_hits=3)
    got = [step(tr, k, legs_of([(3.0, 0.0)])) for k in range(4)]
    assert [len(g.history) for g in got] == [0, 0, 1, 0]
    assert [t for t, *_ in got[2].history[0][1]] == [0, DT]
    assert got[2].history[0][0] == got[2].ids[0]
