"""The presence stage as a whole: batch positions, a fixed observer, sigma=auto, the field of
view of a positions-only detector."""

from __future__ import annotations

import math

import numpy as np
import pytest

from harstream.observation import Observations
from harstream.presence.batch import find_presence
from harstream.presence.fov import FieldOfView
from harstream.presence.model import PresenceModel
from harstream.presence.params import PresenceParams

NS = 1_000_000_000


def _seated_and_walkers(robot: bool, seconds: float = 600.0, rate_hz: float = 2.0):
    """Two desks (one busy, one used a third of the time) and walkers along y = 6."""
    rng = np.random.default_rng(3)
    t, xy = [], []
    for k in range(int(seconds * rate_hz)):
        s = k / rate_hz
        if (s / 120) % 1 < 0.9:
            t.append(s)
            xy.append(rng.normal((2.0, 2.0), 0.1))
        if (s / 90) % 1 < 0.35:
            t.append(s)
            xy.append(rng.normal((7.0, 2.0), 0.1))
        if s % 15 < 8:
            t.append(s)
            xy.append((1.0 + 1.0 * (s % 15), 6.0))
    t_ns = np.round(np.array(t) * NS).astype(np.int64)
    robot_xy = np.tile([4.5, 3.5], (len(t), 1)) if robot else None
    return Observations.create(t_ns, np.array(xy), "positions", robot_xy)


@pytest.mark.parametrize("robot", [True, False])
def test_batch_finds_both_desks_not_the_walkers(robot):
    obs = _seated_and_walkers(robot)
    r = find_presence(obs, PresenceParams())
    assert r.observer == ("sensors" if robot else "fixed")
    centres = sorted(tuple(np.round(h.centroid).astype(int).tolist()) for h in r.hars)
    assert centres == [(2, 2), (7, 2)]
    walkers = np.isclose(obs.xy[:, 1], 6.0)
    assert (r.status[walkers] == "transit").mean() > 0.95
    assert (r.cluster[walkers] == -1).all()
    busy, quiet = sorted(r.hars, key=lambda h: h.centroid[0])
    assert busy.rate > quiet.rate > 0.2 and quiet.rate_low > 0.08
    assert 0.5 < busy.area_m2 / quiet.area_m2 < 2.0  # the outline follows each place, not the peak


def test_sigma_auto_never_collapses_below_the_noise_and_says_how_it_chose():
    obs = _seated_and_walkers(True)
    r = find_presence(obs, PresenceParams(sigma="auto"))
    assert r.sigma >= 0.2  # the cell; the positions' noise floor is 0.1 m
    assert r.sigma_note.startswith("auto: LSCV on") and "floor" in r.sigma_note


def test_field_of_view_is_learnt_from_where_people_were_seen():
    fov = FieldOfView()
    fov.add(np.radians(np.random.default_rng(0).uniform(-30, 30, 1000)))  # a camera
    # (a 5 m reach given: the detector's own, learnt from these sightings at 2 m, is 2.1 m)
    rays = fov.rays(yaw=math.pi / 2, n_rays=36)  # robot facing +y: rays near 90 degrees
    seen = np.flatnonzero(rays) * 10
    assert seen.min() >= 50 and seen.max() <= 130
    model = PresenceModel(PresenceParams(max_range=5.0))
    rng = np.random.default_rng(1)
    poses = np.tile([0.0, 0.0, 0.0], (400, 1))
    seen_pts = [np.array([[2.0, rng.uniform(-0.5, 0.5)]]) for _ in range(400)]  # all ahead
    model.observe_discs(poses, np.full(400, 0.1), np.arange(400) * NS // 10, None, seen_pts)
    assert model.field_of_view_deg <= 60  # +-14 degrees seen, a sector more either side
    grid = model.coverage.grid
    ahead, behind = grid.values_at(grid.cell_of(np.array([[3.0, 0.0], [-3.0, 0.0]])))
    assert ahead == pytest.approx(40.0) and behind == 0.0


def test_sigma_auto_thins_one_position_per_track_per_tau_and_floors_lscv():
    """_thin and _resolve_sigma exactly (mutation survivors of presence/model.py)."""
    from harstream.density.bandwidth import lscv_sigma
    from harstream.presence.model import MIN_AUTO_SIGMA, PresenceModel
    from harstream.presence.params import NOISE, PresenceParams

    params = PresenceParams(sigma="auto", cell=0.05)
    tau = int(params.tau_s * 1e9)
    m = PresenceModel(params)
    m._thin(
        np.array([1, 1, 1, 2, 1]),
        np.array([0, tau - 1, tau, 0, 2 * tau]),
        np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0], [3.0, 3.0], [4.0, 4.0]]),
    )
    assert m._thin_xy == [(0.0, 0.0), (2.0, 2.0), (3.0, 3.0), (4.0, 4.0)]
    rng = np.random.default_rng(4)
    pts = rng.normal(0, 0.6, (MIN_AUTO_SIGMA, 2))
    for sources, floor in (({"camera"}, NOISE["camera"]), ({"sonar"}, 0.1), (set(), 0.05)):
        m = PresenceModel(params)
        m.sources = set(sources)
        m._thin_xy = [tuple(p) for p in pts[:-1].tolist()]
        assert m._resolve_sigma(final=False) == floor and math.isnan(m.sigma)  # not yet: 29
        m._thin_xy.append(tuple(pts[-1].tolist()))
        got = m._resolve_sigma(final=False)  # 30 thinned positions: chosen now, once
        assert got == m.sigma == max(floor, lscv_sigma(pts)) and m._thin_xy == []
        assert m._resolve_sigma(final=True) == got
    for few in ([(1.0, 2.0)], [(1.0, 2.0)] * 5, []):  # one, identical or none at the end
        m = PresenceModel(params)
        m.sources = {"camera"}
        m._thin_xy = list(few)
        assert m._resolve_sigma(final=True) == NOISE["camera"]
    line = [(0.0, float(y)) for y in rng.normal(0, 1.0, 40)]  # spread along y alone
    m = PresenceModel(params)
    m._thin_xy = list(line)
    assert m._resolve_sigma(final=True) == max(0.05, lscv_sigma(np.array(line)))


