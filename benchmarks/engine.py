"""End-to-end ``harstream run`` throughput and memory (issues 5 and 9), for ``benchmarks/run.py``.

Throughput of the default run (the presence method), best of 3 in this process, against
baselines on the same file:
  * the thesis method at sigma 0.5 (issue 9: the default must be no slower);
  * read-only: plain rosbags (AnyReader + deserialize) of the topics the run reads, and of
    every topic of the bag;
  * detector-only: the detector over frames/scans already decoded in memory.
Memory: peak resident memory of a child process running a full simulated recording of 10 and
of 60 minutes (all sources, the .rrd written), to show it does not grow with the recording.
(The recordings are simulated in child processes too: ru_maxrss of a forked child counts the
parent's pages it started with.)
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
import warnings
from pathlib import Path
from typing import Any

SIGMA = 0.5


def _best(fn: Any, n: int = 3) -> float:
    best = 1e9
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def _rosbags_read(path: Path, topics: set[str] | None) -> float:
    from rosbags.highlevel import AnyReader

    from harstream.sources.types import base_store

    def go() -> None:
        with AnyReader([path], default_typestore=base_store(path.suffix == ".bag")) as r:
            conns = [c for c in r.connections if topics is None or c.topic in topics]
            for c, _, raw in r.messages(connections=conns):
                r.deserialize(raw, c.msgtype)

    return _best(go)


def _engine(
    path: Path, sources: tuple[str, ...], rrd: Path, n: int = 3, method: str = "presence"
) -> tuple[float, Any]:
    """A run with the .rrd written: the defaults (presence), or the thesis at sigma 0.5."""
    from harstream.engine.config import RunConfig
    from harstream.engine.regions import RegionParams
    from harstream.engine.stream import Engine
    from harstream.sinks.rerun_sink import RerunSink

    out: list[Any] = []
    cfg = RunConfig(sources=sources)
    if method == "thesis":
        cfg = RunConfig(method="thesis", regions=RegionParams(sigma=SIGMA), sources=sources)

    def go() -> None:
        sink = RerunSink(rrd)
        try:
            out.append(Engine(cfg, sink).run([path]))
        finally:
            sink.close()

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return _best(go, n), out[-1]


def _both(path: Path, sources: tuple[str, ...], tmp: Path, n: int = 5) -> tuple[float, float, Any]:
    """Best of n of the default run and of the thesis run, taken in turns (the machine is
    shared: turns keep a burst of load from favouring one of them)."""
    best = {"presence": float("inf"), "thesis": float("inf")}
    result = None
    for _ in range(n):
        for method in best:
            t, r = _engine(path, sources, tmp / f"engine-{method}.rrd", 1, method)
            best[method] = min(best[method], t)
            result = r if method == "presence" else result
    return best["presence"], best["thesis"], result


def _legs_only(path: Path) -> float:
    from harstream.perception.leg_model import LegClassifier
    from harstream.perception.legs import MAX_LEG_WIDTH, segment
    from harstream.sources import convert
    from harstream.sources.recording import Recording

    with Recording([path]) as rec:
        topics = {t.topic for t in rec.topics if t.role == "scan"}
        scans = [convert.laser_scan(m.msg) for m in rec.messages(topics)]
    clf = LegClassifier()

    def go() -> None:
        for i in range(0, len(scans), 20):  # the engine's batches: about 2 s of scans
            clf.scores(segment(scans[i : i + 20], max_width=MAX_LEG_WIDTH).features)

    return _best(go)


def _depth_only(path: Path) -> float:
    from harstream.perception.depth import DepthDetector
    from harstream.sources import convert
    from harstream.sources.recording import Recording

    with Recording([path]) as rec:
        info = next(
            m.msg for m in rec.messages({t.topic for t in rec.topics if t.role == "camera_info"})
        )
        depth_topics = {t.topic for t in rec.topics if t.role == "depth"}
        frames = [convert.depth_m(m.msg) for m in rec.messages(depth_topics)]
    det = DepthDetector(convert.camera_info(info).K)
    return _best(lambda: [det.detect_depth(f) for f in frames], 1)


def bench_engine(tmp: Path, shared_laser: Path, with_memory: bool = True) -> None:
    """Print the end-to-end table and, optionally, the memory table."""
    from harstream.sim.recording import simulate_recording

    sim = tmp / "engine-office-300s.bag"
    if not sim.exists():
        simulate_recording(sim, "bag", 300.0, seed=0)
    cases = [
        ("simulated office, 5 min", sim, ("laser",)),
        ("simulated office, 5 min", sim, ("camera",)),
    ]
    indep = tmp / "engine-independent-laser.bag"
    if not indep.exists():  # the office of tests/engine/office_bag.py, written by rosbags
        sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
        from tests.engine.office_bag import write

        write(indep, "bag", sensor="laser")
    cases.append(("independent office, 4 min", indep, ("laser",)))
    world = tmp / "engine-world3-1800s.bag"
    if not world.exists():  # a random floor, 30 minutes, laser and people_msgs
        simulate_recording(world, "bag", 1800.0, 3, layout="random", sensors=("laser", "people"))
    cases += [
        ("random floor 3, 30 min", world, ("laser",)),
        ("random floor 3, 30 min", world, ("positions",)),
    ]
    real = shared_laser / "leg_tracker" / "demo_stationary_simple_environment.bag"
    if real.exists():
        cases.append(("leg_tracker demo bag (real)", real, ("laser",)))
    print()
    print(
        "End to end: harstream run with the defaults (presence, .rrd written) against the "
        "thesis method at sigma 0.5 (best of 5, in turns) and against reading the same bag with "
        "plain rosbags (best of 3)"
    )
    print(
        f"{'recording':<28} {'sources':<9} {'units':>13} {'run s':>6} {'thesis s':>8} "
        f"{'run/thesis':>10} {'read s':>7} {'run/read':>8} {'all-topics read s':>17} "
        f"{'detector-only s':>15}"
    )
    for name, path, sources in cases:
        seconds, thesis, result = _both(path, sources, tmp)
        topics = {t for ts in result.topics.values() for t in ts}
        read = _rosbags_read(path, topics)
        read_all = _rosbags_read(path, None)
        if sources == ("laser",):
            units, det = f"{result.stats.scans:,} scans", f"{_legs_only(path):.2f}"
        elif sources == ("camera",):
            units, det = f"{result.stats.frames:,} frames", f"{_depth_only(path):.2f}"
        else:
            units, det = f"{len(result.regions.obs):,} positions", "-"
        print(
            f"{name:<28} {sources[0]:<9} {units:>13} {seconds:>6.2f} {thesis:>8.2f} "
            f"{seconds / thesis:>9.2f}x {read:>7.3f} {seconds / read:>7.1f}x {read_all:>17.3f} "
            f"{det:>15}"
        )
        sys.stdout.flush()
    if with_memory:
        bench_memory(tmp)


def bench_memory(tmp: Path) -> None:
    """Peak memory of full runs on 10- and 60-minute simulated recordings (child processes)."""
    print()
    print("Memory: full run with the defaults (camera + laser, .rrd written) in a child process")
    print(f"{'recording':<24} {'messages':>9} {'positions':>9} {'run s':>7} {'peak MB':>8}")
    for minutes in (10, 60):
        bag = tmp / f"engine-office-{minutes}min.bag"
        if not bag.exists():  # in a child too: a forked child starts with the parent's pages
            t0 = time.perf_counter()
            subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "harstream",
                    "simulate",
                    str(bag),
                    "--duration",
                    str(minutes * 60),
                    "--seed",
                    "0",
                ],
                check=True,
                stdout=subprocess.DEVNULL,
            )
            sys.stderr.write(f"(simulated {minutes} min in {time.perf_counter() - t0:.0f} s)\n")
        proc = subprocess.Popen(
            [sys.executable, __file__, str(bag), str(tmp / f"mem-{minutes}.rrd")],
            stdout=subprocess.PIPE,
            text=True,
        )
        _, status, usage = os.wait4(proc.pid, 0)
        out = json.loads(proc.stdout.read() if proc.stdout else "{}") if status == 0 else {}
        print(
            f"simulated office {minutes:>2} min {out.get('messages', 0):>9,} "
            f"{out.get('positions', 0):>9,} {out.get('seconds', float('nan')):>7.1f} "
            f"{usage.ru_maxrss / 1024:>8.0f}"
        )
        sys.stdout.flush()


def _child(bag: str, rrd: str) -> None:
    seconds, result = _engine(Path(bag), ("camera", "laser", "positions"), Path(rrd), n=1)
    print(
        json.dumps(
            {
                "seconds": seconds,
                "messages": sum(result.stats.messages.values()),
                "positions": len(result.regions.obs),
            }
        )
    )


if __name__ == "__main__":
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    _child(sys.argv[1], sys.argv[2])
