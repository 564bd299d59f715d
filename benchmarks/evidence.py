"""Evidence benchmark (issue 12): pictures of a 5-minute recording from the headless viewer.

The simulated office (300 s, seed 1, the demo's) is run once with the defaults; then, in this
process, timed: the viewer alone (start, open, load; the baseline), ``harstream snapshot`` at
three moments (goal: at most 30 s on this machine's software renderer) and ``harstream report``
(the plan, five moments and the HTML). Ratios are against the viewer alone.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

GOAL_S = 30.0


def _viewer_only(rrd: Path) -> float:
    import rerun.experimental as rx

    from harstream.sinks.snapshot import LOAD_TIMEOUT_S, _free_port, _viewer_executable

    os.environ.setdefault("XDG_RUNTIME_DIR", "/tmp")
    os.environ.setdefault("RUST_LOG", "error")
    t0 = time.perf_counter()
    exe = _viewer_executable()
    viewer = rx.ViewerClient.spawn(headless=True, port=_free_port(), executable_path=exe)
    try:
        viewer.open(str(rrd.resolve()))
        time.sleep(1.0)
        deadline = time.monotonic() + LOAD_TIMEOUT_S
        while viewer.get_state().loading and time.monotonic() < deadline:
            time.sleep(0.3)
        return time.perf_counter() - t0
    finally:
        viewer.quit()


def _timed(cmd: list[str]) -> tuple[float, str]:
    t0 = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600, check=False)
    spent = time.perf_counter() - t0
    if done.returncode != 0:
        return spent, done.stderr.strip().splitlines()[-1] if done.stderr.strip() else "failed"
    return spent, ""


def bench_evidence(tmp: Path) -> None:
    """Print the figures (a line saying why, where no viewer starts)."""
    from harstream.sim.recording import simulate_recording

    tmp.mkdir(parents=True, exist_ok=True)
    print()
    print("Evidence: a 5-minute recording's pictures from the headless viewer (wall seconds)")
    bag = tmp / "office.bag"
    if not bag.exists():
        simulate_recording(bag, "bag", 300.0, 1)
    rrd = tmp / "office.rrd"
    exe = [sys.executable, "-m", "harstream"]
    run_s, err = _timed([*exe, "run", str(bag), "--out", str(rrd), "--quiet"])
    if err:
        print(f"  harstream run failed: {err}")
        return
    try:
        base = _viewer_only(rrd)
    except (RuntimeError, OSError, TimeoutError) as e:
        print(f"  skipped: no headless viewer here ({e})")
        return
    shots = tmp / "shots"
    moments = ["0:40", "1:44", "end"]
    snap_s, err = _timed([*exe, "snapshot", str(rrd), "--at", *moments, "--out", str(shots)])
    if err:
        print(f"  harstream snapshot failed: {err}")
        return
    report_s, err = _timed([*exe, "report", str(rrd), "--out", str(tmp / "office.report.html")])
    print(f"  {'run (for the .rrd, not timed against)':<44} {run_s:7.1f} s")
    print(f"  {'viewer alone: start, open, load (baseline)':<44} {base:7.1f} s  1.0x")
    verdict = "meets" if snap_s <= GOAL_S else "misses"
    print(
        f"  {'snapshot at 0:40, 1:44, end':<44} {snap_s:7.1f} s  {snap_s / base:.1f}x  "
        f"({verdict} the {GOAL_S:.0f} s goal)"
    )
    note = f"  ({err})" if err else ""
    what = "report (plan, 5 snapshots, HTML)"
    print(f"  {what:<44} {report_s:7.1f} s  {report_s / base:.1f}x{note}")