def _observed(model, xy) -> np.ndarray:
    grid = model.coverage.grid
    return grid.values_at(grid.cell_of(np.atleast_2d(np.asarray(xy, np.float64))))


def test_given_positions_observe_a_disc_each_message_counted_once():
    """observe_discs: every message's seconds land on the robot's own cell, whether messages
    share a view (within half a second, at one place, seeing nobody) or not; nothing beyond
    the view range; a zero-second or unplaced message adds nothing."""
    from harstream.presence.model import PresenceModel
    from harstream.presence.params import PresenceParams

    m = PresenceModel(PresenceParams())
    reach = m.params.reach
    n = 12
    t = 10**9 + np.arange(n, dtype=np.int64) * 300_000_000  # 0.3 s apart: windows of 0.5 s
    poses = np.tile([[4.0, 5.0, np.nan]], (n, 1))
    secs = np.full(n, 0.25)
    secs[3] = 0.0
    seen = [np.zeros((0, 2))] * n
    seen[8] = np.array([[6.5, 5.0]])  # one message saw someone
    m.observe_discs(poses, secs, t, None, seen)
    assert _observed(m, [4.0, 5.0])[0] == pytest.approx(secs.sum())
    assert _observed(m, [4.0 + reach - 0.3, 5.0])[0] == pytest.approx(secs.sum())
    assert _observed(m, [4.0 + reach + 1.5, 5.0])[0] == 0.0
    assert _observed(m, [4.0, 5.0 - reach - 1.5])[0] == 0.0
    u = PresenceModel(PresenceParams())
    u.observe_discs(np.array([[np.nan, np.nan, 0.0]]), np.array([2.0]), t[:1], None, seen[:1])
    assert u.coverage.grid.total() == 0.0


def test_a_parked_robot_sees_as_far_as_its_detector_is_learnt_to_reach():
    """A robot that never moves, a given detector that reports people out to 7 m: until its
    reach is learnt the disc is the default 5 m, afterwards 7 m — the disc cached for the robot's
    cell must follow the reach (it once kept the first 5 m disc for good: a desk at 6.5 m was
    observed only where someone was seen, its rate 3 person-s per s, and two desks merged)."""
    from harstream.presence.model import PresenceModel
    from harstream.presence.params import PresenceParams
    from harstream.presence.reach import MIN_SEEN

    m = PresenceModel(PresenceParams())
    assert m.given_reach == pytest.approx(5.0)
    n = 4 * MIN_SEEN
    t = 10**9 + np.arange(n, dtype=np.int64) * 10**9  # one message a second, each its own view
    poses = np.tile([[0.0, 0.0, np.nan]], (n, 1))
    seen = [np.array([[7.0 * np.cos(a), 7.0 * np.sin(a)]]) for a in np.linspace(0, 6, n)]
    for k in range(0, n, 10):  # in batches, as the engine hands them on
        m.observe_discs(poses[k : k + 10], np.ones(10), t[k : k + 10], None, seen[k : k + 10])
    assert m.given_reach >= 6.9
    far = _observed(m, [0.0, -6.5])[0]  # nobody was ever seen there
    assert far >= n - MIN_SEEN - 10  # seen from the batch that learnt the reach on


def test_the_learnt_field_of_view_turns_with_the_robot():
    """Detections always straight ahead of a robot that turns: once MIN_SEEN are counted, its
    later discs cover what is ahead of it and not what is behind."""
    from harstream.presence.fov import MIN_SEEN
    from harstream.presence.model import PresenceModel
    from harstream.presence.params import PresenceParams

    m = PresenceModel(PresenceParams(max_range=5.0))
    n = MIN_SEEN
    yaw = np.linspace(0, 6 * np.pi, n)
    xy = np.column_stack([10.0 + np.cos(yaw), -3.0 + np.sin(yaw)])  # 1 m ahead, as it turns
    poses = np.column_stack([np.full(n, 10.0), np.full(n, -3.0), yaw])
    t = 10**9 + np.arange(n, dtype=np.int64) * 10**9
    m.observe_discs(poses, np.zeros(n), t, None, [p[None, :] for p in xy])
    assert m._sectors is not None and m._sectors.sum() <= 4 and m._sectors[0]
    north = np.array([[20.0, 30.0, np.pi / 2]])  # facing north, 2 s later
    m.observe_discs(north, np.array([5.0]), np.array([t[-1] + 2 * 10**9]), None, [np.zeros((0, 2))])
    assert _observed(m, [20.0, 32.0])[0] == pytest.approx(5.0)  # ahead
    assert _observed(m, [20.0, 28.0])[0] == 0.0  # behind
    assert _observed(m, [22.0, 30.0])[0] == 0.0  # beside


