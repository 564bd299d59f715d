"""harstream eval-people with truth on a topic, as leg_tracker_benchmarks' bags carry it
(leg_tracker/Person: a pose and an id, no header, in the laser frame), and people tracked in the
world frame as harstream run tracks them (issue 28).

The bag is made here: a robot creeping along x past a person standing still, legs apart, and a
post of a leg's size (furniture). Seen from the laser the post comes nearer, as if it walked;
in the world it stays put."""

from __future__ import annotations

import json
import math
import types
import warnings
from pathlib import Path

import numpy as np
import pytest

from harstream.cli import main
from harstream.sim import sensors as S
from harstream.sim.world import STANDING
from harstream.sources.convert import beam_angles
from harstream.sources.types import base_store
from tests.engine.office_bag import T0, _tf, scan_msg, write_ros1

ROOM = types.SimpleNamespace(
    walls=np.array([[0, 0, 9, 0], [9, 0, 9, 7], [9, 7, 0, 7], [0, 7, 0, 0]], float),
    furniture_segments=np.zeros((0, 4)),
)
PERSON = (5.0, 4.2)  # standing, facing the robot's path
POST = (4.6, 2.2)  # a leg-sized post, still
SECONDS = 30.0
ANGLES = beam_angles(-S.LASER_FOV / 2, S.LASER_FOV / (S.LASER_BEAMS - 1), S.LASER_BEAMS)
PERSON_MSG = "# Pose of a person\ngeometry_msgs/Pose pose\nuint32 id\n"


def _pose(k: int) -> tuple[float, float, float]:
    return (1.0 + 0.05 * k / 10, 3.0, 0.0)  # 5 cm/s: 1.5 m in 30 s


def write_bag(path: Path, tf: bool = True, truth: bool = True) -> Path:
    """10 Hz scans; TF map -> odom -> base_link -> base_laser (with ``tf``); a Person message
    on /ground_truth_people_tracks per scan, at its stamp, in base_laser (with ``truth``)."""
    from rosbags.typesys import get_types_from_msg

    store = base_store(True)
    store.register(get_types_from_msg(PERSON_MSG, "leg_tracker/msg/Person"))
    T = store.types
    rng = np.random.default_rng(3)
    msgs = []
    if tf:
        static = [_tf(T, T0, "base_link", "base_laser", S.LASER_OFFSET[0], 0.0, 0.0)]
        msgs.append(
            (
                "/tf_static",
                "tf2_msgs/msg/TFMessage",
                T0,
                T["tf2_msgs/msg/TFMessage"](transforms=static),
            )
        )
    for k in range(int(SECONDS * 10)):
        t = T0 + k * 100_000_000
        pose = np.array(_pose(k))
        if tf:
            tfs = [_tf(T, t, "map", "odom", 0.0, 0.0, 0.0), _tf(T, t, "odom", "base_link", *pose)]
            msgs.append(
                (
                    "/tf",
                    "tf2_msgs/msg/TFMessage",
                    t - 1000,
                    T["tf2_msgs/msg/TFMessage"](transforms=tfs),
                )
            )
        one = np.array([STANDING], np.int8)
        person = S.laser_scan(
            ROOM, pose, np.array([PERSON]), np.array([-math.pi / 2]), one, 0.0, rng
        )
        post = S.laser_scan(ROOM, pose, np.array([POST]), np.zeros(1), one, 0.0, rng, half_gap=0.0)
        r = np.minimum(person, post).astype(np.float32)
        scan = scan_msg(T, t, "base_laser", ANGLES, r, S.LASER_MIN, S.LASER_MAX)
        msgs.append(("/scan", "sensor_msgs/msg/LaserScan", t + 60_000_000, scan))
        if truth:  # the person in the laser frame, at the scan's stamp (as the benchmark's)
            lx = PERSON[0] - pose[0] - S.LASER_OFFSET[0]
            p = T["geometry_msgs/msg/Pose"](
                position=T["geometry_msgs/msg/Point"](x=lx, y=PERSON[1] - pose[1], z=0.0),
                orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
            )
            msgs.append(
                (
                    "/ground_truth_people_tracks",
                    "leg_tracker/msg/Person",
                    t + 2_000_000,
                    T["leg_tracker/msg/Person"](pose=p, id=7),
                )
            )
    return write_ros1(path, msgs, store)


