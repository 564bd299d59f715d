"""The simulated recording: readable by plain rosbags, consistent with its ground truth."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from harstream.errors import SinkError
from harstream.geometry.tf import TfBuffer
from harstream.sim.recording import CAMERA_FRAME, TOPICS, simulate_recording
from harstream.sources import convert
from harstream.sources.recording import Recording

WANTED = {
    "sensor_msgs/msg/CompressedImage",
    "sensor_msgs/msg/Image",
    "sensor_msgs/msg/CameraInfo",
    "sensor_msgs/msg/LaserScan",
    "tf2_msgs/msg/TFMessage",
    "nav_msgs/msg/OccupancyGrid",
}


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    out = tmp_path_factory.mktemp("sim") / "office.bag"
    return simulate_recording(out, "bag", duration_s=90.0, seed=7)


@pytest.mark.parametrize("fmt", ["bag", "mcap", "db3"])
def test_opens_in_plain_rosbags(tmp_path, fmt):
    sim = simulate_recording(tmp_path / f"office.{fmt}", fmt, duration_s=12.0, seed=1)
    with AnyReader([sim.path]) as reader:
        types = {c.msgtype for c in reader.connections}
        counts = {c.topic: c.msgcount for c in reader.connections}
        assert types >= WANTED
        assert counts == sim.counts
        con = next(c for c in reader.connections if c.topic == TOPICS["depth"])
        _, _, raw = next(reader.messages(connections=[con]))
        depth = reader.deserialize(raw, con.msgtype)
        assert (depth.encoding, depth.width, depth.height) == ("16UC1", 320, 240)
    assert counts[TOPICS["scan"]] == 120 and counts[TOPICS["camera"]] == 24  # 10 Hz, 2 Hz
    truth = json.loads(sim.truth.read_text())
    assert truth["recording"] == str(sim.path) and truth["regions"]


def test_deterministic_by_seed(tmp_path):
    a = simulate_recording(tmp_path / "a.bag", "bag", duration_s=6.0, seed=3)
    b = simulate_recording(tmp_path / "b.bag", "bag", duration_s=6.0, seed=3)
    ta, tb = json.loads(a.truth.read_text()), json.loads(b.truth.read_text())
    ta.pop("recording"), tb.pop("recording")
    assert ta == tb
    with AnyReader([a.path]) as ra, AnyReader([b.path]) as rb:
        assert [raw for _, _, raw in ra.messages()] == [raw for _, _, raw in rb.messages()]


def test_refuses_to_overwrite(tmp_path):
    (tmp_path / "x.bag").write_text("keep me")
    with pytest.raises(SinkError, match="exists"):
        simulate_recording(tmp_path / "x.bag", "bag", duration_s=2.0)
    assert (tmp_path / "x.bag").read_text() == "keep me"


def test_tf_chain_reproduces_the_true_path_outside_bursts(bag):
    truth = json.loads(bag.truth.read_text())
    tf = TfBuffer(cache_ns=10**12)  # keep the whole history: the truth is checked afterwards
    with Recording([bag.path]) as rec:
        for m in rec.messages({TOPICS["tf"], TOPICS["tf_static"]}):
            tf.add_message(m.msg, static=m.topic == TOPICS["tf_static"])
    bursts = truth["localisation_errors"]
    checked = 0
    for t, x, y, yaw in truth["robot"][2:-2]:
        if any(b["start_ns"] - 10**9 <= t <= b["end_ns"] + 10**9 for b in bursts):
            continue
        px, py, pyaw = tf.robot_pose(t)
        assert math.hypot(px - x, py - y) < 0.02
        assert abs((pyaw - yaw + math.pi) % (2 * math.pi) - math.pi) < 0.01
        checked += 1
    assert checked > 100


def test_laser_sees_walls_and_legs(bag):
    with Recording([bag.path]) as rec:
        scans = [convert.laser_scan(m.msg) for m in rec.messages({TOPICS["scan"]})]
    assert len(scans) == 900
    valid = np.mean([np.isfinite(s.ranges).mean() for s in scans])
    assert valid > 0.6  # indoors most beams hit something within 10 m
    assert scans[0].frame == "laser" and len(scans[0].ranges) == 541


def test_depth_of_visible_people_back_projects_onto_their_truth(bag):
    truth = json.loads(bag.truth.read_text())
    frames = {f["t_ns"]: f["people"] for f in truth["camera_frames"]}
    tf = TfBuffer()
    errors = []
    with Recording([bag.path]) as rec:
        info = None
        for m in rec.messages(
            {TOPICS["tf"], TOPICS["tf_static"], TOPICS["depth"], TOPICS["camera_info"]}
        ):
            if m.topic in (TOPICS["tf"], TOPICS["tf_static"]):
                tf.add_message(m.msg, static=m.topic == TOPICS["tf_static"])
            elif m.topic == TOPICS["camera_info"]:
                info = convert.camera_info(m.msg)
            elif info is not None:
                t = convert.stamp_ns(m.msg.header)
                depth = convert.depth_m(m.msg)
                for person in frames.get(t, []):
                    x0, y0, x1, y1 = person["box"]
                    if person["pixels"] < 500:
                        continue
                    u, v = (x0 + x1) // 2, y0 + (y1 - y0) // 3  # the chest
                    window = depth[v - 2 : v + 3, u - 2 : u + 3]
                    if not np.isfinite(window).any():
                        continue
                    z = float(np.nanmean(window))
                    k = info.K
                    p_cam = np.array(
                        [[z * (u - k[0, 2]) / k[0, 0], z * (v - k[1, 2]) / k[1, 1], z]]
                    )
                    p_map = tf.lookup("map", CAMERA_FRAME, t).apply(p_cam)[0]
                    errors.append(
                        math.hypot(p_map[0] - person["xy"][0], p_map[1] - person["xy"][1])
                    )
    assert len(errors) >= 10
    assert np.median(errors) < 0.3  # the chest's surface lies ~0.2 m in front of the body's centre


def test_truth_tracks_and_regions(bag):
    truth = json.loads(bag.truth.read_text())
    kinds = {p["kind"] for p in truth["people"]}
    assert {"worker", "passer"} <= kinds
    assert {r["kind"] for r in truth["regions"]} == {"har", "passing"}
    assert any(f["people"] for f in truth["camera_frames"])
    assert truth["camera_frames"][0]["t_ns"] >= truth["start_ns"]


def test_laser_people_truth_lies_on_the_scans_returns(bag):
    """Per scan, the people the truth says the laser saw have returns round their centre (in the
    laser frame), and the hidden ones (no returns) are in range and field of view."""
    truth = json.loads(bag.truth.read_text())["laser_people"]
    with Recording([bag.path]) as rec:
        scans = [convert.laser_scan(m.msg) for m in rec.messages({TOPICS["scan"]})]
    assert [t for t, _ in truth["scans"]] == [s.t_ns for s in scans]
    seen = hidden = 0
    for (_, people), scan in zip(truth["scans"], scans, strict=True):
        pts = scan.points[np.isfinite(scan.ranges)]
        for _pid, x, y, beams, state in people:
            assert state in (1, 2, 3) and beams >= 0
            near = int((np.hypot(pts[:, 0] - x, pts[:, 1] - y) <= 0.45).sum())
            if beams > 0:
                seen += 1
                assert near >= beams
            else:
                hidden += 1
                assert math.hypot(x, y) <= 10.01 and abs(math.atan2(y, x)) <= math.radians(135.1)
    assert seen > 500 and hidden > 50