def test_detections_get_track_ids_chained_or_given():
    """detect: positions with a track id of their own (>= 0, 0 included) keep it, per source;
    the others are chained; internal ids count from 1 in order of first appearance."""
    from harstream.presence.model import ID_FORGET_NS, PresenceModel
    from harstream.presence.params import PresenceParams

    m = PresenceModel(PresenceParams(max_range=5.0))
    t = np.array([1, 1, 2, 2, 3], np.int64) * 10**9
    xy = np.array([[0.0, 0.0], [5.0, 5.0], [0.05, 0.0], [5.0, 5.05], [0.1, 0.0]])
    known = np.array([-1, 0, -1, 0, 7])
    m.detect("positions", np.arange(5), t, xy, np.full(5, 0.5), known)
    ids = sorted(m._ids.items(), key=lambda kv: kv[1])
    assert [(name[:2], v) for name, v in ids] == [
        (("positions", "chained"), [1, 2 * 10**9]),  # the id, and when it was last seen
        (("positions", "given"), [2, 2 * 10**9]),
        (("positions", "given"), [3, 3 * 10**9]),
    ]
    assert (ids[1][0][2], ids[2][0][2]) == (0, 7)  # the file's own ids, 0 included
    held = {tid: rec.key.tolist() for tid, rec in m.motion._tracks.items()}
    assert held == {1: [0, 2], 2: [1, 3], 3: [4]}
    assert m._n_valid == 5 and m.sources == {"positions"}
    m.detect("camera", np.arange(5, 7), t[:2] + 5 * 10**9, xy[:2], np.full(2, 0.5))
    assert m._n_valid == 7 and m.sources == {"positions", "camera"}
    assert sorted(v[0] for v in m._ids.values()) == [1, 2, 3, 4, 5]  # two camera chains
    assert {w for s, w, _ in m._ids if s == "camera"} == {"chained"}
    m.detect("camera", np.zeros(0, np.int64), t[:0], xy[:0], np.zeros(0))
    assert m._n_valid == 7
    # an id not seen for an hour of bag time is let go (a watch of weeks): seen again, it is
    # a new track; one seen since keeps its id
    later = 6 * 10**9 + ID_FORGET_NS + 1  # past the camera chains (6 s) too
    m.detect(
        "positions", np.array([7]), np.array([later - 10]), xy[4:5], np.full(1, 0.5), known[4:]
    )
    m.update(later)
    assert sorted(v[0] for v in m._ids.values()) == [3]
    m.detect("positions", np.array([8]), np.array([later]), xy[1:2], np.full(1, 0.5), known[1:2])
    assert m._ids[("positions", "given", 0)][0] == 6 and m._ids[("positions", "given", 7)][0] == 3


def test_find_presence_over_a_file_counts_every_second_once():
    """find_presence by hand: each position stands for the time to the next stamp (at most
    MAX_PERIOD_S; the last, the median), a fixed observer sees its box for the whole span plus
    one period; input order is kept; the range limit and the map apply; given ids are used."""
    from harstream.geometry.occupancy import OccupancyMap
    from harstream.observation import Observations
    from harstream.presence.batch import _fixed_view, find_presence
    from harstream.presence.params import MAX_PERIOD_S, PresenceParams

    rng = np.random.default_rng(0)
    n = 60
    t = 10**9 + np.arange(n, dtype=np.int64) * 10**9
    t[30:] += 40 * 10**9  # a 41 s gap after the 30th: capped
    xy = np.array([2.0, 2.0]) + rng.normal(0, 0.02, (n, 2))
    order = rng.permutation(n)  # the file is not in time order
    obs = Observations.create(t[order], xy[order])
    p = PresenceParams(max_range=5.0)
    r = find_presence(obs, p, track=np.full(n, 3))
    periods = np.r_[np.ones(29), min(41.0, MAX_PERIOD_S), np.ones(29), 1.0]
    assert r.totals["dwell_person_s"] == pytest.approx(periods.sum())
    assert r.totals["transit_person_s"] == 0.0 and (r.status == "dwell").all()
    assert r.observer == "fixed" and len(r.hars) == 1 and set(r.track.tolist()) == {1}
    lo, hi = _fixed_view(xy)
    cells = np.prod(np.floor(hi / p.cell) - np.floor(lo / p.cell) + 1)
    span = (t[-1] - t[0]) / 1e9 + 1.0  # the span and one median period
    assert r.totals["observed_m2_s"] == pytest.approx(cells * p.cell**2 * span)
    assert r.totals["looked_s"] == pytest.approx(span)  # one fixed observer: looked = the span
    assert r.obs.t_ns.tolist() == t[order].tolist()  # rows in input order
    # a robot 6 m away (beyond the 5 m range) for the first ten rows, in a map's wall for two
    robot = np.tile([2.0, 2.0], (n, 1))
    robot[:10] = [8.0, 2.0]
    grid = np.zeros((50, 50), np.int8)
    grid[20, 20] = 100  # the cell at (2.0..2.1, 2.0..2.1)
    moved = xy.copy()
    moved[40:42] = [2.05, 2.05]
    obs2 = Observations.create(t, moved, robot_xy=robot)
    r2 = find_presence(obs2, p, OccupancyMap(grid, 0.1), track=np.full(n, 3))
    assert r2.status[:10].tolist() == ["out_of_range"] * 10
    assert r2.status[40:42].tolist() == ["occupied"] * 2
    assert r2.observer == "sensors"


