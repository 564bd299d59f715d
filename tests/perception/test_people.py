"""perception.people: one call per sensor, people in the sensor's frame."""

from __future__ import annotations

import math

import numpy as np

from harstream.perception.people import CameraPeople, LaserPeople, jpeg
from harstream.sim import sensors as S
from harstream.sim.office import build_office
from harstream.sim.world import STANDING, WALKING
from harstream.sources.convert import Scan
from tests.perception.test_depth import frame_with


def test_laser_people_pairs_two_simulated_legs():
    office = build_office()
    pose = np.array([4.5, 6.0, -math.pi / 2])  # room A, looking south
    person = np.array([[4.5, 4.0]])
    # walking towards the robot, mid-stride: one leg 18 cm ahead, the other 18 cm behind
    ranges = S.laser_scan(
        office,
        pose,
        person,
        np.array([math.pi / 2]),
        np.array([WALKING], np.int8),
        1 / (4 * 1.8),
        np.random.default_rng(0),
    ).astype(np.float64)
    ranges[~np.isfinite(ranges)] = np.nan
    ang = -S.LASER_FOV / 2 + np.arange(S.LASER_BEAMS) * (S.LASER_FOV / (S.LASER_BEAMS - 1))
    scans = [Scan(0, "laser", ang, ranges)] * 3
    found = LaserPeople("real+sim")(scans)
    assert len(found) == 3
    people, scores = found[0]
    assert len(people) == 1 and scores[0] >= 0.49
    # the person is 2 m ahead of the base, the laser 0.2 m ahead of it: (1.8, 0) in its frame
    assert np.hypot(*(people[0] - [1.8, 0.0])) < 0.15


def test_camera_people_boxes_and_chest_points():
    frame, depth, cam = frame_with([(4.5, 3.0, STANDING)])
    cp = CameraPeople("depth")
    boxes = cp.boxes(None, depth, cam.K, S.CAMERA_OFFSET[2])
    assert len(boxes) == 1
    pts, ok = cp.points(boxes, depth, cam.K)
    assert ok.all() and abs(pts[0, 2] - (3.0 - 0.1 - 0.17)) < 0.15
    assert len(CameraPeople("hog").boxes(None, depth, cam.K)) == 0  # no RGB, no boxes
    assert jpeg(_compressed(frame.rgb))[:2] == b"\xff\xd8"


def _compressed(rgb):
    import cv2

    class Msg:  # the fields of sensor_msgs/CompressedImage that matter here
        format = "jpeg"
        data = np.frombuffer(cv2.imencode(".jpg", rgb)[1].tobytes(), np.uint8)

    return Msg()
