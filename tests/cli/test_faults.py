"""harstream run under faults: killed mid-run, or told to write where it must not."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys

import pytest

from harstream.sim.recording import simulate_recording

OUTPUTS = ("run.rrd", "run.hars.geojson", "run.positions.csv", "run.summary.json")


def _cmd(bag, out):
    return [sys.executable, "-m", "harstream", "run", str(bag), "--out", str(out), "--quiet"]


def _started(bag, rrd) -> subprocess.Popen:
    """A run of ``bag`` into ``rrd``, returned once its progress says a fifth is done."""
    cmd = [c for c in _cmd(bag, rrd) if c != "--quiet"]  # progress lines on stderr (no tty)
    proc = subprocess.Popen(
        cmd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # a job started in the background by a shell inherits SIGINT ignored; a user's Ctrl-C
        # reaches a process that has its default handler
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    assert proc.stderr is not None
    for line in proc.stderr:
        if line.startswith("harstream run:") and int(line.split("%")[0].split()[-1]) >= 20:
            break
    assert proc.poll() is None, "the run ended before it could be stopped"
    return proc


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    out = tmp_path_factory.mktemp("faults") / "floor.bag"
    return simulate_recording(out, "bag", 240.0, seed=5, layout="random", sensors=("laser",)).path


def test_sigkill_mid_run_leaves_every_earlier_output_byte_identical(bag, tmp_path):
    rrd = tmp_path / "run.rrd"
    first = subprocess.run(_cmd(bag, rrd), capture_output=True, text=True, timeout=300)
    assert first.returncode == 0, first.stderr
    before = {name: (tmp_path / name).read_bytes() for name in OUTPUTS}
    partial = tmp_path / "run.rrd.partial"
    proc = _started(bag, rrd)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert {name: (tmp_path / name).read_bytes() for name in OUTPUTS} == before
    assert partial.exists()  # what the killed run had written, clearly named


def test_an_interrupted_run_completes_its_outputs(bag, tmp_path):
    rrd = tmp_path / "run.rrd"
    partial = tmp_path / "run.rrd.partial"
    proc = _started(bag, rrd)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert json.loads((tmp_path / "run.summary.json").read_text())["interrupted"] is True
    assert all((tmp_path / name).stat().st_size > 0 for name in OUTPUTS)
    assert not partial.exists() and "Traceback" not in err


@pytest.mark.parametrize("flag", ["--hars-out", "--positions-out", "--summary-out", "--out"])
def test_a_target_that_is_not_a_regular_file_is_refused_before_any_work(bag, tmp_path, flag):
    fifo = tmp_path / "target"
    os.mkfifo(fifo)
    cmd = [sys.executable, "-m", "harstream", "run", str(bag), "--quiet", flag, str(fifo)]
    if flag != "--out":
        cmd += ["--out", str(tmp_path / "run.rrd")]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1
    assert proc.stderr.count("\n") == 1 and "not a regular file" in proc.stderr
    assert not (tmp_path / "run.rrd").exists() and not (tmp_path / "run.rrd.partial").exists()