def test_online_updates_report_what_was_settled_and_found():
    """PresenceModel.update, field by field (mutation survivors): a person sitting at a desk
    for 4 minutes and a walker, a fixed observer; an update part-way settles only what is
    known, the final one everything; rows, statuses, tracks, counts, the HAR and its event,
    the heatmaps, and the dwell / transit person-seconds."""
    from harstream.presence.model import PresenceModel
    from harstream.presence.params import PresenceParams
    from harstream.presence.result import DWELL, TRANSIT

    rng = np.random.default_rng(2)
    m = PresenceModel(PresenceParams(), heatmap=True)
    n = 240
    t = 10**9 + np.arange(n, dtype=np.int64) * 10**9
    desk = np.array([3.0, 3.0]) + rng.normal(0, 0.03, (n, 2))
    walk = np.column_stack([np.linspace(0.0, 8.0, 9), np.full(9, 6.0)])  # 1 m/s along y = 6
    m.observe_everything(np.array([-1.0, -1.0]), np.array([10.0, 8.0]), 250.0, int(t[-1]))
    m.detect("positions", np.arange(n), t, desk, np.ones(n), np.full(n, 5))
    m.detect("positions", np.arange(n, n + 9), t[:9], walk, np.ones(9), np.full(9, 6))
    mid = m.update(int(t[119]))
    assert mid.t_ns == t[119] and mid.n_valid == n + 9
    assert 0 < len(mid.rows) < n + 9 and set(mid.rows.tolist()) <= set(range(n + 9))
    assert mid.n_used == int((mid.status == DWELL).sum())
    assert set(mid.heatmaps) == {"coverage", "rate", "density"} and mid.track is not None
    units = {k: (h.unit, h.top) for k, h in mid.heatmaps.items()}
    assert units["rate"] == ("person-s per observed s", 1.0)  # the rate's scale is fixed
    assert units["coverage"][0] == "seconds observed" and units["coverage"][1] > 1.0
    assert units["density"][0] == "dwell person-s within sigma"
    end = m.update(int(t[-1]), final=True)
    rows = np.r_[mid.rows, end.rows]
    assert sorted(rows.tolist()) == list(range(n + 9))  # every row settled exactly once
    status = dict(zip(rows.tolist(), np.r_[mid.status, end.status].tolist(), strict=True))
    assert {status[k] for k in range(n)} == {DWELL}
    assert {status[k] for k in range(n, n + 9)} == {TRANSIT}
    tracks = dict(zip(rows.tolist(), np.r_[mid.track, end.track].tolist(), strict=True))
    desk_ids, walk_ids = {tracks[k] for k in range(n)}, {tracks[k] for k in range(n, n + 9)}
    assert len(desk_ids) == len(walk_ids) == 1 and desk_ids != walk_ids
    assert end.n_used == n and end.n_valid == n + 9
    assert len(end.hars) == 1 and np.hypot(*(end.hars[0].centroid - [3.0, 3.0])) < 0.3
    appeared = [e for e in [*mid.events, *end.events] if e.kind == "appeared"]
    assert len(appeared) == 1 and appeared[0].har_id == end.hars[0].id
    assert appeared[0].t_ns in (t[119], t[-1])
    assert m.totals()["dwell_person_s"] == pytest.approx(n)
    assert m.totals()["transit_person_s"] == pytest.approx(9)


def test_views_are_shared_only_by_messages_that_saw_nobody_at_one_place_and_heading():
    """Messages at one cell that saw nobody share a view; one that saw someone keeps its own
    (the footprint where it saw them counts even beyond the view range); with a learnt field
    of view, another heading is another view."""
    from harstream.presence.fov import MIN_SEEN
    from harstream.presence.model import PresenceModel
    from harstream.presence.params import PresenceParams

    m = PresenceModel(PresenceParams(max_range=5.0))
    far_person = np.array([[4.0 + 9.0, 5.0]])  # 9 m east: only its footprint is observed
    poses = np.array([[4.0, 5.0, np.nan], [4.0, 5.0, np.nan], [4.0, 5.0, np.nan]])
    t = np.array([1, 3, 5], np.int64) * 10**9  # separate windows
    m.observe_discs(
        poses, np.array([1.0, 2.0, 4.0]), t, None, [np.zeros((0, 2)), far_person, np.zeros((0, 2))]
    )
    assert _observed(m, [4.0, 5.0])[0] == pytest.approx(7.0)
    assert _observed(m, far_person[0])[0] == pytest.approx(2.0)
    # a learnt field of view straight ahead; then one cell, two headings, nobody seen
    h = PresenceModel(PresenceParams(max_range=5.0))
    n = MIN_SEEN
    yaw = np.linspace(0, 4 * np.pi, n)
    ahead = np.column_stack([10.0 + np.cos(yaw), 10.0 + np.sin(yaw)])
    h.observe_discs(
        np.column_stack([np.full(n, 10.0), np.full(n, 10.0), yaw]),
        np.zeros(n),
        10**9 + np.arange(n) * 10**9,
        None,
        [p[None, :] for p in ahead],
    )
    t2 = np.array([500, 502], np.int64) * 10**9
    turn = np.array([[30.0, 30.0, 0.0], [30.0, 30.0, np.pi]])  # east, then west
    h.observe_discs(turn, np.array([3.0, 5.0]), t2, None, [np.zeros((0, 2))] * 2)
    assert _observed(h, [32.0, 30.0])[0] == pytest.approx(3.0)  # east: the first only
    assert _observed(h, [28.0, 30.0])[0] == pytest.approx(5.0)  # west: the second only


