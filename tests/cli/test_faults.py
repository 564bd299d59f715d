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
    again = subprocess.run(_cmd(bag, rrd), capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    said = [line for line in again.stderr.splitlines() if "partial" in line]
    assert said == [  # the next run says what it replaces, in one line
        f"harstream: warning: {partial} was left by a run that did not finish (killed?): "
        "it is replaced"
    ]
    assert not partial.exists() and rrd.stat().st_size > 0
    assert (tmp_path / "run.hars.geojson").read_bytes() == before["run.hars.geojson"]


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


@pytest.fixture(scope="module")
def short_bag(tmp_path_factory):
    out = tmp_path_factory.mktemp("disk") / "short.bag"
    return simulate_recording(out, "bag", 120.0, seed=2, sensors=("laser", "people")).path


@pytest.fixture
def small_disk(tmp_path):
    """A 16 MB tmpfs to fill (mounting one needs root; skipped without it)."""
    mnt = tmp_path / "disk"
    mnt.mkdir()
    r = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=16m", "tmpfs", str(mnt)],
        capture_output=True,
        text=True,
    )
    if r.returncode:
        pytest.skip(f"cannot mount a tmpfs to fill: {r.stderr.strip() or 'not root'}")
    yield mnt
    subprocess.run(["umount", "-l", str(mnt)], check=False)


def _outputs(folder) -> dict[str, bytes]:
    return {name: (folder / name).read_bytes() for name in OUTPUTS}


def _fill(disk, leave: int) -> None:
    """Fill ``disk`` so that ``leave`` bytes stay free."""
    import shutil

    with (disk / "filler").open("wb") as f:
        f.write(bytes(max(shutil.disk_usage(disk).free - leave, 0)))


@pytest.mark.parametrize("fails", ["rrd", "positions"])
def test_a_full_disk_replaces_no_output(short_bag, small_disk, fails):
    """The disk fills while the .rrd is written, or after it while the positions table is:
    exit 1, one line saying the disk is full, and every earlier output byte-identical."""
    first = subprocess.run(_cmd(short_bag, small_disk / "run.rrd"), capture_output=True, text=True)
    assert first.returncode == 0, first.stderr
    before = _outputs(small_disk)
    rrd, table = len(before["run.rrd"]), len(before["run.positions.csv"])
    _fill(small_disk, rrd // 2 if fails == "rrd" else rrd + table // 2 + 64_000)
    again = subprocess.run(_cmd(short_bag, small_disk / "run.rrd"), capture_output=True, text=True)
    assert again.returncode == 1
    error = [line for line in again.stderr.splitlines() if line.startswith("harstream run:")]
    target = "run.rrd.partial" if fails == "rrd" else "run.positions.csv"
    assert len(error) == 1 and f"error: cannot write {small_disk / target}" in error[0], error
    assert "(the disk is full); no output was replaced" in error[0]
    assert "Traceback" not in again.stderr
    assert _outputs(small_disk) == before
    left = sorted(p.name for p in small_disk.iterdir())
    assert left == sorted([*OUTPUTS, "filler", "run.rrd.partial"])  # no .tmp left behind


def test_a_file_size_limit_is_an_error_not_a_short_rrd(short_bag, tmp_path):
    """Where no disk can be filled: a write refused by RLIMIT_FSIZE is the same error."""
    import resource

    first = subprocess.run(_cmd(short_bag, tmp_path / "run.rrd"), capture_output=True, text=True)
    assert first.returncode == 0, first.stderr
    before = _outputs(tmp_path)

    def limit() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (300_000, 300_000))

    again = subprocess.run(
        _cmd(short_bag, tmp_path / "run.rrd"), capture_output=True, text=True, preexec_fn=limit
    )
    assert again.returncode == 1 and "no output was replaced" in again.stderr
    assert _outputs(tmp_path) == before
