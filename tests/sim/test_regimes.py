"""Domain randomisation: what a random floor draws, the regimes that pin one axis, the truth of
what was drawn, the sensors as drawn, and must-find within the drawn sensor's reach."""

from __future__ import annotations

import json
import math
from dataclasses import asdict

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from harstream.cli import main
from harstream.sim import regimes as R
from harstream.sim import sensors as S
from harstream.sim.activity import simulate_activity
from harstream.sim.layout import random_layout
from harstream.sim.office import Office
from harstream.sim.recording import TOPICS, simulate_recording
from harstream.sim.robot import observer_pose, viewpoint
from harstream.sim.truth import Place, Reach, place_truth
from harstream.sim.world import ABSENT, DT, SITTING, Person, World

SEEDS = range(40)


def _in(value: float, bounds: tuple[float, float]) -> bool:
    return bounds[0] - 1e-9 <= value <= bounds[1] + 1e-9


@pytest.mark.parametrize("seed", SEEDS)
def test_every_drawn_value_is_within_its_range(seed):
    s = R.draw_scenario(seed)
    m, sc, c, g = s.motion, s.scanner, s.crowd, s.given
    assert _in(m.speed, R.SPEED) and m.mode in ("stop-and-look", "continuous")
    assert m.route in ("loop", "random-goals")
    assert _in(sc.range_max, R.LASER_RANGE) and _in(sc.fov_deg, R.LASER_FOV_DEG)
    assert R.LASER_BEAMS[0] <= sc.beams <= R.LASER_BEAMS[1]
    assert _in(sc.noise, R.LASER_NOISE) and _in(sc.leg_radius, R.LEG_RADIUS)
    assert _in(sc.dropout, R.DROPOUT)
    assert c.traffic in ("light", "medium", "heavy")
    assert all(0 <= v <= 1 for v in (c.side_on, c.away, c.hidden, c.slow, c.stop))
    assert _in(g.range_m, R.GIVEN_RANGE) and _in(g.noise, R.GIVEN_NOISE)
    assert _in(g.fov_deg, R.GIVEN_FOV_DEG) and _in(g.false_rate, R.GIVEN_FALSE)
    assert 0 < sc.reach <= sc.range_max


def test_the_draws_vary_across_seeds():
    draws = [R.draw_scenario(s) for s in SEEDS]
    assert len({d.motion.mode for d in draws}) == 2 and len({d.motion.route for d in draws}) == 2
    assert any(d.motion.fixed for d in draws) and not all(d.motion.fixed for d in draws)
    assert len({d.scanner.beams for d in draws}) > 30
    assert any(d.scanner.full_circle for d in draws) and min(d.scanner.fov_deg for d in draws) < 200


PINS = {
    "fast-robot": lambda s: (
        (s.motion.speed, s.motion.mode, s.motion.fixed) == (1.0, "continuous", False)
    ),
    "stop-and-look": lambda s: (
        (s.motion.speed, s.motion.mode, s.motion.fixed) == (0.3, "stop-and-look", False)
    ),
    "short-scanner": lambda s: (s.scanner.fov_deg, s.scanner.range_max) == (180.0, 6.0),
    "long-lidar": lambda s: (
        s.scanner.fov_deg == 360.0
        and 20.0 <= s.scanner.range_max <= 30.0
        and s.scanner.beams == 1440
    ),
    "side-on": lambda s: s.crowd.side_on == 1.0,
    "heavy-traffic": lambda s: s.crowd.traffic == "heavy" and s.crowd.group_every_s == 60.0,
    "given-noisy": lambda s: (
        (s.given.range_m, s.given.noise, s.given.false_rate) == (4.0, 0.2, 0.2)
    ),
    "fixed-observer": lambda s: s.motion.fixed,
}
AXIS = {
    "fast-robot": "motion",
    "stop-and-look": "motion",
    "short-scanner": "scanner",
    "long-lidar": "scanner",
    "side-on": "crowd",
    "heavy-traffic": "crowd",
    "given-noisy": "given",
    "fixed-observer": "motion",
}