def test_messages_within_half_a_second_share_the_first_ones_view():
    """observe_discs groups messages by DISC_VIEW_NS windows from the first one: two poses
    0.2 s apart (one window) make one disc at the first pose for both their seconds; 0.6 s
    apart, two discs. No messages: nothing observed."""
    from harstream.presence.model import DISC_VIEW_NS, PresenceModel
    from harstream.presence.params import PresenceParams

    assert DISC_VIEW_NS == 500_000_000
    nobody = [np.zeros((0, 2))] * 2
    poses = np.array([[0.0, 0.0, np.nan], [3.0, 0.0, np.nan]])
    reach = PresenceParams(view_range=2.0)
    together, apart = PresenceModel(reach), PresenceModel(reach)
    base = 1_700_000_000 * 10**9 + 450_000_000  # windows counted from the first message
    together.observe_discs(
        poses, np.array([1.0, 2.0]), np.array([base, base + 2 * 10**8]), None, nobody
    )
    apart.observe_discs(
        poses, np.array([1.0, 2.0]), np.array([base, base + 6 * 10**8]), None, nobody
    )
    assert _observed(together, [[0.0, 0.0], [4.5, 0.0]]).tolist() == [3.0, 0.0]
    assert _observed(apart, [[0.0, 0.0], [4.5, 0.0]]).tolist() == [1.0, 2.0]
    empty = PresenceModel(reach)
    empty.observe_discs(np.zeros((0, 3)), np.zeros(0), np.zeros(0, np.int64), None, [])
    assert empty.coverage.grid.n_tiles == 0


def test_the_field_of_view_is_learnt_from_headed_sightings_only_once_enough():
    """Sightings without a heading teach nothing; the view is fixed once MIN_SEEN headed
    sightings are in (360 degrees until then)."""
    from harstream.presence.fov import MIN_SEEN
    from harstream.presence.model import PresenceModel
    from harstream.presence.params import PresenceParams

    m = PresenceModel(PresenceParams())
    n = MIN_SEEN
    ahead = [np.array([[11.0, 10.0]])] * n
    headless = np.column_stack([np.full(n, 10.0), np.full(n, 10.0), np.full(n, np.nan)])
    m.observe_discs(headless, np.ones(n), np.arange(n) * 10**9, None, ahead)
    assert m.fov.seen == 0 and m.field_of_view_deg == 360.0
    headed = headless.copy()
    headed[:, 2] = 0.0
    m.observe_discs(
        headed[: n - 1], np.ones(n - 1), (n + np.arange(n - 1)) * 10**9, None, ahead[1:]
    )
    assert m.fov.seen == n - 1 and m.field_of_view_deg == 360.0  # one short
    m.observe_discs(headed[:1], np.ones(1), np.array([3 * n * 10**9]), None, ahead[:1])
    fixed = m.field_of_view_deg
    assert fixed == 30.0  # straight ahead: its sector and one either side
    left = [np.array([[10.0, 11.0]])] * n  # later sightings to the left change nothing
    m.observe_discs(headed, np.ones(n), (4 * n + np.arange(n)) * 10**9, None, left)
    assert m.field_of_view_deg == fixed


def _two_desks(**params):
    """A fixed observer over 12 x 8 m, two people sitting 4 minutes at two desks, a walker."""
    from harstream.presence.model import PresenceModel
    from harstream.presence.params import PresenceParams

    rng = np.random.default_rng(5)
    m = PresenceModel(PresenceParams(**params), heatmap=True)
    n = 240
    t = 10**9 + np.arange(n, dtype=np.int64) * 10**9
    m.observe_everything(np.array([-1.0, -1.0]), np.array([12.0, 8.0]), 250.0, int(t[-1]))
    for k, desk in enumerate(([3.0, 3.0], [9.0, 5.0])):
        xy = np.array(desk) + rng.normal(0, 0.03, (n, 2))
        m.detect("positions", np.arange(n) + k * n, t, xy, np.ones(n), np.full(n, k))
    walk = np.column_stack([np.linspace(0.0, 8.0, 9), np.full(9, 6.0)])
    m.detect("positions", np.arange(2 * n, 2 * n + 9), t[:9], walk, np.ones(9), np.full(9, 7))
    m.update(int(t[-1]), final=True)
    return m


def test_lookup_is_each_points_cell_rate_and_har():
    """lookup against a dictionary of the field's cells and the regions' cells."""
    m = _two_desks()
    f = m.field
    assert len(m._hars) == 2
    rate_of = {tuple(c): r for c, r in zip(f.ij.tolist(), f.rate.tolist(), strict=True)}
    har_of = {}
    for label, cells in enumerate(m._regions):
        for c in f.ij[cells].tolist():
            har_of[tuple(c)] = m.tracker.label_ids[label]
    rng = np.random.default_rng(0)
    q = np.vstack(
        [
            np.array([3.0, 3.0]) + rng.normal(0, 0.1, (30, 2)),
            np.array([9.0, 5.0]) + rng.normal(0, 0.1, (30, 2)),
            rng.uniform(-3, 15, (200, 2)),  # inside and outside what was observed
            [[np.nan, 1.0], [f.ij[:, 0].max() * f.cell + 0.01, f.ij[:, 1].max() * f.cell + 0.01]],
        ]
    )
    rate, har = m.lookup(q)
    assert rate.dtype == np.float64 and har.dtype == np.int64
    for k, (x, y) in enumerate(q.tolist()):
        if not np.isfinite(x):
            assert np.isnan(rate[k]) and har[k] == -1
            continue
        c = (math.floor(x / f.cell), math.floor(y / f.cell))
        want = rate_of.get(c, np.nan)
        assert rate[k] == want or (np.isnan(want) and np.isnan(rate[k])), (k, c)
        assert har[k] == har_of.get(c, -1), (k, c)
    assert {int(h) for h in har[:60]} == set(m.tracker.label_ids)
    assert np.isfinite(rate[:60]).all() and (har[60:260] == -1).any()
    nothing = _empty_lookup()
    assert nothing[0].tolist() == [] and nothing[1].dtype == np.int64


