"""Where a user waits (issue 14): start-up, ``harstream regions`` on a real day, and
``harstream batch`` on one worker against two.

* Start-up: ``harstream --help`` and ``harstream info`` of a small bag, best of 5 wall times
  of the whole command, against the bare interpreter (``python -c pass``) in the same run.
* Regions: the Edinburgh Forum day (111,230 positions), defaults (presence), in a child
  process: reading, computing and writing ``--points-out`` timed apart, the imports not.
* Laser pipeline: ``harstream run`` of simulated laser-only offices (10 and 20 minutes at 10
  scans/s: TF, odometry, a map; the ``.rrd`` written), the whole command, best of 3, against
  the whole command of plain rosbags reading and deserialising every message of the same bag.
* Batch: 4 simulated office recordings (laser + camera, 3 min each) by ``harstream batch``
  with ``--workers 1`` and ``--workers 2`` (the whole command: the local cluster's start
  included); the HARs must be the same.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "data"
PY = sys.executable

REGIONS_CHILD = """
import json, sys, time
from harstream.cli import build_parser
from harstream.cli import regions as R
from harstream.cli.common import config_of, load_inputs
from harstream.presence.batch import find_presence
from harstream.sinks.geojson import write_hars
day, out = sys.argv[1], sys.argv[2]
argv = ["regions", day, "--points-out", out]
args = build_parser(argv).parse_args(argv)
a = time.perf_counter()
obs, track, occupancy = load_inputs(args)
b = time.perf_counter()
result = find_presence(obs, config_of(args).presence, occupancy, track)
c = time.perf_counter()
R.write_points(out, result)
d = time.perf_counter()
print(json.dumps({"read": b - a, "compute": c - b, "write": d - c, "hars": len(result.hars)}))
"""


ROSBAGS_CHILD = """
import sys
from pathlib import Path
from rosbags.highlevel import AnyReader
from harstream.sources.types import base_store
with AnyReader([Path(sys.argv[1])], default_typestore=base_store(True)) as r:
    for c, _, raw in r.messages():
        r.deserialize(raw, c.msgtype)
"""


def _best(argv: list[str], n: int = 5) -> float:
    best = float("inf")
    for _ in range(n):
        t = time.perf_counter()
        subprocess.run(argv, check=True, capture_output=True)
        best = min(best, time.perf_counter() - t)
    return best


def bench_startup(tmp: Path) -> None:
    from harstream.sim.recording import simulate_recording

    bag = tmp / "startup.bag"
    if not bag.exists():  # kept between runs, as the other benchmarks' recordings
        simulate_recording(bag, "bag", 10.0, 0)
    base = _best([PY, "-c", "pass"])
    print()
    print("Start-up: whole command, best of 5 (ratio: against `python -c pass`; goal 0.3 s)")
    print(f"  {'python -c pass':<28} {base:6.3f} s")
    for name, argv in (
        ("harstream --help", [PY, "-m", "harstream", "--help"]),
        ("harstream info (10 s bag)", [PY, "-m", "harstream", "info", str(bag)]),
    ):
        s = _best(argv)
        print(f"  {name:<28} {s:6.3f} s  {s / base:5.1f}x")


def bench_regions(tmp: Path) -> None:
    day = SHARED / "positions" / "edinburgh_forum" / "tracks.01Jul.txt"
    print()
    if not day.exists():
        print("Regions: skipped (needs ../shared/data/positions/edinburgh_forum)")
        return
    runs = []
    for _ in range(3):
        proc = subprocess.run(
            [PY, "-c", REGIONS_CHILD, str(day), str(tmp / "points.csv")],
            check=True, capture_output=True, text=True,
        )  # fmt: skip
        runs.append(json.loads(proc.stdout.splitlines()[-1]))
    best = min(runs, key=lambda r: r["read"] + r["compute"] + r["write"])
    total = best["read"] + best["compute"] + best["write"]
    print("Regions: the Edinburgh day (111,230 positions), defaults, best of 3 (goal 1 s)")
    print(
        f"  read {best['read']:.2f} s  compute {best['compute']:.2f} s  write --points-out "
        f"{best['write']:.2f} s  = {total:.2f} s ({total / 1.0:.2f}x the goal; "
        f"{best['hars']} HARs)"
    )


def bench_laser(tmp: Path) -> None:
    print()
    print(
        "Laser pipeline: harstream run, defaults, .rrd written, whole command, best of 3 "
        "(ratio: against plain rosbags reading + deserialising every message of the bag, "
        "whole command; goals 2,500 scans/s and 5x)"
    )
    for minutes in (10, 20):
        bag = tmp / f"laser-{minutes}min.bag"
        if not bag.exists():
            subprocess.run(
                [PY, "-m", "harstream", "simulate", str(bag), "--duration", str(60 * minutes),
                 "--seed", "7", "--sensors", "laser"],
                check=True, capture_output=True,
            )  # fmt: skip
        rrd = tmp / f"laser-{minutes}min.rrd"
        run = _best([PY, "-m", "harstream", "run", str(bag), "--out", str(rrd), "--quiet"], 3)
        read = _best([PY, "-c", ROSBAGS_CHILD, str(bag)], 3)
        scans = json.loads(rrd.with_suffix(".summary.json").read_text())["scans"]
        print(
            f"  {minutes} min, {scans:,} scans: run {run:5.2f} s ({scans / run:,.0f} scans/s), "
            f"rosbags {read:5.2f} s ({scans / read:,.0f} scans/s): {run / read:.1f}x"
        )


def bench_batch(tmp: Path) -> None:
    from harstream.sim.recording import simulate_recording

    print()
    try:
        import distributed  # noqa: F401
    except ImportError:
        print("Batch: skipped (needs the dask extra)")
        return
    bags = [tmp / f"robot{s}.bag" for s in range(4)]
    for s, bag in enumerate(bags):
        if not bag.exists():
            simulate_recording(bag, "bag", 180.0, 10 + s)
    walls, hars = {}, {}
    for n in (1, 2):
        out = tmp / f"batch-{n}"
        t = time.perf_counter()
        subprocess.run(
            [PY, "-m", "harstream", "batch", *map(str, bags), "--workers", str(n), "--out-dir",
             str(out),
             "--quiet"],
            check=True, capture_output=True,
        )  # fmt: skip
        walls[n] = time.perf_counter() - t
        hars[n] = json.loads((out / "summary.json").read_text())["hars"]
    same = "same HARs" if hars[1] == hars[2] else "HARS DIFFER"
    print("Batch: 4 office recordings (3 min, laser + camera), whole command (goal 0.65x)")
    print(f"  1 worker  {walls[1]:6.1f} s")
    print(f"  2 workers {walls[2]:6.1f} s  {walls[2] / walls[1]:.2f}x  ({same}: {len(hars[1])})")


def bench_fleet(tmp: Path) -> None:
    tmp.mkdir(parents=True, exist_ok=True)
    bench_startup(tmp)
    bench_regions(tmp)
    bench_laser(tmp)
    bench_batch(tmp)


if __name__ == "__main__":
    bench_fleet(Path("/tmp/harstream-bench-fleet"))