def test_every_regime_but_default_pins_an_axis():
    assert set(PINS) == set(R.REGIMES) - {"default"} == set(AXIS)


@pytest.mark.parametrize("regime", sorted(PINS))
@pytest.mark.parametrize("seed", range(6))
def test_a_regime_pins_its_axis_and_leaves_the_rest_drawn(regime, seed):
    base, pinned = R.draw_scenario(seed), R.draw_scenario(seed, regime)
    assert pinned.regime == regime and PINS[regime](pinned)
    for axis in ("motion", "scanner", "crowd", "given"):
        if axis != AXIS[regime]:
            assert getattr(pinned, axis) == getattr(base, axis), axis
    assert not PINS[regime](base) or regime == "fixed-observer"  # drawn, the axis varies


def test_an_unknown_regime_is_refused():
    with pytest.raises(Exception, match="regime must be one of"):
        R.draw_scenario(0, "underwater")


@pytest.fixture(scope="module")
def floor(tmp_path_factory):
    out = tmp_path_factory.mktemp("regime") / "w.bag"
    sim = simulate_recording(out, "bag", 30.0, 12, layout="random", sensors=("laser", "people"))
    return sim, json.loads(sim.truth.read_text())


def test_the_truth_holds_what_was_drawn(floor):
    _, truth = floor
    s = R.draw_scenario(12)
    assert truth["regime"] == "default" and truth["drawn"] == json.loads(json.dumps(s.as_dict()))
    assert truth["drawn"]["scanner"]["leg_reach_m"] == round(s.scanner.reach, 3)
    seated = [p for p in truth["people"] if "seated" in p]
    assert seated and all(p["seated"] in R.SEATED for p in seated)
    har = [p for p in truth["places"] if p["kind"] == "har"]
    assert all(set(p["by_source"]) == {"laser", "positions"} for p in har)
    assert all(p["must_find"] == p["by_source"]["laser"]["must_find"] for p in har)


def test_the_scan_message_is_the_drawn_scanner(floor):
    sim, _ = floor
    sc = R.draw_scenario(12).scanner
    with AnyReader([sim.path]) as reader:
        con = next(c for c in reader.connections if c.topic == TOPICS["scan"])
        _, _, raw = next(reader.messages(connections=[con]))
        msg = reader.deserialize(raw, con.msgtype)
    assert len(msg.ranges) == sc.beams and msg.range_max == pytest.approx(sc.range_max)
    assert msg.angle_min == pytest.approx(-sc.fov / 2)
    assert msg.angle_increment == pytest.approx(sc.increment)
    assert msg.angle_max == pytest.approx(msg.angle_min + (sc.beams - 1) * msg.angle_increment)
    finite = np.asarray(msg.ranges)[np.isfinite(msg.ranges)]
    assert finite.size and finite.max() <= sc.range_max + 0.2


def test_a_full_circle_does_not_repeat_its_first_beam():
    sc = R.Scanner(range_max=25.0, fov_deg=360.0, beams=1440)
    assert sc.increment == pytest.approx(2 * math.pi / 1440)
    assert sc.angle_max == pytest.approx(math.pi - sc.increment)
    assert sc.reach == pytest.approx(2 * 0.06 / (3 * sc.increment))  # ~9.2 m, not 25
    assert R.Scanner(range_max=6.0, fov_deg=180.0, beams=1440).reach == 6.0


EMPTY = Office(np.array([[-15.0, -15, 15, -15], [15, -15, 15, 15], [15, 15, -15, 15]]), [])