def _empty_lookup():
    from harstream.presence.model import PresenceModel
    from harstream.presence.params import PresenceParams

    m = PresenceModel(PresenceParams())
    rate, har = m.lookup(np.array([[1.0, 2.0]]))
    assert np.isnan(rate).all() and har.tolist() == [-1]
    return m.lookup(np.zeros((0, 2)))


def test_each_har_reports_its_cells_positions_times_and_peak():
    """The HARs of two desks, field by field against the grids they come from."""
    m = _two_desks()
    f = m.field
    t0, t1 = 10**9, 240 * 10**9
    assert sorted(h.id for h in m._hars) == [1, 2]
    for label, cells in enumerate(m._regions):
        h = next(h for h in m._hars if h.id == m.tracker.label_ids[label])
        ij = f.ij[cells]
        assert h.n_positions == 240  # every dwell detection of one desk, none of the other
        assert h.dwell_s == pytest.approx(m.dwell.values_at(ij).sum()) and h.dwell_s == 240.0
        assert (h.first_seen_ns, h.last_seen_ns) == (t0, t1)
        ok = (f.low[cells] > m.params.rate) & (f.observed[cells] >= m.params.min_observed_s)
        peak = cells[ok][np.argmax(f.rate[cells][ok])]
        assert (h.observed_s, h.rate, h.rate_low) == (f.observed[peak], f.rate[peak], f.low[peak])
        assert (
            h.area_m2 > 0
            and np.hypot(*(h.centroid - np.array([[3.0, 3.0], [9.0, 5.0]])).T).min() < 0.3
        )
    assert set(m.totals()) == {
        "observed_m2_s",
        "looked_s",
        "dwell_person_s",
        "transit_person_s",
        "tiles",
        "positions_field_of_view_deg",
    }
    assert m.totals()["tiles"] == float(m.coverage.grid.n_tiles) > 0
    assert m.totals()["positions_field_of_view_deg"] == 360.0


def test_with_a_half_life_every_grid_forgets_at_the_same_pace():
    """half_life_s: dwell, transit and coverage decay to the final update's time."""
    h = 60.0
    m = _two_desks(half_life_s=h)
    t = 10**9 + np.arange(240, dtype=np.int64) * 10**9
    end = int(t[-1])
    want = 2 * np.sum(np.exp2((t - end) / 1e9 / h))  # two desks, 1 s each
    assert m.totals()["dwell_person_s"] == pytest.approx(want, rel=1e-9)
    walk = np.exp2((t[:9] - end) / 1e9 / h).sum()
    assert m.totals()["transit_person_s"] == pytest.approx(walk, rel=1e-9)
    assert m.count.total() == pytest.approx(want, rel=1e-9)  # counts decay alike


def test_an_update_with_nobody_staying_finds_no_har_and_no_heatmap_unless_asked():
    from harstream.presence.model import PresenceModel
    from harstream.presence.params import PresenceParams

    for heat in (False, True):
        m = PresenceModel(PresenceParams(), heatmap=heat)
        t = 10**9 + np.arange(9, dtype=np.int64) * 10**9
        m.observe_everything(np.array([-1.0, -1.0]), np.array([10.0, 8.0]), 10.0, int(t[-1]))
        walk = np.column_stack([np.linspace(0.0, 8.0, 9), np.full(9, 6.0)])
        m.detect("positions", np.arange(9), t, walk, np.ones(9))
        up = m.update(int(t[-1]), final=True)
        assert up.hars == [] and up.events == [] and m.totals()["transit_person_s"] == 9.0
        assert bool(up.heatmaps) == heat


def test_one_detection_counts_and_sources_keep_their_own_tracks():
    """A single detection is still a detection; two sources at one place and time are chained
    apart; several detections of one stamp are several tracks."""
    from harstream.presence.model import PresenceModel
    from harstream.presence.params import PresenceParams

    m = PresenceModel(PresenceParams())
    m.detect("camera", np.array([0]), np.array([10**9]), np.array([[1.0, 1.0]]), np.ones(1))
    assert m._n_valid == 1 and m.motion.n_pending == 1
    alone = PresenceModel(PresenceParams())
    alone.detect("camera", np.array([0]), np.array([10**9]), np.array([[1.0, 1.0]]), np.ones(1))
    one = alone.update(10**9, final=True)
    assert one.rows.tolist() == [0] and one.status.tolist() == ["unknown"]  # settled
    totals = alone.totals()  # one instant shows no speed: neither dwell nor transit
    assert totals["transit_person_s"] == totals["dwell_person_s"] == 0.0
    t = np.repeat(np.arange(2, 6, dtype=np.int64) * 10**9, 2)
    xy = np.tile([[1.0, 1.0], [4.0, 4.0]], (4, 1))
    m.detect("camera", np.arange(1, 9), t, xy, np.ones(8))
    m.detect("laser", np.arange(9, 17), t, xy, np.ones(8))
    up = m.update(6 * 10**9, final=True)
    track = dict(zip(up.rows.tolist(), up.track.tolist(), strict=True))
    cam = {track[k] for k in range(1, 9)}
    las = {track[k] for k in range(9, 17)}
    assert len(cam) == len(las) == 2 and not cam & las  # two people per source, apart


