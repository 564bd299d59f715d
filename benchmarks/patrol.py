"""Long-running monitoring (issue 13): a 24-hour simulated patrol of the office (people_msgs
positions, TF, a map), written as 24 one-hour bags one after the other (each hour its own
simulation, seed 100 + hour, starting where the last ended), followed with the defaults by
``harstream watch`` (or read by ``harstream run``, ``--mode run``) in a child process. Per hour
of bag time: the child's resident memory at the end of the hour and the mean wall time of a
re-clustering (the region model's update), and (watch) the snapshots' time and size. The
goal: memory flat after the first hour (at most 10 % growth from hour 2 to the last) and
re-clustering time flat.

    python benchmarks/patrol.py [--hours 24] [--tmp DIR] [--mode watch|run]

The bags are simulated once (two at a time) and kept in DIR (24 h: about 240 MB).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

NS = 1_000_000_000


def _rss_mb() -> float:
    with open("/proc/self/statm") as f:
        pages = int(f.read().split()[1])
    import os

    return pages * os.sysconf("SC_PAGE_SIZE") / 1e6


def simulate_hour(hour: int, out: Path) -> None:
    """Hour ``hour`` of the patrol: an hour of its own, starting where the last one ended."""
    from harstream.sim.recording import START_NS, simulate_recording

    tmp = out.with_name(out.name + ".tmp")
    simulate_recording(
        tmp, "bag", 3600.0, 100 + hour, sensors=("people",), start_ns=START_NS + hour * 3600 * NS
    )
    tmp.rename(out)


def child(mode: str, out: Path, bags: list[Path]) -> None:
    """Run the patrol (``harstream watch`` of the bags, or ``harstream run`` of them all);
    print one JSON line per re-clustering: bag hour, update ms, RSS MB."""
    import contextlib
    import io
    import shutil

    from harstream.cli import main
    from harstream.presence.model import PresenceModel

    update = PresenceModel.update
    start: list[int] = []
    real = sys.stdout  # the command's own report goes elsewhere

    def timed(self, t_ns: int, final: bool = False):  # type: ignore[no-untyped-def]
        t0 = time.perf_counter()
        result = update(self, t_ns, final)
        ms = (time.perf_counter() - t0) * 1e3
        if not start:
            start.append(t_ns)
        hour = (t_ns - start[0]) / (3600 * NS)
        print(json.dumps({"hour": hour, "ms": ms, "rss": _rss_mb()}), file=real, flush=True)
        return result

    PresenceModel.update = timed  # type: ignore[method-assign]
    from harstream.sinks import watch_state

    checkpoint = watch_state.WatchState.checkpoint

    def snapshot(self, engine, at_end=False):  # type: ignore[no-untyped-def]
        before = self._last
        t0 = time.perf_counter()
        checkpoint(self, engine, at_end)
        if self._last != before:  # a snapshot was written
            ms = (time.perf_counter() - t0) * 1e3
            size = self.snapshot_path.stat().st_size
            print(json.dumps({"snapshot_ms": ms, "bytes": size}), file=real, flush=True)

    watch_state.WatchState.checkpoint = snapshot  # type: ignore[method-assign]
    shutil.rmtree(out, ignore_errors=True)
    if mode == "watch":
        args = ["watch", *map(str, bags), "--state", str(out), "--idle-exit", "0", "--quiet"]
    else:
        args = ["run", *map(str, bags), "--out", str(out / "patrol.rrd"), "--quiet"]
    text = io.StringIO()
    with contextlib.redirect_stdout(text):
        code = main(args)
    summary = json.loads(next(out.glob("*summary.json")).read_text())
    print(json.dumps({"done": code == 0, "positions": summary["positions"]}), flush=True)


def bench_patrol(tmp: Path, hours: int = 24, mode: str = "watch") -> None:
    """Print the per-hour curve and the two ratios."""
    tmp.mkdir(parents=True, exist_ok=True)
    print()
    print(
        f"Monitoring: a {hours}-hour simulated patrol (people positions, TF, map), defaults, "
        f"harstream {mode} of the {hours} bags"
    )
    bags = [tmp / f"patrol-{h:02d}.bag" for h in range(hours)]
    todo = [h for h, b in enumerate(bags) if not b.exists()]
    if todo:
        t0 = time.perf_counter()
        running: list[subprocess.Popen[bytes]] = []
        for h in todo:
            if len(running) == 2:
                running.pop(0).wait()
            running.append(
                subprocess.Popen([sys.executable, __file__, "--hour", str(h), str(bags[h])])
            )
        for r in running:
            r.wait()
        print(f"  (simulated {len(todo)} hours in {time.perf_counter() - t0:.0f} s)")
    t0 = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, __file__, "--child", mode, str(tmp / f"out-{mode}"), *map(str, bags)],
        capture_output=True,
        text=True,
        check=False,
    )
    rows = [json.loads(line) for line in proc.stdout.splitlines() if line.startswith("{")]
    updates = [r for r in rows if "hour" in r]
    snaps = [r for r in rows if "snapshot_ms" in r]
    if proc.returncode != 0 or not updates:
        print(f"  failed: {proc.stderr.strip().splitlines()[-1:]}")
        return
    by_hour: dict[int, list[dict[str, float]]] = {}
    for r in updates:
        by_hour.setdefault(min(int(r["hour"]), hours - 1), []).append(r)
    print(f"  run: {time.perf_counter() - t0:.0f} s, {rows[-1].get('positions', 0):,} positions")
    print(f"  {'hour':>4} {'RSS MB':>8} {'update ms':>10} {'updates':>8}")
    rss, ms = {}, {}
    for h, rs in sorted(by_hour.items()):
        rss[h] = rs[-1]["rss"]
        ms[h] = sum(r["ms"] for r in rs) / len(rs)
        print(f"  {h + 1:>4} {rss[h]:>8.0f} {ms[h]:>10.1f} {len(rs):>8}")
    if snaps:
        ms_s = sorted(r["snapshot_ms"] for r in snaps)
        print(
            f"  snapshots: {len(snaps)}, {ms_s[len(ms_s) // 2]:.0f} ms median, "
            f"{ms_s[-1]:.0f} ms at most; {snaps[0]['bytes'] / 1e6:.1f} MB first, "
            f"{snaps[-1]['bytes'] / 1e6:.1f} MB last"
        )
    last = max(rss)
    if last >= 1 and 1 in rss:
        growth = rss[last] / rss[1] - 1
        verdict = "meets" if growth <= 0.10 else "misses"
        print(
            f"  memory from hour 2 to {last + 1}: {growth:+.1%} ({verdict} the 10 % goal); "
            f"update time hour {last + 1} / hour 2: {ms[last] / ms[1]:.2f}x"
        )


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--hours", type=int, default=24)
    p.add_argument("--tmp", type=Path, default=Path("/tmp/harstream-bench-patrol"))
    p.add_argument(
        "--mode",
        choices=("watch", "run"),
        default="watch",
        help="harstream watch of the bags (monitoring, the default) or harstream run of them",
    )
    p.add_argument("--child", nargs="+", help=argparse.SUPPRESS)
    p.add_argument("--hour", nargs=2, help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.child:
        child(args.child[0], Path(args.child[1]), [Path(b) for b in args.child[2:]])
        return
    if args.hour:
        simulate_hour(int(args.hour[0]), Path(args.hour[1]))
        return
    bench_patrol(args.tmp, args.hours, args.mode)


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    main()