def _hits(heading: float, origin_angle: float, hidden: bool = False) -> tuple[int, int]:
    """Returns of a scan from 3 m away at ``origin_angle`` round a person seated at (0, 0)
    facing ``heading``, on the leg nearer the laser and on the other."""
    sc = R.Scanner(range_max=10.0, fov_deg=90.0, beams=541, noise=0.0, dropout=0.0)
    ox, oy = 3 * math.cos(origin_angle), 3 * math.sin(origin_angle)
    yaw = origin_angle + math.pi
    base = np.array(
        [ox - S.LASER_OFFSET[0] * math.cos(yaw), oy - S.LASER_OFFSET[0] * math.sin(yaw)]
    )
    pose = np.array([*base, yaw])
    xy, hd, st = np.zeros((1, 2)), np.array([heading]), np.array([SITTING], np.int8)
    r = S.laser_scan(
        EMPTY,
        pose,
        xy,
        hd,
        st,
        0.0,
        np.random.default_rng(0),
        scanner=sc,
        hidden=np.array([hidden]),
    )
    ang = yaw + sc.angles()
    pts = np.column_stack([ox + r * np.cos(ang), oy + r * np.sin(ang)])[np.isfinite(r)]
    legs = S.legs(xy, hd, st, 0.0)
    d = np.hypot(*(pts[None] - legs[:, None]).transpose(2, 0, 1)) <= sc.leg_radius + 0.01
    near = int(np.argmin(np.hypot(*(legs - [ox, oy]).T)))
    return int(d[near].sum()), int(d[1 - near].sum())


def test_a_side_on_seated_person_shows_one_leg_along_their_leg_axis():
    heading = 0.3
    axis = heading + math.pi / 2  # the legs lie either side of the heading, on this line
    near, far = _hits(heading, axis)
    assert near >= 3 and far == 0
    near, far = _hits(heading, axis + math.pi)  # from the other side: the other leg
    assert near >= 3 and far == 0
    near, far = _hits(heading, heading)  # facing the laser: both legs
    assert near >= 3 and far >= 3


def test_a_hidden_seated_person_shows_only_the_nearer_leg():
    near, far = _hits(0.0, 0.0, hidden=True)
    assert near >= 3 and far == 0


def test_side_on_people_sit_with_their_legs_in_line_with_the_viewpoint():
    lay = random_layout(4)
    world = simulate_activity(lay, 120.0, 4, scenario=R.draw_scenario(4, "side-on"))
    checked = 0
    for p in world.people:
        if p.kind != "worker" or not (p.state == SITTING).any():
            continue
        assert p.seated == "side-on"
        k = int(np.flatnonzero(p.state == SITTING)[0])
        x, y = p.xy[k]
        vx, vy = viewpoint(lay, (float(x), float(y)), False)
        to_view = math.atan2(vy - y, vx - x)
        leg_axis = p.heading[k] + math.pi / 2
        assert abs(math.sin(leg_axis - to_view)) < 0.05  # parallel (either way)
        checked += 1
    assert checked >= 1


def test_the_fixed_observer_has_no_robot_motion(tmp_path):
    sim = simulate_recording(
        tmp_path / "f.bag",
        "bag",
        60.0,
        3,
        layout="random",
        sensors=("laser", "people"),
        regime="fixed-observer",
    )
    truth = json.loads(sim.truth.read_text())
    assert truth["regime"] == "fixed-observer" and truth["drawn"]["motion"]["fixed"]
    poses = np.array([r[1:] for r in truth["robot"]])
    assert np.ptp(poses, axis=0).max() == 0.0
    assert tuple(poses[0]) == pytest.approx(observer_pose(random_layout(3)), abs=1e-4)
    assert truth["localisation_errors"] == []
    with AnyReader([sim.path]) as reader:
        con = next(c for c in reader.connections if c.topic == TOPICS["odom"])
        twists = [
            reader.deserialize(raw, con.msgtype).twist.twist
            for _, _, raw in reader.messages(connections=[con])
        ]
    assert max(abs(t.linear.x) + abs(t.angular.z) for t in twists) == 0.0
    queue = next(p for p in truth["places"] if p["name"] == "queue")
    assert queue["kind"] == "har" and any(p["kind"] == "queue" for p in truth["people"])


