"""Weeks of patrols as a position file: deterministic, readable by harstream, the truth's
schedules and states are what the detections show."""

from __future__ import annotations

import json

import numpy as np
import pytest

from harstream.errors import ParameterError
from harstream.geometry.polygon import contains
from harstream.sim.schedule import DAY, MONDAY_NS
from harstream.sim.weeks import BIN_NS, simulate_weeks
from harstream.sources.positions import read_positions


@pytest.fixture(scope="module")
def week(tmp_path_factory):
    path = tmp_path_factory.mktemp("weeks") / "w.csv"
    return path, simulate_weeks(path, 7, 5)


def test_a_week_is_the_same_from_the_same_seed(week, tmp_path):
    path, truth = week
    again = tmp_path / "w.csv"
    simulate_weeks(again, 7, 5)
    assert again.read_bytes() == path.read_bytes()
    first = json.loads(path.with_name("w.csv.truth.json").read_text())
    assert json.loads((tmp_path / "w.csv.truth.json").read_text())["places"] == first["places"]
    assert len(truth["places"]) == len(first["places"]) > 0
    with pytest.raises(ParameterError):
        simulate_weeks(tmp_path / "x.csv", 0, 5)


def test_detections_are_where_and_when_the_truth_says_someone_was(week):
    path, truth = week
    obs, track = read_positions(path, "csv")
    assert (track == -1).all() and np.isfinite(obs.robot_xy).all()
    epoch = truth["epoch_ns"]  # the office's local Monday midnight, its offset drawn
    assert epoch == MONDAY_NS - round(truth["utc_offset_h"] * 3600) * 10**9
    assert obs.t_ns.min() >= epoch and obs.t_ns.max() < epoch + 7 * DAY
    seen = np.isfinite(obs.xy).all(axis=1)
    assert 0 < seen.sum() < len(obs)  # stamps with nobody in view are rows too
    # while on patrol only: every row lies in one of the truth's patrols (the file's ms)
    spans = np.array(truth["patrols"]) + np.array([[-1_000_000, 1_000_000]])
    inside = (obs.t_ns[:, None] >= spans[:, 0]) & (obs.t_ns[:, None] <= spans[:, 1])
    assert inside.any(axis=1).all()
    for place in truth["places"]:
        at = seen & contains(np.array(place["polygon"]), np.nan_to_num(obs.xy, nan=1e9))
        bins = np.unique((obs.t_ns[at] - epoch) // BIN_NS)
        occupied = set(place["occupied"])
        # a place's detections fall in its occupied bins (but for passers-by)
        if len(bins) and place["kind"] == "desk":
            assert np.mean([b in occupied for b in bins.tolist()]) > 0.9, place["name"]
        assert place["schedule"]["kind"] == place["kind"]


def test_nights_are_empty_unless_someone_works_late(week):
    _, truth = week
    n_bins = 7 * DAY // BIN_NS
    hour = (np.arange(n_bins) * BIN_NS % DAY) / 3.6e12
    for place in truth["places"]:
        occupied = np.zeros(n_bins, bool)
        occupied[place["occupied"]] = True
        night = (hour < 5) | (hour >= 23)
        assert occupied[night].mean() < 0.08, place["name"]
