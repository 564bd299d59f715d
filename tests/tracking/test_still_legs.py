"""Still people seen as one leg (issue 27): a person seated side-on shows the laser one leg and
never moves; the tracker confirms them once they were seen in most scans for STILL_S seconds
with a person's jitter. A post as still as furniture, taken for a leg, is not confirmed.

The scans come from the simulator's ray caster (``harstream.sim.sensors.laser_scan``) in a bare
room built here: the person faces along y, the laser looks along x, so their two legs lie on one
beam and the nearer hides the other."""

from __future__ import annotations

import csv
import json
import math
import types
import warnings
from pathlib import Path

import numpy as np
import pytest

import harstream.tracking.people as tp
from harstream.cli import main
from harstream.perception.leg_model import THRESHOLD, leg_classifier
from harstream.sim import sensors as S
from harstream.sim.world import SITTING, STANDING
from harstream.sources.convert import Scan, beam_angles
from harstream.sources.types import base_store
from harstream.tracking.laser import people_per_scan
from harstream.tracking.people import PeopleTracker
from tests.engine.office_bag import T0, _tf, scan_msg, write_ros1

ROOM = types.SimpleNamespace(
    walls=np.array([[0, 0, 8, 0], [8, 0, 8, 6], [8, 6, 0, 6], [0, 6, 0, 0]], float),
    furniture_segments=np.zeros((0, 4)),
)
POSE = (1.0, 3.0, 0.0)  # the robot, still, looking along x
SEAT = (3.5, 3.0)  # the person, 2.3 m ahead of the laser, facing +y: legs along the beam
ANGLES = beam_angles(-S.LASER_FOV / 2, S.LASER_FOV / (S.LASER_BEAMS - 1), S.LASER_BEAMS)


