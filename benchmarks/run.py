"""harstream benchmarks: ``make bench``.

Data handling (issue 2): harstream's grid density + grid DBSCAN against
  * exact:   Algorithm 1 computed exactly (O(n^2)) + scikit-learn DBSCAN,
  * kdtree:  a k-d tree density (scipy cKDTree, every neighbour within 6 sigma, exact kernel)
             + scikit-learn DBSCAN -- the usual "fast" implementation,
on synthetic office positions (1e4, 1e5, 1e6) and real trajectories (ETH/UCY students001, 22k;
the Edinburgh Forum day, 111k). sigma 0.5, theta 0.4, eps 1.4, min_pts 3.

Every case runs in a fresh child process: wall time of the computation (data already loaded)
and the child's peak resident memory. Ratios are against harstream in the same run. Each
result is checked against harstream's (same kept set and cluster labels).

    python benchmarks/run.py [--full] [--timeout S]

``--full`` also runs the baselines where they take minutes (kdtree on Edinburgh, exact at 1e5)
and the 24-hour patrol (benchmarks/patrol.py); ``--only SECTION`` runs one section (a month of
patrols' series: ``--only month``, benchmarks/month.py).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from harstream.perception.leg_model import LegClassifier

sys.path.insert(0, str(Path(__file__).resolve().parent))
from engine import bench_engine
from evidence import bench_evidence
from fleet import bench_fleet
from month import bench_month
from patrol import bench_patrol

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "data" / "positions"
SIGMA, THETA, EPS, MIN_PTS = 0.5, 0.4, 1.4, 3


def office(n: int, seed: int = 0) -> np.ndarray:
    """Desks and a kitchen in a 40 m x 30 m floor (80 %), the rest anywhere on it."""
    rng = np.random.default_rng(seed)
    centres = rng.uniform((2, 2), (38, 28), (12, 2))
    k = int(0.8 * n)
    spots = centres[rng.integers(0, len(centres), k)] + rng.normal(0, 0.35, (k, 2))
    return np.concatenate([spots, rng.uniform((0, 0), (40, 30), (n - k, 2))])


def load(dataset: str) -> np.ndarray:
    """Positions (N, 2) of a dataset name."""
    if dataset.startswith("office-"):
        return office(int(float(dataset.split("-")[1])))
    from harstream.sources.positions import read_positions

    path = {
        "students001": SHARED / "eth_ucy" / "students001.txt",
        "edinburgh": SHARED / "edinburgh_forum" / "tracks.01Jul.txt",
    }[dataset]
    return read_positions(path)[0].xy


def compute(method: str, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(density, labels over all points; -1 = not kept or noise) by one method.

    ``dbscan-*`` cluster every point (no density filter): clustering alone.
    """
    from sklearn.cluster import DBSCAN

    from harstream.clustering.dbscan import dbscan

    if method == "harstream":
        from harstream.engine.regions import RegionParams, find_regions
        from harstream.observation import Observations

        obs = Observations.create(np.zeros(len(xy), np.int64), xy)
        params = RegionParams(sigma=SIGMA, theta=THETA, eps=EPS, min_pts=MIN_PTS, max_range=None)
        res = find_regions(obs, params)
        return res.density, res.cluster
    if method == "dbscan-ours":
        return np.zeros(len(xy)), dbscan(xy, EPS, MIN_PTS).labels
    if method == "dbscan-sklearn":
        return np.zeros(len(xy)), DBSCAN(eps=EPS, min_samples=MIN_PTS).fit(xy).labels_
    if method == "exact":
        from harstream.density.exact import exact_density

        dens = exact_density(xy, SIGMA)
    elif method == "kdtree":
        from scipy.spatial import cKDTree

        tree = cKDTree(xy)
        dens = np.empty(len(xy))
        for s in range(0, len(xy), 2048):
            for k, nb in enumerate(tree.query_ball_point(xy[s : s + 2048], 6 * SIGMA)):
                d2 = ((xy[nb] - xy[s + k]) ** 2).sum(axis=1)
                dens[s + k] = np.exp(-d2 / (2 * SIGMA**2)).sum() - 1.0
    else:
        raise ValueError(method)
    keep = dens > THETA * dens.max()
    labels = np.full(len(xy), -1)
    labels[keep] = DBSCAN(eps=EPS, min_samples=MIN_PTS).fit(xy[keep]).labels_
    return dens, labels


