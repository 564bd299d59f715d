"""harstream eval-people on a simulated recording, as a user runs it."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace

import pytest

from harstream.sim.recording import simulate_recording
from harstream.sim.regimes import LEGACY, draw_scenario


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "harstream", *args], capture_output=True, text=True, timeout=300
    )


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    """A random floor seen with the office's scanner, seated people facing it or turned away
    (the sensors and people the 0.8 recall was measured with; seed 11's own draw -- 680 beams
    over 220 degrees, 2 cm noise, a third of the seated side-on, a fifth with a leg hidden --
    scores 0.70: the regimes' eval is where that shows)."""
    out = tmp_path_factory.mktemp("people") / "floor.bag"
    drawn = draw_scenario(11)
    office_sensors = replace(
        drawn, scanner=LEGACY.scanner, crowd=replace(drawn.crowd, side_on=0.0, hidden=0.0)
    )
    return simulate_recording(
        out,
        "bag",
        duration_s=120.0,
        seed=11,
        layout="random",
        sensors=("laser",),
        scenario=office_sensors,
    )


def test_scores_the_tracker_against_the_simulators_truth(sim):
    proc = _run("eval-people", str(sim.path), "--truth", str(sim.truth), "--json")
    assert proc.returncode == 0, proc.stderr
    got = json.loads(proc.stdout)
    assert got["scans"] == 1200 and got["visible"] > 300
    assert got["recall"] >= 0.8 and got["precision"] >= 0.85
    assert got["motp"] < 0.15 and got["by_state"]
    text = _run("eval-people", str(sim.path), "--truth", str(sim.truth))
    assert text.returncode == 0 and "MOTA" in text.stdout and "recall" in text.stdout


def test_a_wrong_truth_scores_low(sim, tmp_path):
    """The people moved 2 m: what the tracker reports no longer matches."""
    doc = json.loads(sim.truth.read_text())["laser_people"]
    moved = {
        "format": "harstream.people-truth/1",
        "scans": [[t, [[i, x + 2.0, y, b, s] for i, x, y, b, s in p]] for t, p in doc["scans"]],
    }
    f = tmp_path / "moved.json"
    f.write_text(json.dumps(moved))
    got = json.loads(_run("eval-people", str(sim.path), "--truth", str(f), "--json").stdout)
    assert got["recall"] < 0.2


def test_bad_input(sim, tmp_path):
    proc = _run("eval-people", str(sim.path), "--truth", str(tmp_path / "none.json"))
    assert proc.returncode == 2 and "no such file" in proc.stderr and "Traceback" not in proc.stderr
    other = tmp_path / "other.json"
    other.write_text(json.dumps({"format": "harstream.people-truth/1", "scans": [[5, []]]}))
    proc = _run("eval-people", str(sim.path), "--truth", str(other))
    assert proc.returncode == 1 and "none of its 1 scans" in proc.stderr