def _score(capsys, bag: Path, *more: str) -> dict:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert main(["eval-people", str(bag), "--json", *more]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.fixture(scope="module")
def bags(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("topic")
    return {"tf": write_bag(d / "tf.bag"), "no_tf": write_bag(d / "no_tf.bag", tf=False)}


def test_the_person_topic_is_the_truth_and_the_world_frame_keeps_the_post_out(bags, capsys):
    world = _score(capsys, bags["tf"])
    laser = _score(capsys, bags["no_tf"])  # no TF: tracked in the laser's frame
    for got in (world, laser):
        assert got["scans"] == 300 and got["visible"] == 300  # every scan, one annotation each
        # found once a leg pair is seen (a person standing as still as this shows the laser
        # one leg at first: no fidget, so the still rule waits)
        assert got["matches"] >= 0.5 * 300 and got["id_switches"] == 0
    # the post, coming nearer in the laser frame, is a walker there; in the world it stays put
    assert laser["false_alarms"] >= 100
    assert world["false_alarms"] <= 0.2 * laser["false_alarms"]


def test_the_benchmark_terms_and_its_radius_are_printed(bags, capsys):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert (
            main(["eval-people", str(bags["tf"]), "--truth-topic", "/ground_truth_people_tracks"])
            == 0
        )
    out = capsys.readouterr().out
    assert "300 annotated people (on /ground_truth_people_tracks), matched within 0.75 m" in out
    line = next(x for x in out.splitlines() if "as the benchmark counts" in x)
    got = _score(capsys, bags["tf"], "--radius", "0.75")
    assert f"valid {got['matches'] - got['id_switches']:,}," in line
    assert f"of {got['visible']:,} annotations" in line


def test_no_truth_anywhere_is_one_clear_line(tmp_path, capsys):
    bag = write_bag(tmp_path / "bare.bag", truth=False)
    assert main(["eval-people", str(bag)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no truth: give --truth T.json" in err[0]
    assert main(["eval-people", str(bag), "--truth-topic", "/nope"]) == 1
    assert "no topic /nope" in capsys.readouterr().err


def test_a_truth_file_and_a_truth_topic_together_are_refused(bags, tmp_path, capsys):
    f = tmp_path / "t.json"
    f.write_text('{"format": "harstream.people-truth/1", "scans": []}')
    args = ["eval-people", str(bags["tf"]), "--truth", str(f), "--truth-topic", "/x"]
    assert main(args) == 1
    assert "give --truth or --truth-topic, not both" in capsys.readouterr().err


def test_only_the_bearings_asked_for_are_scored(bags, capsys):
    """--bearings MIN,MAX (leg_tracker_benchmarks' constrain_to_specific_angle): truth and
    tracks outside the laser-frame sector are left out. In the laser's frame the person stands
    at +17..+28 degrees, the post (a false walker there) at -13..-23."""
    left = _score(capsys, bags["no_tf"], "--bearings=0,90")
    right = _score(capsys, bags["no_tf"], "--bearings=-90,0")
    both = _score(capsys, bags["no_tf"])
    assert left["visible"] == both["visible"] == 300 and right["visible"] == 0
    assert left["matches"] == both["matches"]
    assert left["false_alarms"] <= 5 and right["false_alarms"] >= 100
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert main(["eval-people", str(bags["no_tf"]), "--bearings=12,-80"]) == 2
    assert "MIN,MAX degrees" in capsys.readouterr().err
