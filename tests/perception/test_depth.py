"""The depth (head-and-shoulders) detector on rendered frames, and depth -> 3-D positions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from harstream.geometry.boxes import iou_matrix
from harstream.perception.depth import DepthDetector, box_positions
from harstream.sim import sensors as S
from harstream.sim.office import build_office
from harstream.sim.world import ABSENT, SITTING, STANDING


def frame_with(people: list[tuple[float, float, int]], robot=(4.5, 6.0, -math.pi / 2), seed=0):
    """Render office A from the robot, with people (x, y, state) placed by hand."""
    office = build_office()
    xy = np.array([[x, y] for x, y, _ in people]).reshape(-1, 2)
    state = np.array([s for _, _, s in people], dtype=np.int8)
    heading = np.full(len(people), math.pi / 2)
    ids = np.arange(1, len(people) + 1)
    shirts = np.full((len(people), 3), 120.0)
    cam = S.Pinhole()
    frame = S.render(
        office,
        cam,
        np.array(robot),
        xy,
        heading,
        state,
        ids,
        shirts,
        0.0,
        np.random.default_rng(seed),
    )
    depth = frame.depth_mm.astype(np.float32) / 1000.0
    depth[frame.depth_mm == 0] = np.nan
    return frame, depth, cam


@pytest.mark.parametrize(("dist", "state"), [(2.5, STANDING), (4.0, STANDING), (3.0, SITTING)])
def test_finds_a_person_in_front_of_the_robot(dist, state):
    frame, depth, cam = frame_with([(4.5, 6.0 - dist, state)])
    boxes = DepthDetector(cam.K).detect_depth(depth)
    ((truth, _),) = frame.boxes.values()
    assert len(boxes) == 1
    assert iou_matrix(boxes[0], truth)[0, 0] > 0.6


def test_two_people_apart_and_an_empty_room():
    frame, depth, cam = frame_with([(3.6, 3.0, STANDING), (5.4, 3.5, STANDING)])
    boxes = DepthDetector(cam.K).detect_depth(depth)
    assert len(boxes) == 2
    for truth, _ in frame.boxes.values():
        assert max(iou_matrix(b, truth)[0, 0] for b in boxes) > 0.5
    _, empty, cam = frame_with([(0.0, 0.0, ABSENT)])
    assert len(DepthDetector(cam.K).detect_depth(empty)) == 0  # desks and walls are not people


def test_box_positions_back_project_the_window_mean():
    K = np.array([[300.0, 0, 160], [0, 300.0, 120], [0, 0, 1]])
    depth = np.full((240, 320), 2.0, dtype=np.float32)
    depth[100:140, 200:240] = np.nan  # the second box sees no depth at all
    boxes = np.array([[130, 90, 190, 150, 0.9], [205, 105, 235, 135, 0.8]])
    pts, ok = box_positions(boxes, depth, K)
    assert ok.tolist() == [True, False]
    assert pts[0] == pytest.approx([0.0, 0.0, 2.0])
    assert np.isnan(pts[1]).all()


def test_depth_of_a_detected_person_is_near_the_truth():
    _frame, depth, cam = frame_with([(4.5, 3.0, STANDING)])
    boxes = DepthDetector(cam.K).detect_depth(depth)
    pts, ok = box_positions(boxes, depth, cam.K, vertical=0.3)
    assert ok.all()
    # the robot at y = 6 looks south: the person is 3 m ahead, the camera 0.1 m forward of base
    assert pts[0, 2] == pytest.approx(3.0 - 0.1 - 0.17, abs=0.15)  # the chest's surface
    assert abs(pts[0, 0]) < 0.1


def test_detect_cli_depth(tmp_path, capsys):
    """harstream detect --detector depth on a rendered RGB + 16-bit depth pair."""
    import json

    import cv2

    from harstream.cli import main

    frame, _depth, cam = frame_with([(4.5, 3.0, STANDING)])
    rgb, dep = tmp_path / "rgb.png", tmp_path / "depth.png"
    cv2.imwrite(str(rgb), np.zeros((cam.height, cam.width, 3), np.uint8))
    cv2.imwrite(str(dep), frame.depth_mm.astype(np.uint16))
    k = f"{cam.fx},{cam.fy},{cam.cx},{cam.cy}"
    assert main(["detect", str(rgb), "--depth", str(dep), "--intrinsics", k, "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    ((truth, _),) = frame.boxes.values()
    assert doc[0]["image"] == str(rgb) and len(doc[0]["boxes"]) == 1
    assert iou_matrix(np.array(doc[0]["boxes"][0]), truth)[0, 0] > 0.6
    assert main(["detect", str(rgb), "--detector", "depth"]) == 1
    assert "one --depth image per IMAGE" in capsys.readouterr().err
    assert main(["detect", str(rgb), "--depth", str(rgb), "--intrinsics", k]) == 1
    assert "one channel" in capsys.readouterr().err


def test_the_tops_of_a_seated_person_are_drawn():
    """Seen from above at 1.5 m, the shoulders' top hides the wall between head and torso."""
    frame, depth, _cam = frame_with([(4.5, 6.0 - 1.6, SITTING)])
    ((box, _),) = frame.boxes.values()
    col = (box[0] + box[2]) // 2
    z = depth[box[1] : box[3], col]
    assert np.isfinite(z).mean() > 0.9
    assert np.nanmax(z) < 2.0  # no pixel of the column reaches the wall behind (> 3 m)


def test_depth_detector_with_the_camera_height_from_tf():
    frame, depth, cam = frame_with([(4.5, 6.0 - 1.6, SITTING), (3.2, 2.5, STANDING)])
    boxes = DepthDetector(cam.K, camera_height=S.CAMERA_OFFSET[2]).detect_depth(depth)
    assert len(boxes) == 2
    for truth, _ in frame.boxes.values():
        assert max(iou_matrix(b, truth)[0, 0] for b in boxes) > 0.5
