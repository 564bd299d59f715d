"""Each sensor's reach from the sensor: a laser's beams, a given detector's detections."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from harstream.cli import main
from harstream.preprocess.reject import DEFAULT_MAX_RANGE
from harstream.presence.reach import LASER_CAP_M, MARGIN_M, DetectorReach, laser_reach


def test_a_laser_finds_legs_as_far_as_its_beams_and_range_allow():
    one_degree = np.radians(np.arange(0.0, 360.0, 1.0))
    fine = np.radians(np.arange(-135.0, 135.0, 0.25))
    assert laser_reach(one_degree, 30.0) == pytest.approx(0.10 / (2 * math.radians(1.0)))
    assert laser_reach(fine, 30.0) == LASER_CAP_M  # fine beams: the cap
    assert laser_reach(fine, 4.0) == 4.0  # a short scanner: its range_max
    assert laser_reach(fine, math.inf) == LASER_CAP_M


def test_a_detector_reaches_as_far_as_it_reports_people_and_a_margin():
    r = DetectorReach()
    assert r.value == DEFAULT_MAX_RANGE  # nothing seen yet
    r.add(np.r_[np.linspace(1.0, 7.5, 500), [np.nan, 40.0]])
    assert 7.2 + MARGIN_M <= r.value <= 7.6 + MARGIN_M


def _far_desk_csv(path, desk_y: float = 5.5, detector_m: float = 6.0):
    """A robot driving up and down y = 0 at 0.5 m/s past a desk at (0, desk_y) whose sitter
    its detector reports while within ``detector_m``; a person it walks beside (1 m away) is
    reported all along, so the detector's reach shows in its data."""
    rng = np.random.default_rng(2)
    t = np.arange(0.0, 800.0, 0.1)
    phase = (t % 80.0) / 40.0
    rx = np.where(phase < 1, -10 + 20 * phase, 10 - 20 * (phase - 1))
    rows = ["t,x,y,robot_x,robot_y,id"]
    for tk, x in zip(t.tolist(), rx.tolist(), strict=True):
        pid = 1 + int(tk // 40.0)
        if math.hypot(x, desk_y) <= detector_m:
            dx, dy = rng.normal(0, 0.08, 2)
            rows.append(f"{tk:.2f},{dx:.3f},{desk_y + dy:.3f},{x:.3f},0.0,{pid}")
        # others, at every distance up to the detector's reach, walking by
        d = detector_m * ((tk * 0.37) % 1.0)
        rows.append(f"{tk:.2f},{x + 1.3:.3f},{-d:.3f},{x:.3f},0.0,{10000 + int(tk)}")
    path.write_text("\n".join(rows) + "\n")
    return path


def test_a_desk_seen_only_from_5_to_6_m_is_found_unless_the_range_is_set(tmp_path):
    csv = _far_desk_csv(tmp_path / "far.csv")
    out = tmp_path / "hars.geojson"
    assert main(["regions", str(csv), "--hars-out", str(out)]) == 0
    hars = [f["properties"] for f in json.loads(out.read_text())["features"]]
    assert any(math.hypot(h["centroid"][0], h["centroid"][1] - 5.5) < 0.5 for h in hars), hars
    assert main(["regions", str(csv), "--hars-out", str(out), "--max-range", "auto"]) == 0
    assert [f["properties"] for f in json.loads(out.read_text())["features"]] == hars  # the default
    assert main(["regions", str(csv), "--hars-out", str(out), "--max-range", "5"]) == 0
    assert json.loads(out.read_text())["features"] == []  # set by hand: 5 m, as before


def test_the_summary_says_how_far_each_sensor_was_taken_to_see(tmp_path):
    bag = tmp_path / "floor.bag"
    argv = ["simulate", "--layout", "random", "--seed", "4", "--regime", "short-scanner"]
    assert main([*argv, "--duration", "40", "--sensors", "laser,people", str(bag)]) == 0
    truth = json.loads((tmp_path / "floor.bag.truth.json").read_text())["drawn"]["scanner"]
    out = tmp_path / "run"
    assert main(["run", str(bag), "--out", str(out), "--quiet", "--no-heatmap"]) == 0
    reach = json.loads((tmp_path / "run.summary.json").read_text())["reach_m"]
    angles = truth["angle_min"] + truth["angle_increment"] * np.arange(truth["beams"])
    assert reach["laser laser"] == pytest.approx(laser_reach(angles, truth["range_max"]), abs=0.01)
    assert reach["laser laser"] <= 6.0  # the short scanner's range_max
    assert 0 < reach["positions"] <= 8.5