def test_sigma_is_given_or_chosen_once_from_two_or_more_distinct_positions():
    from harstream.presence.model import MIN_AUTO_SIGMA, PresenceModel
    from harstream.presence.params import PresenceParams

    given = PresenceModel(PresenceParams(sigma=0.4))
    assert (given.sigma, given.sigma_note) == (0.4, "given")
    auto = PresenceModel(PresenceParams(sigma="auto"))
    assert math.isnan(auto.sigma) and auto.sigma_note == "auto: not chosen yet"
    assert auto.field is None and auto._regions == [] and auto._hars == []
    assert MIN_AUTO_SIGMA > 2
    for pts, lscv_used in (
        ([[1.0, 1.0]], False),  # one position: no LSCV, the floor
        ([[1.0, 1.0], [1.0, 1.0]], False),  # two at one spot: the floor
        ([[1.0, 1.0], [1.3, 1.0]], True),  # two apart: LSCV (half their distance)
    ):
        m = PresenceModel(PresenceParams(sigma="auto"))
        m._thin_xy = [tuple(p) for p in pts]
        got = m._resolve_sigma(final=True)
        floor = m.params.cell
        assert got == (max(floor, 0.15) if lscv_used else floor), pts
        assert m._thin_xy == [] and "auto: LSCV on" in m.sigma_note
    early = PresenceModel(PresenceParams(sigma="auto"))
    early._thin_xy = [(1.0, 1.0), (1.3, 1.0)]
    assert early._resolve_sigma(final=False) == early.params.cell  # too few: not chosen yet
    assert math.isnan(early.sigma)


def test_the_final_update_chooses_sigma_auto_whatever_it_has():
    m = _two_desks(sigma="auto")
    assert math.isfinite(m.sigma) and m.sigma_note.startswith("auto: LSCV on")


def test_the_classifier_and_a_headless_message_after_the_view_is_learnt():
    """The dwell classifier takes its speed and min_s from the parameters and a 4 s window; a
    message without a heading still sees the whole disc once a field of view is learnt, and
    does not share a view with a headed one at its cell."""
    from harstream.presence.dwell import WINDOW_S
    from harstream.presence.fov import MIN_SEEN
    from harstream.presence.model import PresenceModel
    from harstream.presence.params import PresenceParams

    m = PresenceModel(PresenceParams(dwell_speed=0.2, dwell_min_s=7.0, max_range=5.0))
    assert (m.motion.speed, m.motion.window_s, m.motion.min_s) == (0.2, WINDOW_S, 7.0)
    n = MIN_SEEN
    ahead = [np.array([[11.0, 10.0]])] * n
    poses = np.column_stack([np.full(n, 10.0), np.full(n, 10.0), np.zeros(n)])
    m.observe_discs(poses, np.zeros(n), np.arange(n) * 10**9, None, ahead)
    assert m.field_of_view_deg < 360.0
    t = np.array([1000, 1002], np.int64) * 10**9
    both = np.array([[30.0, 30.0, np.nan], [30.0, 30.0, -0.04]])  # headless; heading ~ -2 deg
    m.observe_discs(both, np.array([3.0, 5.0]), t, None, [np.zeros((0, 2))] * 2)
    assert _observed(m, [28.0, 30.0])[0] == pytest.approx(3.0)  # west: the headless one only
    assert _observed(m, [32.0, 30.0])[0] == pytest.approx(8.0)  # east: both


def test_a_message_of_no_time_does_not_stop_the_ones_after_it():
    from harstream.presence.model import PresenceModel
    from harstream.presence.params import PresenceParams

    m = PresenceModel(PresenceParams(view_range=2.0))
    poses = np.array([[0.0, 0.0, np.nan], [10.0, 0.0, np.nan]])
    m.observe_discs(poses, np.array([0.0, 3.0]), np.array([0, 10**9]), None, [np.zeros((0, 2))] * 2)
    assert _observed(m, [[0.0, 0.0], [10.0, 0.0]]).tolist() == [0.0, 3.0]


def test_a_regions_peak_is_its_best_passing_cell():
    """PresenceModel._har on a hand-made field: the peak (observed, rate, bound) is the highest
    rate among cells whose bound exceeds the rate threshold and that were observed at least
    min_observed_s (exactly that is enough); nothing seen: first and last seen are 0."""
    from harstream.presence.model import PresenceModel
    from harstream.presence.params import PresenceParams
    from harstream.presence.regions import Field

    p = PresenceParams()
    m = PresenceModel(p)
    ij = np.array([[0, 0], [1, 0], [2, 0], [3, 0]])
    observed = np.array([p.min_observed_s, 100.0, p.min_observed_s / 2, 100.0])
    rate = np.array([0.5, 2.0, 0.9, 1.5])
    low = np.array([p.rate * 1.5, p.rate / 10, p.rate * 2, p.rate])  # (3, 0): exactly p.rate
    f = Field(p.cell, ij, observed, rate, rate, low)
    h = m._har(f, np.arange(4), 0)
    assert (h.observed_s, h.rate, h.rate_low) == (p.min_observed_s, 0.5, p.rate * 1.5)
    assert (h.first_seen_ns, h.last_seen_ns, h.n_positions, h.dwell_s) == (0, 0, 0, 0.0)


def test_lookup_finds_the_cell_with_the_largest_key():
    m = _two_desks()
    f = m.field
    key = (f.ij[:, 0].astype(np.int64) << 32) + f.ij[:, 1]
    last = int(np.argmax(key))
    rate, _ = m.lookup((f.ij[last : last + 1] + 0.5) * f.cell)
    assert rate[0] == f.rate[last]


