"""The presence method over positions at once: the robot's views per time stamp."""

from __future__ import annotations

import numpy as np
import pytest

from harstream.geometry.occupancy import OccupancyMap
from harstream.observation import Observations
from harstream.presence import batch
from harstream.presence.model import PresenceModel
from harstream.presence.params import PresenceParams

NS = 1_000_000_000


def _views(obs: Observations, params: PresenceParams, occupancy=None) -> PresenceModel:
    """batch._robot_views as find_presence calls it, on a model of its own."""
    model = PresenceModel(params)
    order = np.argsort(obs.t_ns, kind="stable")
    stamps, first = np.unique(obs.t_ns[order], return_index=True)
    gaps = np.diff(stamps, append=stamps[-1]) / NS
    gaps[-1] = float(np.median(gaps[:-1]))
    valid = np.ones(len(obs), bool)
    known = np.isfinite(obs.robot_xy).all(axis=1)
    batch._robot_views(model, obs, order, stamps, first, gaps, valid, known, occupancy)
    return model


def _seconds_at(model: PresenceModel, xy) -> list[float]:
    grid = model.coverage.grid
    return grid.values_at(grid.cell_of(np.asarray(xy, float))).tolist()


def test_each_stamp_sees_its_own_people_for_its_own_time():
    """A robot standing at the origin; someone 6 m east at 0 s (1 s to the next stamp), 6 m
    north at 1 s (3 s to the next), nobody at 4 s: beyond the 4 m view, each place is observed
    for its own stamp's time only, through the footprint of who was seen there."""
    t = np.array([0, 1, 4]) * NS
    obs = Observations(
        t_ns=t,
        xy=np.array([[6.0, 0.0], [0.0, 6.0], [np.nan, np.nan]]),
        source=np.array(["positions"] * 3),
        robot_xy=np.zeros((3, 2)),
        score=np.full(3, np.nan),
    )
    valid_rows = np.array([True, True, False])
    model = PresenceModel(PresenceParams(view_range=4.0, max_range=8.0))
    order = np.arange(3)
    stamps, first = np.unique(t, return_index=True)
    gaps = np.array([1.0, 3.0, 2.0])
    known = np.ones(3, bool)
    batch._robot_views(model, obs, order, stamps, first, gaps, valid_rows, known, None)
    east, north, near = _seconds_at(model, [[6.0, 0.0], [0.0, 6.0], [1.0, 1.0]])
    assert (east, north, near) == (1.0, 3.0, 6.0)


def test_a_wall_hides_what_is_behind_it_from_the_robot():
    """A map with a wall at x = 2 m: the robot at the origin observes 1 m east, not 3 m."""
    data = np.zeros((100, 100), np.int8)
    data[:, 70] = 100  # x = 2.0 .. 2.05 m (origin -1.5 m, 5 cm cells)
    walls = OccupancyMap(data, 0.05, (-1.5, -2.5, 0.0))
    t = np.array([0, 1]) * NS
    obs = Observations(
        t_ns=t,
        xy=np.array([[0.5, 0.5], [0.5, 0.5]]),
        source=np.array(["positions"] * 2),
        robot_xy=np.zeros((2, 2)),
        score=np.full(2, np.nan),
    )
    params = PresenceParams(view_range=4.0)
    seen = _seconds_at(_views(obs, params, walls), [[1.0, 0.0], [3.0, 0.0]])
    open_ = _seconds_at(_views(obs, params, None), [[1.0, 0.0], [3.0, 0.0]])
    assert seen[0] == open_[0] == 2.0 and open_[1] == 2.0 and seen[1] == 0.0


def _obs(t_s, xy, robot=None, source="positions"):
    t = np.round(np.asarray(t_s, float) * NS).astype(np.int64)
    return Observations.create(t, np.asarray(xy, float), source=source, robot_xy=robot)


def test_each_position_stands_for_the_time_to_the_next_stamp_the_last_for_the_median():
    """Gaps 0.5, 0.2, 0.2, 0.9 s and a 3 s one capped at MAX_PERIOD_S (1 s); the last
    stamp stands for the median gap (0.5 s); one stamp alone stands for nothing."""
    from harstream.presence.params import MAX_PERIOD_S

    assert MAX_PERIOD_S == 1.0
    t = np.cumsum([0.0, 0.5, 0.2, 0.2, 0.9, 3.0])
    xy = np.tile([2.0, 2.0], (6, 1))
    r = batch.find_presence(_obs(t, xy), PresenceParams(), track=np.full(6, 4))
    moved = r.totals["dwell_person_s"] + r.totals["transit_person_s"]
    assert moved == pytest.approx(0.5 + 0.2 + 0.2 + 0.9 + 1.0 + 0.5)
    gaps = np.array([0.5, 0.2, 0.2, 0.9])  # four stamps and a fifth: the median of four
    r4 = batch.find_presence(_obs(np.r_[0, np.cumsum(gaps)], xy[:5]), PresenceParams())
    seconds = r4.totals["dwell_person_s"] + r4.totals["transit_person_s"]
    assert seconds == pytest.approx(gaps.sum() + np.median(gaps))
    two = batch.find_presence(_obs([0.0, 0.3], xy[:2]), PresenceParams())
    assert two.totals["dwell_person_s"] + two.totals["transit_person_s"] == pytest.approx(0.6)
    one = batch.find_presence(_obs([5.0], xy[:1]), PresenceParams())
    assert one.totals["dwell_person_s"] + one.totals["transit_person_s"] == 0.0
    none = batch.find_presence(_obs(np.zeros(0), np.zeros((0, 2))), PresenceParams())
    assert none.status.tolist() == [] and none.hars == [] and none.track.dtype == np.int64