def _one_seat_world(robot: tuple[float, float, float], seat: tuple[float, float], seconds=60.0):
    n = int(seconds / DT)
    state = np.full(n, SITTING, np.int8)
    person = Person(1, "worker", np.tile(seat, (n, 1)).astype(float), np.zeros(n), state)
    return World(np.arange(n) * int(DT * 1e9), [person], np.tile(robot, (n, 1)).astype(float))


@pytest.mark.parametrize(
    ("seat", "laser", "given"),
    [((3.0, 0.0), True, True), ((7.0, 0.0), False, True), ((-3.0, 0.0), False, False)],
)
def test_must_find_is_within_the_drawn_sensor_s_reach(seat, laser, given):
    world = _one_seat_world((0.0, 0.0, 0.0), seat)
    place = Place("desk", "har", np.array([[0, 0], [1, 0], [1, 1]]), np.array([seat]))
    reaches = {"laser": Reach(5.0, math.radians(180)), "positions": Reach(8.0, math.radians(200))}
    (t,) = place_truth(world, EMPTY, [place], reaches)
    assert t["by_source"]["laser"]["must_find"] is laser
    assert t["by_source"]["positions"]["must_find"] is given
    assert t["must_find"] is laser


def test_must_find_needs_30_seconds_seen():
    reaches = {"laser": Reach(5.0, math.pi), "positions": Reach(5.0, math.pi)}
    place = Place("desk", "har", np.array([[0, 0], [1, 0], [1, 1]]), np.array([(2.0, 0.0)]))
    for seconds, must in ((25.0, False), (35.0, True)):
        (t,) = place_truth(_one_seat_world((0, 0, 0), (2.0, 0.0), seconds), EMPTY, [place], reaches)
        assert t["must_find"] is must, seconds


def test_a_drawn_given_detector_is_what_people_seen_reports():
    g = R.Given(range_m=4.0, fov_deg=180.0, noise=0.0, found=1.0, false_rate=0.0)
    xy = np.array([[3.0, 0.0], [5.0, 0.0], [-2.0, 0.0]]) + np.array([S.LASER_OFFSET[0], 0.0])
    state = np.full(3, SITTING, np.int8)
    seen = S.people_seen(EMPTY, np.zeros(3), xy, state, np.random.default_rng(0), given=g)
    assert seen.round(6).tolist() == [[3.0 + S.LASER_OFFSET[0], 0.0]]
    state[0] = ABSENT
    assert len(S.people_seen(EMPTY, np.zeros(3), xy, state, np.random.default_rng(0), given=g)) == 0


def test_simulate_takes_a_regime(tmp_path, capsys):
    assert (
        main(
            [
                "simulate",
                str(tmp_path / "s.bag"),
                "--regime",
                "side-on",
                "--duration",
                "5",
                "--sensors",
                "laser",
                "--seed",
                "2",
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "regime: side-on" in out and "must-find" in out
    truth = json.loads((tmp_path / "s.bag.truth.json").read_text())
    assert truth["layout"] == "random" and truth["drawn"]["crowd"]["side_on"] == 1.0
    code = main(["simulate", str(tmp_path / "o.bag"), "--layout", "office", "--regime", "side-on"])
    assert code == 2 and "--regime needs --layout random" in capsys.readouterr().err


def test_the_office_draws_nothing(tmp_path):
    sim = simulate_recording(tmp_path / "o.bag", "bag", 3.0, 1, sensors=("laser",))
    truth = json.loads(sim.truth.read_text())
    assert truth["regime"] == "office"
    assert truth["drawn"]["motion"] == asdict(R.LEGACY.motion)
    assert truth["drawn"]["scanner"]["beams"] == S.LASER_BEAMS == 541
    assert truth["drawn"]["scanner"]["range_max"] == S.LASER_MAX