def test_coverage_forgets_with_the_half_life_too():
    from harstream.presence.model import PresenceModel
    from harstream.presence.params import PresenceParams

    m = PresenceModel(PresenceParams(half_life_s=30.0))
    m.observe_everything(np.array([0.0, 0.0]), np.array([1.95, 0.95]), 8.0, 0)
    m.detect("positions", np.array([0]), np.array([60 * 10**9]), np.array([[0.5, 0.5]]), np.ones(1))
    m.update(60 * 10**9, final=True)
    cells = 10 * 5  # 0.2 m cells over 2 m x 1 m
    assert m.params.cell == 0.2
    assert m.totals()["observed_m2_s"] == pytest.approx(8.0 * cells * 0.04 / 4)  # two half-lives
    assert m.totals()["looked_s"] == pytest.approx(8.0 / 4)  # the seconds looked as well


def test_a_final_update_chooses_sigma_from_few_positions_and_heatmaps_are_off_by_default():
    from harstream.presence.model import MIN_AUTO_SIGMA, PresenceModel
    from harstream.presence.params import PresenceParams

    m = PresenceModel(PresenceParams(sigma="auto"))
    assert m.heatmap is False
    n = 60  # one person, one minute: fewer thinned positions than MIN_AUTO_SIGMA
    t = 10**9 + np.arange(n, dtype=np.int64) * 10**9
    m.observe_everything(np.array([0.0, 0.0]), np.array([4.0, 4.0]), 61.0, int(t[-1]))
    xy = np.array([2.0, 2.0]) + np.random.default_rng(9).normal(0, 0.2, (n, 2))
    m.detect("positions", np.arange(n), t, xy, np.ones(n), np.full(n, 1))
    assert len(m._thin_xy) < MIN_AUTO_SIGMA  # not enough to choose before the end
    up = m.update(int(t[-1]), final=True)
    assert math.isfinite(m.sigma) and up.heatmaps == {}


def test_a_fixed_observers_seconds_looked_are_saved_and_merged_like_its_grids():
    """Two fixed cameras' runs of one square (5 minutes each; someone stands 40 s in each):
    merged, the seconds looked add up like the coverage, so every cell was still watched all the
    time looked and the bound is the rate, as from one run of both; a saved state keeps them."""
    from harstream.engine.checkpoint import dumps, loads
    from harstream.presence.merge import merged, part_of
    from harstream.presence.model import PresenceModel
    from harstream.presence.params import PresenceParams

    p = PresenceParams()
    models = []
    for k in range(2):
        m = PresenceModel(p)
        t0 = k * 400 * 10**9
        m.observe_everything(np.array([0.0, 0.0]), np.array([6.0, 6.0]), 300.0, t0 + 300 * 10**9)
        t = t0 + np.arange(100, dtype=np.int64) * 400_000_000
        xy = np.array([3.0, 3.0]) + np.random.default_rng(k).normal(0, 0.02, (100, 2))
        m.detect("positions", np.arange(100), t, xy, np.full(100, 0.4), np.full(100, k))
        m.update(t0 + 300 * 10**9, final=True)
        models.append(m)
    both = merged([part_of(m) for m in models], p)
    both.update(800 * 10**9, final=True)
    assert both.coverage.looked_s == 600.0 and both.observer == "fixed"
    f = both.field
    assert np.allclose(f.observed, 600.0) and np.allclose(f.low, f.rate)
    assert len(both._hars) == 1 and both._hars[0].rate_low == pytest.approx(40.0 / 600.0 * 2, 0.2)
    back = loads(dumps(models[0], {}), {})
    assert back.coverage.looked_s == models[0].coverage.looked_s == 300.0


def test_a_drawing_run_gets_each_bins_rates_once_a_minute_after_it_ended():
    """A person at a desk for 40 minutes, a fixed observer, updates every 30 s: the rates come
    at the first update a minute past each 15-minute bin's end, holding the bins that ended
    (no more), and at the final update every bin; a run that does not draw gets none."""
    from harstream.presence.model import RATES_LAG_S, PresenceModel
    from harstream.presence.params import PresenceParams

    bin_ns = 900 * 10**9
    t0 = 2_000_000 * bin_ns  # on a bin's start
    n = 2400
    t = t0 + np.arange(n, dtype=np.int64) * 10**9
    desk = np.array([3.0, 3.0]) + np.random.default_rng(4).normal(0, 0.03, (n, 2))
    drawing, quiet = PresenceModel(PresenceParams(), heatmap=True), PresenceModel(PresenceParams())
    got: dict[str, dict] = {"drawing": {}, "quiet": {}}
    for name, m in (("drawing", drawing), ("quiet", quiet)):
        m.observe_everything(np.array([0.0, 0.0]), np.array([6.0, 6.0]), n - 1, int(t[-1]))
        m.detect("positions", np.arange(n), t, desk, np.ones(n), np.full(n, 1))
        for now in range(30, n, 30):
            up = m.update(int(t0 + now * 10**9))
            if up.forecasts:
                got[name][now] = up.forecasts
    assert not got["quiet"] and not quiet.update(int(t[-1]), final=True).forecasts
    got = got["drawing"]
    assert sorted(got) == [900 + RATES_LAG_S, 1800 + RATES_LAG_S]  # once per ended bin
    for now, fits in got.items():
        (f,) = fits.values()
        assert len(f.starts_ns) == now // 900 and f.starts_ns[-1] + bin_ns <= t0 + now * 10**9
    final = drawing.update(int(t[-1]), final=True).forecasts
    (f,) = final.values()
    assert len(f.starts_ns) == 3 and np.nanmax(f.dwell_s / f.observed_s) > 0.5