def child(method: str, dataset: str, out: str) -> None:
    """Run one case and write timing + result (imports and loading are not timed)."""
    import scipy.spatial  # noqa: F401
    import sklearn.cluster  # noqa: F401

    import harstream.density.exact
    import harstream.engine.regions  # noqa: F401

    xy = load(dataset)
    t0 = time.perf_counter()
    dens, labels = compute(method, xy)
    seconds = time.perf_counter() - t0
    np.savez(out, density=dens, labels=labels)
    print(json.dumps({"seconds": seconds}))


def run_case(method: str, dataset: str, timeout: float, tmp: Path) -> dict[str, object]:
    """A case in a child process: seconds, peak MB, result file (or a timeout)."""
    out = tmp / f"{method}-{dataset}.npz"
    proc = subprocess.Popen(
        [sys.executable, __file__, "--child", method, dataset, str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    start = time.monotonic()
    while True:
        pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
        if pid:
            break
        if time.monotonic() - start > timeout:
            proc.kill()
            os.wait4(proc.pid, 0)
            return {"status": f"> {timeout:.0f} s"}
        time.sleep(0.05)
    stdout = proc.stdout.read() if proc.stdout else ""
    if status != 0:
        err = (proc.stderr.read() if proc.stderr else "").strip().splitlines()
        return {"status": "failed: " + (err[-1] if err else f"status {status}")}
    return {
        "status": "ok",
        "seconds": json.loads(stdout)["seconds"],
        "peak_mb": usage.ru_maxrss / 1024,
        "file": out,
    }


def same(a: Path, b: Path) -> str:
    """Do two results agree (densities within 1e-4 of the peak, same kept set and labels)?"""
    ra, rb = np.load(a), np.load(b)
    da, db = ra["density"], rb["density"]
    err = float(np.nanmax(np.abs(da - db)) / np.nanmax(db)) if np.nanmax(db) > 0 else 0.0
    ok_l = np.array_equal(ra["labels"], rb["labels"])
    if err <= 1e-4 and ok_l:
        return f"same (density error {err:.1e} of peak)" if np.nanmax(db) > 0 else "same"
    return f"DIFFERS (density error {err:.1e} of peak, labels equal: {ok_l})"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--full", action="store_true", help="also the multi-minute baselines")
    parser.add_argument("--timeout", type=float, default=600.0, help="per case (default 600 s)")
    parser.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    parser.add_argument(
        "--only",
        choices=(
            "data",
            "recordings",
            "perception",
            "engine",
            "evidence",
            "patrol",
            "fleet",
            "month",
        ),
        help="run one section",
    )
    parser.add_argument("--no-memory", action="store_true", help="engine: skip the 60-min run")
    args = parser.parse_args()
    if args.child:
        child(*args.child)
        return
    if args.only == "recordings":
        tmp = Path(os.environ.get("TMPDIR", "/tmp")) / f"harstream-bench-{os.getpid()}"
        tmp.mkdir(parents=True, exist_ok=True)
        bench_recordings(tmp)
        return
    if args.only == "perception":
        bench_perception()
        return
    if args.only == "engine":
        tmp = Path(os.environ.get("TMPDIR", "/tmp")) / "harstream-bench-engine"
        tmp.mkdir(parents=True, exist_ok=True)
        bench_engine(tmp, SHARED.parent / "laser", with_memory=not args.no_memory)
        return
    if args.only == "patrol":
        bench_patrol(Path(os.environ.get("TMPDIR", "/tmp")) / "harstream-bench-patrol")
        return
    if args.only == "fleet":
        bench_fleet(Path(os.environ.get("TMPDIR", "/tmp")) / "harstream-bench-fleet")
        return
    if args.only == "month":
        bench_month(Path(os.environ.get("TMPDIR", "/tmp")) / "harstream-bench-month")
        return
    if args.only == "evidence":
        bench_evidence(Path(os.environ.get("TMPDIR", "/tmp")) / "harstream-bench-evidence")
        return
    plan = [  # (dataset, reference method, baselines)
        ("office-1e4", "harstream", ["exact", "kdtree"]),
        ("office-1e5", "harstream", ["kdtree"] + (["exact"] if args.full else [])),
        ("office-1e6", "harstream", []),
        ("students001", "harstream", ["exact", "kdtree"]),
        ("edinburgh", "harstream", ["kdtree"] if args.full else []),
        ("office-1e4", "dbscan-ours", ["dbscan-sklearn"]),
        ("office-1e5", "dbscan-ours", ["dbscan-sklearn"]),
        ("office-1e6", "dbscan-ours", []),
    ]
    tmp = Path(os.environ.get("TMPDIR", "/tmp")) / f"harstream-bench-{os.getpid()}"
    tmp.mkdir(parents=True, exist_ok=True)
    print("Data handling: density filter + DBSCAN, sigma 0.5, theta 0.4, eps 1.4, min_pts 3")
    print("(dbscan-*: clustering alone, every point, no filter; ratio = time / first row's)")
    print(f"{'dataset':<12} {'method':<14} {'seconds':>9} {'peak MB':>8} {'ratio':>11}  result")
    for dataset, reference, baselines in plan:
        if dataset in ("students001", "edinburgh") and not SHARED.exists():
            print(f"{dataset:<12} skipped: ../shared/data is absent")
            continue
        ours = run_case(reference, dataset, args.timeout, tmp)
        rows = [(reference, ours)] + [
            (m, run_case(m, dataset, args.timeout, tmp)) for m in baselines
        ]
        for method, r in rows:
            if r["status"] != "ok":
                print(f"{dataset:<12} {method:<14} {r['status']:>9}")
                continue
            ratio = f"{r['seconds'] / ours['seconds']:>10.1f}x" if ours["status"] == "ok" else ""
            check = "" if method == reference else same(ours["file"], r["file"])
            print(
                f"{dataset:<12} {method:<14} {r['seconds']:>9.3f} {r['peak_mb']:>8.0f} "
                f"{ratio:>11}  {check}"
            )
        sys.stdout.flush()
    bench_sigma()
    if args.only is None:
        bench_recordings(tmp)
        bench_perception()
        bench_engine(tmp, SHARED.parent / "laser", with_memory=not args.no_memory)
        bench_evidence(tmp / "evidence")
        bench_fleet(tmp / "fleet")
        bench_month(tmp / "month")
        if args.full:  # about 30 minutes: a 24-hour patrol simulated and run
            bench_patrol(tmp / "patrol")


def bench_sigma() -> None:
    """The sigma that sigma=auto (LSCV) picks on every real position set and the demo's."""
    import warnings

    from harstream.density.bandwidth import lscv_sigma
    from harstream.sim.positions import simulate_positions
    from harstream.sources.positions import read_positions

    print()
    print("sigma=auto (LSCV): metres; * = minimum on the lowest candidate (a warning)")
    files = [
        *sorted((SHARED / "eth_ucy").glob("*.txt")),
        SHARED / "edinburgh_forum" / "tracks.01Jul.txt",
    ]
    sets = [
        (f.stem, read_positions(f)[0].xy) for f in files if f.name != "SOURCE.txt" and f.exists()
    ]
    sets.append(("demo (simulated, 1 h)", simulate_positions(3600.0, 0).obs.xy))
    for name, xy in sets:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            sigma = lscv_sigma(xy)
        print(f"  {name:<24} {len(xy):>7,}  {sigma:.4f}{' *' if caught else ''}")


def bench_recordings(tmp: Path) -> None:
    """Read + decode throughput of harstream's Recording against plain rosbags (AnyReader +
    deserialize) on the same files, best of 5 in this process; then simulator speed."""
    from harstream.sim.recording import simulate_recording
    from harstream.sources.types import base_store

    print()
    print("Recordings: read + decode of every LaserScan, messages per second (best of 5)")
    print(f"{'file':<34} {'scans':>7} {'rosbags/s':>10} {'harstream/s':>12} {'ratio':>6}")
    files = []
    for fmt in ("bag", "mcap"):
        out = tmp / f"scans-{fmt}"
        files.append(
            (
                f"20k scans, ROS1 {fmt}" if fmt == "bag" else "20k scans, ROS2 mcap",
                _scan_recording(out, fmt, 20_000, base_store(fmt == "bag")),
            )
        )
    real = SHARED.parent / "laser" / "leg_tracker" / "demo_stationary_simple_environment.bag"
    if real.exists():
        files.append(("leg_tracker demo bag (real, ROS1)", real))
    for name, path in files:
        n, best = _read_rates(path)
        print(
            f"{name:<34} {n:>7} {n / best['rosbags']:>10,.0f} {n / best['harstream']:>12,.0f} "
            f"{best['rosbags'] / best['harstream']:>6.2f}"
        )
    print()
    print("Simulator: simulated seconds per wall-clock second")
    for fmt in ("bag", "mcap"):
        t0 = time.perf_counter()
        sim = simulate_recording(tmp / f"sim-{fmt}.{fmt}", fmt, duration_s=120.0, seed=0)
        wall = time.perf_counter() - t0
        print(
            f"  {fmt:<5} 120 s simulated in {wall:.1f} s ({120 / wall:.1f}x real time, "
            f"{sum(sim.counts.values()):,} messages)"
        )


def bench_perception() -> None:
    """Detector speed per backend, the depth detector's precision/recall on simulated frames,
    and leg segmentation + classification throughput."""
    import cv2

    from harstream.evaluation.boxes import match
    from harstream.evaluation.metrics import Confusion
    from harstream.perception.depth import DepthDetector
    from harstream.perception.image import HogDetector, OnnxDetector
    from harstream.sim import sensors as S
    from harstream.sim.office import build_office
    from harstream.sim.world import simulate_world

    print()
    print("Perception: image detectors, frames per second (best of 5, 1 thread + onnxruntime's 2)")
    images = SHARED.parent / "images"
    models = SHARED.parent / "models"
    if images.exists():
        frames = [
            cv2.cvtColor(cv2.imread(str(images / n)), cv2.COLOR_BGR2RGB)
            for n in ("basketball1.png", "coco_val2017_000000009400.jpg", "messi5.jpg")
        ]
        dets = {
            "onnx yolox_nano 416": OnnxDetector(models / "yolox_nano" / "yolox_nano.onnx"),
            "onnx FastestDet 352": OnnxDetector(models / "fastestdet" / "FastestDet.onnx"),
            "hog (OpenCV)": HogDetector(),
        }
        for name, det in dets.items():
            best = min(_timed(lambda d=det: [d.detect(f) for f in frames]) for _ in range(5))
            print(f"  {name:<22} {len(frames) / best:6.1f} fps  (640x480-class photos)")
    # the depth detector on simulated frames, against the truth boxes
    office, cam = build_office(), S.Pinhole()
    # the camera's height from TF (world -> optical frame), as harstream run gives it, and the
    # floor found in the image's lowest rows
    totals = {"TF": Confusion(0, 0, 0, 0), "image": Confusion(0, 0, 0, 0)}
    dets = {"TF": DepthDetector(cam.K, S.CAMERA_OFFSET[2]), "image": DepthDetector(cam.K)}
    spent, n_frames = 0.0, 0
    for seed in (0, 1):
        world = simulate_world(300.0, seed)
        rng = np.random.default_rng(seed)
        xy = np.stack([p.xy for p in world.people], axis=1)
        hd = np.stack([p.heading for p in world.people], axis=1)
        st = np.stack([p.state for p in world.people], axis=1)
        ids = np.array([p.id for p in world.people])
        shirts = rng.integers(40, 220, (len(ids), 3)).astype(float)
        for k in range(5, len(world.t_ns), 10):
            fr = S.render(
                office, cam, world.robot[k], xy[k], hd[k], st[k], ids, shirts, k * 0.05, rng
            )
            depth = fr.depth_mm.astype(np.float32) / 1000.0
            depth[fr.depth_mm == 0] = np.nan
            # people a head-and-shoulders detector can be asked for: >= 400 visible pixels,
            # >= 20 px wide, not cut by the image border; the others are neither missed nor false
            fair = [
                b
                for b, px in fr.boxes.values()
                if px >= 400 and b[2] - b[0] >= 20 and b[1] > 0 and b[0] > 0 and b[2] < cam.width
            ]
            other = [b for b, px in fr.boxes.values() if list(b) not in [list(f) for f in fair]]
            n_frames += 1
            for name, det in dets.items():
                t0 = time.perf_counter()
                boxes = det.detect_depth(depth)
                if name == "TF":
                    spent += time.perf_counter() - t0
                c = match(
                    boxes,
                    np.array(fair, float).reshape(-1, 4),
                    np.array(other, float).reshape(-1, 4),
                )
                t = totals[name]
                totals[name] = Confusion(t.tp + c.tp, t.fp + c.fp, 0, t.fn + c.fn)
    print(f"  {'depth (weight-free)':<22} {n_frames / spent:6.1f} fps  (320x240 simulated depth)")
    for name, total in totals.items():
        print(
            f"Depth detector on {n_frames} simulated frames (2 x 300 s), camera height from "
            f"{name}, IoU >= 0.5: TP {total.tp} FP {total.fp} FN {total.fn}, "
            f"precision {total.precision:.3f}, recall {total.recall:.3f}"
        )
    _bench_legs()


def _timed(fn: object) -> float:
    t0 = time.perf_counter()
    fn()  # type: ignore[operator]
    return time.perf_counter() - t0


def _bench_legs() -> None:
    """Segments + 18 features + the shipped AdaBoost (ONNX) over a batch of real scans; and
    ``harstream legs`` end to end (legs, pairs, the people tracker, its JSON entries) over a
    7,590-scan real recording, against the classifier alone."""
    from dataclasses import replace

    from harstream.perception import leg_model as L
    from harstream.perception.legs import MAX_LEG_WIDTH, segment
    from harstream.tracking.laser import people_per_scan

    bag = SHARED.parent / "laser" / "leg_tracker" / "positive_1_extracted.bag"
    if not bag.exists():
        return
    pos = L.read_labelled(bag)
    clf = L.LegClassifier()  # the shipped model: AdaBoost, 200 depth-3 trees, 18 features
    scans = pos.scans * 20
    best_seg = min(_timed(lambda: segment(scans, max_width=MAX_LEG_WIDTH)) for _ in range(3))
    feats = segment(scans, max_width=MAX_LEG_WIDTH).features
    best_clf = min(_timed(lambda: clf.scores(feats)) for _ in range(3))
    print(
        f"Legs: {len(scans)} real 768-beam scans in one batch (onnxruntime 2 threads): "
        f"segments + 18 features "
        f"{len(scans) / best_seg:,.0f} scans/s, + the shipped AdaBoost (one ONNX tree ensemble) "
        f"{len(scans) / (best_seg + best_clf):,.0f} scans/s"
    )
    demo = bag.parent / "demo_stationary_simple_environment.bag"
    if not demo.exists():
        return
    one = L.read_labelled(demo, negative=True).scans  # 1,265 scans, people walking past
    span = one[-1].t_ns - one[0].t_ns + 100_000_000
    long = [replace(s, t_ns=s.t_ns + k * span) for k in range(6) for s in one]
    base = min(
        _timed(lambda: clf.scores(segment(long, max_width=MAX_LEG_WIDTH).features))
        for _ in range(3)
    )
    full = min(_timed(lambda: people_per_scan(long, clf.scores, L.THRESHOLD)) for _ in range(3))
    print(
        f"harstream legs (tracker included, start-up and reading excluded) on {len(long):,} "
        f"real scans: {len(long) / full:,.0f} scans/s; the classifier alone "
        f"{len(long) / base:,.0f} scans/s (ratio {full / base:.2f})"
    )
    _bench_world_legs(clf)


def _bench_world_legs(clf: LegClassifier) -> None:
    """``harstream run``'s laser people: legs (the pair rule included), then the tracker in the
    world frame (weak legs, the clutter map's local occupancy grid), on the Moving Robot
    benchmark's real scans placed by its TF (873 scans, six times over), against the classifier
    alone. Issue 28 asks for 4,000 scans/s or more."""
    import argparse
    from dataclasses import replace

    from harstream.cli.eval_people import _read
    from harstream.perception.legs import MAX_LEG_WIDTH, segment
    from harstream.perception.people import LaserPeople
    from harstream.tracking.laser import people_in_world

    bag = SHARED.parent / "laser" / "leg_tracker_benchmarks" / "general_tracking_moving_1.bag"
    if not bag.exists():
        return
    args = argparse.Namespace(recording=bag, topic=None, truth_topic=None)
    scans, placed, _, _ = _read(args, False)
    span = scans[-1].t_ns - scans[0].t_ns + 100_000_000
    long = [replace(s, t_ns=s.t_ns + k * span) for k in range(6) for s in scans]
    where = placed * 6
    people = LaserPeople()
    people.segments(long[:10])  # the model loaded
    scores = clf.scores
    base = min(
        _timed(lambda: scores(segment(long, max_width=MAX_LEG_WIDTH).features)) for _ in range(3)
    )
    full = min(
        _timed(lambda: people_in_world(long, where, people.segments(long))) for _ in range(3)
    )
    print(
        f"harstream run's laser people (legs, pair rule, world-frame tracker with its occupancy "
        f"grid; reading and TF excluded) on {len(long):,} real scans of a moving robot: "
        f"{len(long) / full:,.0f} scans/s (goal 4,000); the classifier alone "
        f"{len(long) / base:,.0f} scans/s (ratio {full / base:.2f})"
    )


def _read_rates(path: Path) -> tuple[int, dict[str, float]]:
    """Scans in a file and the best of 5 seconds to read + decode them, each way."""
    from rosbags.highlevel import AnyReader

    from harstream.sources.recording import Recording

    with AnyReader([path]) as r, Recording([path]) as rec:
        conns = [c for c in r.connections if c.msgtype == "sensor_msgs/msg/LaserScan"]
        topics = {c.topic for c in conns}

        def plain() -> int:
            return sum(
                1
                for c, _, raw in r.messages(connections=conns)
                if r.deserialize(raw, c.msgtype) is not None
            )

        def ours() -> int:
            return sum(1 for _ in rec.messages(topics))

        n = plain()
        best: dict[str, float] = {}
        for label, fn in (("rosbags", plain), ("harstream", ours)) * 5:
            t0 = time.perf_counter()
            assert fn() == n
            best[label] = min(best.get(label, 1e9), time.perf_counter() - t0)
    return n, best


def _scan_recording(out: Path, fmt: str, n: int, store: object) -> Path:
    """A recording of n 541-beam LaserScans at 10 Hz, written with rosbags' own writers."""
    from rosbags.rosbag1 import Writer as W1
    from rosbags.rosbag2 import StoragePlugin
    from rosbags.rosbag2 import Writer as W2

    from harstream.sim.messages import MessageFactory

    ros1 = fmt == "bag"
    path = out.with_suffix(".bag") if ros1 else out
    if path.exists():
        return path
    f = MessageFactory(store, ros1)
    rng = np.random.default_rng(0)
    writer = W1(path) if ros1 else W2(path, version=9, storage_plugin=StoragePlugin.MCAP)
    with writer as w:
        conn = w.add_connection("/scan", "sensor_msgs/msg/LaserScan", typestore=store)
        for k in range(n):
            t = 1_700_000_000 * 10**9 + k * 10**8
            msg = f.scan(t, rng.uniform(0.5, 8, 541).astype(np.float32), 4.71, 0.05, 10.0)
            data = (
                store.serialize_ros1(msg, "sensor_msgs/msg/LaserScan")
                if ros1
                else store.serialize_cdr(msg, "sensor_msgs/msg/LaserScan")
            )
            w.write(conn, t, data)
    return path


if __name__ == "__main__":
    main()