def side_on_ranges(
    duration: float, seed: int, jitter: float = 0.015, half_gap: float = 0.1, state: int = SITTING
) -> list[np.ndarray]:
    """10 Hz ranges of a person seated side-on at SEAT (their centre jittering ``jitter`` m per
    axis, the simulator's seated jitter); ``half_gap`` 0 makes one cylinder of a leg's size."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(int(duration * 10)):
        xy = np.array([SEAT]) + rng.normal(0, jitter, (1, 2))
        out.append(
            S.laser_scan(
                ROOM,
                np.array(POSE),
                xy,
                np.array([math.pi / 2]),
                np.array([state], np.int8),
                k / 10,
                rng,
                half_gap=half_gap,
            )
        )
    return out


def as_scans(ranges: list[np.ndarray]) -> list[Scan]:
    out = []
    for k, r in enumerate(ranges):
        r = r.astype(np.float64)
        far = ~np.isfinite(r)
        r[far] = np.nan
        out.append(Scan(k * 100_000_000, "base_laser", ANGLES, r, far))
    return out


@pytest.fixture(scope="module")
def side_on() -> list[Scan]:
    return as_scans(side_on_ranges(60.0, seed=1))


def _people(scans: list[Scan]) -> list[dict]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        clf = leg_classifier("real+sim")
        return people_per_scan(scans, clf.scores, THRESHOLD)


def test_the_laser_sees_one_leg_of_a_person_seated_side_on(side_on):
    got = _people(side_on)
    n_legs = np.array([len(e["legs"]) for e in got])
    assert (n_legs == 1).mean() > 0.9  # one leg: the other is behind it on the same beams
    legs = np.array([e["legs"][0][:2] for e in got if len(e["legs"]) == 1])
    near = SEAT[0] - POSE[0] - S.LASER_OFFSET[0] - 0.1  # the nearer leg's centre, laser frame
    # its lit front (a leg's radius nearer than its centre), not the person's centre 0.1 m on
    assert np.abs(np.median(legs, axis=0) - (near - 0.05, 0.0)).max() < 0.03


def test_a_person_seated_side_on_for_a_minute_is_confirmed(side_on, monkeypatch):
    got = _people(side_on)
    shown = [e["people"] for e in got]
    first = next(k for k, p in enumerate(shown) if p)
    assert first <= (tp.STILL_S + 1.0) * 10  # confirmed once seen still for STILL_S seconds
    assert {p[3] for ps in shown for p in ps} == {1}  # one track, one id, kept
    assert sum(len(p) == 1 for p in shown[first:]) >= 0.95 * (len(shown) - first)
    xy = np.array([p[0][:2] for p in shown[first:] if p])
    assert np.hypot(*(xy.mean(axis=0) - xy[0]).T) < 0.1
    monkeypatch.setattr(tp, "STILL_S", math.inf)  # the rule before: a lone leg had to move
    assert not any(e["people"] for e in _people(side_on))


def test_a_post_as_still_as_furniture_is_not_a_person():
    """A still cylinder of a leg's size (no jitter: the room's furniture does not fidget),
    which the classifier takes for a leg in most scans, never confirms a track."""
    post = as_scans(side_on_ranges(60.0, seed=2, jitter=0.0, half_gap=0.0, state=STANDING))
    got = _people(post)
    assert np.mean([len(e["legs"]) == 1 for e in got]) > 0.5  # taken for a leg ...
    assert not any(e["people"] for e in got)  # ... and never a person


def test_still_lone_legs_need_jitter_hits_and_time():
    """The rule on scripted legs: furniture-still (2 mm, laser noise) never; a person's jitter
    (1.5 cm) after STILL_S seconds, when seen in half the scans too; seen in a third of them
    never; still=False never."""
    rng = np.random.default_rng(5)

    def run(jitter: float, every: int = 1, still: bool = True) -> int | None:
        tr = PeopleTracker(still=still)
        for k in range(200):
            legs = np.array([[2.0, 1.0]]) + rng.normal(0, jitter, (1, 2))
            if k % every:
                legs = legs[:0]
            out = tr.update(k * 100_000_000, legs, np.full(len(legs), 0.6), np.zeros((0, 2)))
            if len(out.ids):
                return k
        return None

    assert run(0.002) is None
    k = run(0.015)
    assert k is not None and tp.STILL_S * 10 <= k <= tp.STILL_S * 10 + 2
    assert run(0.015, every=2) is not None  # seen in half the scans: enough
    assert run(0.015, every=3) is None  # in a third: under STILL_SHARE
    assert run(0.015, still=False) is None


def test_a_sitter_glimpsed_on_each_pass_of_a_moving_robot_is_confirmed_within_the_pass():
    """A robot that never stops (1 m/s, a desk beside its route) sees a seated person's one leg
    for 3.5 s per pass, 30 s apart (issue 27's fast-robot floors: a sitter lit for 3-4 s per
    pass was never confirmed while STILL_S was 5 s). Tracked in the world frame, where the sitter
    is still: each pass confirms them before it ends, and the track is gone between passes."""
    rng = np.random.default_rng(7)
    tr = PeopleTracker()
    shown_in: list[int] = []
    for p in range(5):
        t0 = p * 30.0
        confirmed = False
        for k in range(35):  # 10 Hz for 3.5 s
            leg = np.array([[4.0, 2.0]]) + rng.normal(0, 0.015, (1, 2))
            out = tr.update(round((t0 + k / 10) * 1e9), leg, np.full(1, 0.6), np.zeros((0, 2)))
            confirmed |= len(out.ids) > 0
        shown_in.append(confirmed)
        gone = tr.update(round((t0 + 20) * 1e9), np.zeros((0, 2)), np.zeros(0), np.zeros((0, 2)))
        assert len(gone.ids) == 0
    assert shown_in == [True] * 5


def test_a_still_leg_among_non_leg_segments_is_clutter():
    """A chair's leg the classifier takes for a leg in 80 % of the scans, jittering like a
    person, with two more of the chair's parts beside it that are never taken for legs: the
    spot is static clutter, no person is confirmed there (without the clutter map, one is)."""
    for clutter in (True, False):
        rng = np.random.default_rng(6)
        tr = PeopleTracker(clutter=clutter)
        chair = np.array([[1.575, -0.975]])  # the middle of a clutter cell
        confirmed = 0
        for k in range(300):
            leg = chair + rng.normal(0, 0.015, (1, 2))
            parts = chair + np.array([[0.04, 0.03], [-0.03, 0.04]])
            if k % 5 == 0:  # seen as what it is
                parts = np.vstack([parts, leg])
                leg = leg[:0]
            out = tr.update(k * 100_000_000, leg, np.full(len(leg), 0.6), np.zeros((0, 2)), parts)
            confirmed += len(out.ids)
        assert (confirmed == 0) == clutter


def write_bag(path: Path, ranges: list[np.ndarray]) -> Path:
    """A ROS1 bag of the scans: LaserScan in base_laser at 10 Hz, TF map -> odom -> base_link
    (the robot still at POSE) -> base_laser."""
    store = base_store(True)
    T = store.types
    msgs = [
        (
            "/tf_static",
            "tf2_msgs/msg/TFMessage",
            T0,
            T["tf2_msgs/msg/TFMessage"](
                transforms=[_tf(T, T0, "base_link", "base_laser", S.LASER_OFFSET[0], 0.0, 0.0)]
            ),
        )
    ]
    for k in range(len(ranges) * 2):  # TF at 20 Hz
        t = T0 + k * 50_000_000
        tfs = [_tf(T, t, "map", "odom", 0.0, 0.0, 0.0), _tf(T, t, "odom", "base_link", *POSE)]
        tf = T["tf2_msgs/msg/TFMessage"](transforms=tfs)
        msgs.append(("/tf", "tf2_msgs/msg/TFMessage", t, tf))
    for k, r in enumerate(ranges):
        t = T0 + k * 100_000_000
        scan = scan_msg(T, t, "base_laser", ANGLES, r, S.LASER_MIN, S.LASER_MAX)
        msgs.append(("/base_scan", "sensor_msgs/msg/LaserScan", t + 2000, scan))
    return write_ros1(path, msgs, store)


def test_harstream_run_gives_dwell_positions_of_a_person_seated_side_on(tmp_path):
    """The Done-when of issue 27 item 3, end to end: a minute of a person seated side-on in a
    recording, through harstream run: their positions are dwell, where they sit."""
    bag = write_bag(tmp_path / "side_on.bag", side_on_ranges(60.0, seed=3))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert main(["run", str(bag), "--out", str(tmp_path / "run.rrd"), "--quiet"]) == 0
    with (tmp_path / "run.positions.csv").open() as f:
        rows = [r for r in csv.DictReader(f) if r["source"] == "laser"]
    dwell = [r for r in rows if r["status"] == "dwell"]
    assert len(dwell) >= 0.8 * 550 and len(dwell) >= 0.9 * len(rows)
    xy = np.array([[float(r["x"]), float(r["y"])] for r in dwell])
    assert np.hypot(*(xy - SEAT).T).max() < 0.25
    assert len({r["track"] for r in dwell}) == 1
    t = np.array([float(r["t"]) for r in dwell])
    assert t.max() - t.min() > 50  # seconds of bag time
    summary = json.loads((tmp_path / "run.summary.json").read_text())
    assert [np.hypot(*(np.array(h["centroid"]) - SEAT)) < 0.3 for h in summary["hars"]] == [True]
