"""train-legs and legs, as a user runs them, on the real leg_tracker bags."""

from __future__ import annotations

import json
import subprocess
import sys

from tests.conftest import shared


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "harstream", *args], capture_output=True, text=True, timeout=300
    )


def test_train_then_detect(tmp_path):
    pos = shared("laser/leg_tracker/positive_2_extracted.bag")
    neg = shared("laser/leg_tracker/negative_2.bag")
    model = tmp_path / "legs.onnx"
    proc = _run(
        "train-legs",
        "--positive",
        str(pos),
        "--negative",
        str(neg),
        "--out",
        str(model),
        "--estimators",
        "10",
    )
    assert proc.returncode == 0, proc.stderr
    assert "precision" in proc.stdout and model.stat().st_size > 0
    tp, _fp, fn = (int(v) for v in proc.stdout.splitlines()[3].split()[:3])
    assert tp + fn > 0  # the held-out part has labelled legs
    proc = _run("legs", str(pos), "--model", str(model), "--json")
    assert proc.returncode == 0, proc.stderr
    scans = json.loads(proc.stdout)
    assert len(scans) == 83
    assert set(scans[0]) == {"t", "frame", "legs", "people"} and scans[0]["frame"] == "right_laser"
    assert [s["t"] for s in scans] == sorted(s["t"] for s in scans)
    assert sum(len(s["legs"]) for s in scans) > 0
    assert all(len(p) == 3 for s in scans for p in s["people"])


def test_legs_with_the_shipped_model():
    proc = _run("legs", str(shared("laser/leg_tracker/positive_1_extracted.bag")))
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("197 scans:")


def test_bad_input(tmp_path):
    proc = _run("legs", str(tmp_path / "none.bag"), "--model", str(tmp_path / "m.onnx"))
    assert proc.returncode == 1 and len(proc.stderr.strip().splitlines()) == 1
    proc = _run("train-legs", "--out", str(tmp_path / "m.onnx"))
    assert proc.returncode == 1 and "--positive" in proc.stderr
