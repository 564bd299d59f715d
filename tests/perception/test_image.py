"""Image detectors on real photos, and the detect command."""

from __future__ import annotations

import json
import subprocess
import sys

import cv2
import numpy as np
import pytest

from harstream.errors import SourceError
from harstream.geometry.boxes import iou_matrix
from harstream.perception.image import HogDetector, OnnxDetector, nms, recognise_layout
from tests.conftest import shared


def rgb(name: str) -> np.ndarray:
    return cv2.cvtColor(cv2.imread(str(shared(f"images/{name}"))), cv2.COLOR_BGR2RGB)


@pytest.fixture(scope="module")
def yolox():
    return OnnxDetector(shared("models/yolox_nano/yolox_nano.onnx"))


def test_layouts_are_recognised_from_shapes():
    assert recognise_layout([1, 3549, 85], 416, 416) == "yolox"
    assert recognise_layout([1, 25200, 85], 640, 640) == "yolov5"
    assert recognise_layout([1, 84, 8400], 640, 640) == "yolov8"
    assert recognise_layout([1, 85, 22, 22], 352, 352) == "fastestdet"
    with pytest.raises(SourceError, match="--layout"):
        recognise_layout([1, 10], 416, 416)


def test_nms_keeps_the_best_of_overlapping_boxes():
    boxes = np.array([[0, 0, 10, 10, 0.9], [1, 1, 11, 11, 0.8], [20, 20, 30, 30, 0.7]])
    assert nms(boxes)[:, 4].tolist() == [0.9, 0.7]
    assert len(nms(np.empty((0, 5)))) == 0


def test_yolox_finds_the_two_men_and_agrees_with_fastestdet(yolox):
    fast = OnnxDetector(shared("models/fastestdet/FastestDet.onnx"))
    assert (yolox.layout, fast.layout) == ("yolox", "fastestdet")
    img = rgb("basketball1.png")
    a = yolox.detect(img)
    b = fast.detect(img)
    assert len(a) == 2 and (a[:, 4] > 0.7).all()
    assert a[:, 0].min() < 100 and a[:, 2].max() > 600  # one at each side of the frame
    for box in a:  # a second model, another layout, the same people
        assert max(iou_matrix(box, other)[0, 0] for other in b) > 0.6


def test_yolox_counts_people_in_real_photos(yolox):
    assert len(yolox.detect(rgb("coco_val2017_000000009400.jpg"))) >= 8  # nine at laptops
    assert len(yolox.detect(rgb("astronaut.png"))) == 1
    assert len(yolox.detect(rgb("camera.png"))) == 1
    empty = np.full((300, 400, 3), 200, dtype=np.uint8)
    assert len(yolox.detect(empty)) == 0


def test_hog_baseline_finds_a_standing_man():
    boxes = HogDetector().detect(rgb("basketball1.png"))
    assert len(boxes) >= 1 and boxes[:, 4].max() > 0.5


def test_bad_models(tmp_path):
    with pytest.raises(SourceError, match="no such model"):
        OnnxDetector(tmp_path / "none.onnx")
    bad = tmp_path / "bad.onnx"
    bad.write_bytes(b"junk")
    with pytest.raises(SourceError, match="not a usable ONNX"):
        OnnxDetector(bad)


def test_detect_cli_json(tmp_path):
    img = shared("images/basketball2.png")
    model = shared("models/yolox_nano/yolox_nano.onnx")
    proc = subprocess.run(
        [sys.executable, "-m", "harstream", "detect", str(img), "--model", str(model), "--json"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert doc[0]["image"] == str(img) and len(doc[0]["boxes"]) == 2
    assert all(len(b) == 5 and b[0] < b[2] and b[1] < b[3] for b in doc[0]["boxes"])
    (tmp_path / "x.png").write_text("not an image")
    for args in (
        ["detect", str(tmp_path / "x.png")],
        ["detect", str(tmp_path / "nope.png")],
        ["detect", str(img), "--detector", "onnx"],
    ):
        bad = subprocess.run(
            [sys.executable, "-m", "harstream", *args], capture_output=True, text=True, timeout=120
        )
        assert bad.returncode != 0 and len(bad.stderr.strip().splitlines()) == 1, bad.stderr