def test_given_ids_rejected_rows_and_the_result_fields():
    """Given track ids are kept (two people at one place, ids 7 and 9, stay two tracks); rows
    rejected beyond max_range keep track -1, rate NaN and HAR -1; the others in the HAR hold
    its id and their cell's rate; the parameters and timing come back."""
    n = 400
    t = np.repeat(np.arange(n // 2, dtype=np.int64), 2) * 0.5
    xy = np.tile([3.0, 3.0], (n, 1)) + np.random.default_rng(1).normal(0, 0.02, (n, 2))
    robot = np.tile([1.5, 3.0], (n, 1))
    robot[:20] = [7.5, 3.0]  # 4.5 m away: beyond a 4 m max_range (not the default 5 m)
    ids = np.tile([7, 9], n // 2)
    p = PresenceParams(max_range=4.0)
    r = batch.find_presence(_obs(t, xy, robot), p, track=ids)
    assert r.params is p and set(r.seconds) == {"presence"} and 0 <= r.seconds["presence"] < 60
    assert r.status[:20].tolist() == ["out_of_range"] * 20
    assert r.track[:20].tolist() == [-1] * 20 and np.isnan(r.rate[:20]).all()
    assert (r.cluster[:20] == -1).all() and r.track.dtype == np.int64
    kept = r.track[20:]
    assert len(set(kept[::2].tolist())) == len(set(kept[1::2].tolist())) == 1
    assert kept[0] != kept[1]  # 7 and 9: two tracks, not chained into one
    (har,) = r.hars
    assert (r.cluster[20:] == har.id).all() and np.isfinite(r.rate[20:]).all()
    assert r.totals["dwell_person_s"] == pytest.approx((n - 20) * 0.5, rel=0.01)


def test_the_map_cuts_the_robots_view_in_a_file_run():
    data = np.zeros((100, 100), np.int8)
    data[:, 70] = 100  # a wall at x = 2 m
    walls = OccupancyMap(data, 0.05, (-1.5, -2.5, 0.0))
    t = np.arange(10) * 0.5
    obs = _obs(t, np.tile([0.5, 0.5], (10, 1)), np.zeros((10, 2)))
    p = PresenceParams(view_range=4.0)
    cut = batch.find_presence(obs, p, walls).totals["observed_m2_s"]
    free = batch.find_presence(obs, p).totals["observed_m2_s"]
    assert 0 < cut < 0.9 * free  # a 4 m disc loses the fifth beyond x = 2 m


def test_the_order_of_one_stamps_rows_changes_nothing():
    """Rows that share a stamp (one message) in any order: the same statuses and tracks."""
    rng = np.random.default_rng(3)
    t = np.repeat(np.arange(60) * 0.5, 20)  # 20 people per message: an unstable sort reorders
    xy = np.tile(rng.uniform(0, 10, (20, 2)), (60, 1)) + rng.normal(0, 0.02, (1200, 2))
    a = batch.find_presence(_obs(t, xy), PresenceParams())
    perm = np.concatenate([rng.permutation(20) + 20 * k for k in range(60)])
    b = batch.find_presence(_obs(t[perm], xy[perm]), PresenceParams())
    assert a.status[perm].tolist() == b.status.tolist()
    assert len(a.hars) == len(b.hars) and a.totals == pytest.approx(b.totals)


def test_two_sources_at_one_place_are_chained_apart():
    t = np.repeat(np.arange(40) * 0.5, 2)
    xy = np.tile([[2.0, 2.0], [6.0, 2.0]], (40, 1))
    obs = _obs(np.r_[t, t], np.r_[xy, xy], source=np.repeat(["camera", "laser"], 80))
    r = batch.find_presence(obs, PresenceParams())
    cam, las = set(r.track[:80].tolist()), set(r.track[80:].tolist())
    assert len(cam) == len(las) == 2 and not cam & las


def test_a_fixed_observer_with_a_half_life_is_stamped_at_the_end():
    """Forgetting: the fixed observer's box is seen at the last stamp (no decay of it), the
    dwell decays to the end of the file."""
    h = 60.0
    t = np.arange(240) * 1.0
    xy = np.tile([2.0, 2.0], (240, 1)) + np.random.default_rng(2).normal(0, 0.02, (240, 2))
    p, forget = PresenceParams(), PresenceParams(half_life_s=h)
    plain = batch.find_presence(_obs(t, xy), p, track=np.full(240, 1))
    decayed = batch.find_presence(_obs(t, xy), forget, track=np.full(240, 1))
    assert decayed.totals["observed_m2_s"] == pytest.approx(plain.totals["observed_m2_s"])
    want = np.exp2((t - t[-1]) / h).sum()  # 1 s each, decayed to the last stamp
    assert decayed.totals["dwell_person_s"] == pytest.approx(want, rel=1e-9)
