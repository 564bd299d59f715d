"""The clutter map: a local, decaying occupancy grid of the segments that are not legs."""

from __future__ import annotations

import numpy as np

from harstream.tracking import clutter as cm
from harstream.tracking.clutter import CLUTTER_HALF_LIFE_S, CLUTTER_MIN, ClutterMap

NS = 1_000_000_000
SPOT = [[1.575, -0.975]]  # the middle of a cell


def _seen(m: ClutterMap, t_s: float, others: list[list[float]], legs=()) -> None:
    m.add(int(t_s * NS), list(legs), others)


def test_a_spot_seen_as_no_leg_often_enough_is_clutter_and_fades():
    m = ClutterMap()
    n = int(CLUTTER_MIN)
    for _ in range(n - 1):
        _seen(m, 0.0, SPOT)
    assert not m.at(np.array(SPOT), 0)[0]  # one sighting short
    _seen(m, 0.0, SPOT)
    assert m.at(np.array(SPOT), 0)[0]  # (counted at their own times: none later)
    assert not m.at(np.array(SPOT), int(0.1 * NS))[0]  # a little decayed, under CLUTTER_MIN
    assert not m.at(np.array([[1.575 + 0.15, -0.975]]), 0)[0]  # the next cell


def test_a_spot_seen_as_a_leg_as_often_is_not_clutter():
    m = ClutterMap()
    for k in range(10):
        _seen(m, 0.1 * k, SPOT, legs=SPOT if k % 2 else ())  # 10 non-leg, 5 leg sightings
    assert m.at(np.array(SPOT), NS)[0]  # 10 >= 0.5 * 15
    for k in range(10, 16):
        _seen(m, 0.1 * k, [], legs=SPOT)  # 11 leg sightings now
    assert not m.at(np.array(SPOT), 2 * NS)[0]


def test_the_grid_moves_with_the_returns_and_forgets_what_it_leaves():
    m = ClutterMap()
    side = cm.GRID_CELLS * cm.CLUTTER_CELL
    near, far = [[0.075, 0.075]], [[0.35 * side + 0.075, 0.075]]
    for k in range(6):
        _seen(m, 0.1 * k, near + far)  # the grid is centred on their middle (far's cell)
    assert m.at(np.array(near + far), NS).all() and m.moves == 1
    away = [[0.7 * side + 0.075, 0.075]]  # the scans' middle leaves the grid's middle half
    for k in range(6):
        _seen(m, 1.0 + 0.1 * k, away)
    assert m.moves == 2
    got = m.at(np.array(near + far + away), 2 * NS)
    assert got.tolist() == [False, True, True]  # forgotten, moved with it, learnt there


def test_a_scan_wider_than_the_grid_does_not_move_it_every_scan():
    """A long-range scanner driven 200 m: each scan's segments span 140 m (more than the
    grid), their middle at the robot; the grid moves every 30 m or so, and a chair's leg the
    robot passes is learnt as clutter."""
    m = ClutterMap()
    chair = [100.075, 1.075]
    clutter_there = []
    for k in range(2000):  # 10 scans a second at 1 m/s
        x = 0.1 * k
        others = [[x - 70.0, 3.0], [x - 5.0, 3.0], [x, 3.0], [x + 5.0, 3.0], [x + 70.0, 3.0]]
        if abs(x - chair[0]) < 5.0:
            others.append(chair)
        _seen(m, 0.1 * k, others)
        if abs(x - chair[0]) < 1.0:
            clutter_there.append(bool(m.at(np.array([chair]), int(0.1 * k * NS))[0]))
    assert 5 <= m.moves <= 10
    assert all(clutter_there)


def test_weeks_of_bag_time_keep_the_counts_finite():
    m = ClutterMap()
    t0 = 1.7e9
    for k in range(6):
        _seen(m, t0 + 0.1 * k, SPOT)
    late = t0 + 3 * cm._REBASE * CLUTTER_HALF_LIFE_S  # the epoch moves (more than once)
    for k in range(3):
        _seen(m, late + 0.1 * k, SPOT)
    assert np.isfinite(m._counts).all()
    assert not m.at(np.array(SPOT), int((late + 1) * NS))[0]  # the old sightings are gone
    for k in range(3, 6):
        _seen(m, late + 0.1 * k, SPOT)
    assert m.at(np.array(SPOT), int((late + 1) * NS))[0]


def test_the_counts_halve_every_half_life():
    m = ClutterMap()
    for _ in range(2 * int(CLUTTER_MIN)):
        _seen(m, 10.0, SPOT)
    h = CLUTTER_HALF_LIFE_S
    assert m.at(np.array(SPOT), int((10.0 + h) * NS))[0]  # exactly CLUTTER_MIN left
    assert not m.at(np.array(SPOT), int((10.0 + h + 0.1) * NS))[0]
