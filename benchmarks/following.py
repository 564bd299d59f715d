"""Person following (issue 28): a simulated robot 1.5 m behind a walker outdoors — posts and
bushes, no room — scored per scan: is the followed person among ``harstream legs --json``'s
people (within 0.75 m, as leg_tracker_benchmarks scores)? The paper's held-out "Following
Outdoor" recording is scored on misses and id switches; this is harstream's simulator, with its
legs and this classifier, not that recording. Each seed is run with the shipped tracker and with
confirmed walkers taking no weak legs (``WEAK_KEEP_S`` < 0), world frame (TF) and laser frame.

    python benchmarks/following.py [SEEDS...]
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import sys
import tempfile
import types
import warnings
from pathlib import Path

import numpy as np

import harstream.tracking.people as tp
from harstream.cli import main
from harstream.sim import sensors as S
from harstream.sim.world import WALKING
from harstream.sources.convert import beam_angles
from harstream.sources.types import base_store

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from tests.engine.office_bag import T0, _tf, scan_msg, write_ros1

HZ, DURATION, GAP, SPEED = 10, 60.0, 1.5, 1.1  # scans/s, s, m robot to walker, m/s


def _path(s: float) -> np.ndarray:
    return np.array([5 + s, 5 + 2.0 * math.sin(0.15 * s)])  # by arclength, nearly


def _heading(s: float) -> float:
    d = _path(s + 0.05) - _path(s - 0.05)
    return math.atan2(d[1], d[0])


def following_bag(path: Path, seed: int) -> list[tuple[float, float]]:
    """Write the recording; the walker's position in the laser frame per scan."""
    rng = np.random.default_rng(seed)
    segs = []
    for cx, cy in rng.uniform([0, -8], [90, 18], (120, 2)):  # bushes and posts
        h = rng.choice([0.05, 0.15, 0.3])
        segs += [[cx - h, cy - h, cx + h, cy - h], [cx + h, cy - h, cx + h, cy + h],
                 [cx + h, cy + h, cx - h, cy + h], [cx - h, cy + h, cx - h, cy - h]]  # fmt: skip
    world = types.SimpleNamespace(
        walls=np.array([[-5, -10, 100, -10], [-5, 20, 100, 20]], float),
        furniture_segments=np.array(segs, float),
    )
    angles = beam_angles(-S.LASER_FOV / 2, S.LASER_FOV / (S.LASER_BEAMS - 1), S.LASER_BEAMS)
    store = base_store(True)
    T = store.types
    tf = T["tf2_msgs/msg/TFMessage"]
    laser = _tf(T, T0, "base_link", "base_laser", S.LASER_OFFSET[0], 0.0, 0.0)
    msgs = [("/tf_static", "tf2_msgs/msg/TFMessage", T0, tf(transforms=[laser]))]
    truth = []
    for k in range(int(DURATION * HZ * 2)):  # TF at 20 Hz, scans at 10
        t = k / (2 * HZ)
        s = SPEED * t
        (x, y), yaw = _path(s), _heading(s)
        stamp = T0 + int(t * 1e9)
        odom = [
            _tf(T, stamp, "map", "odom", 0, 0, 0),
            _tf(T, stamp, "odom", "base_link", x, y, yaw),
        ]
        msgs.append(("/tf", "tf2_msgs/msg/TFMessage", stamp, tf(transforms=odom)))
        if k % 2:
            continue
        person = _path(s + GAP)
        ranges = S.laser_scan(
            world, np.array([x, y, yaw]), person[None], np.array([_heading(s + GAP)]),
            np.array([WALKING], np.int8), t, rng,
        )  # fmt: skip
        scan = scan_msg(T, stamp, "base_laser", angles, ranges, S.LASER_MIN, S.LASER_MAX)
        msgs.append(("/base_scan", "sensor_msgs/msg/LaserScan", stamp + 2000, scan))
        lx, ly = x + S.LASER_OFFSET[0] * math.cos(yaw), y + S.LASER_OFFSET[0] * math.sin(yaw)
        dx, dy = person[0] - lx, person[1] - ly
        truth.append(
            (math.cos(yaw) * dx + math.sin(yaw) * dy, -math.sin(yaw) * dx + math.cos(yaw) * dy)
        )
    write_ros1(path, msgs, store)
    return truth


def score(bag: Path, truth: list[tuple[float, float]], *flags: str) -> tuple[int, int]:
    """(misses, false people) of ``harstream legs --json`` against the walker."""
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        main(["legs", str(bag), "--json", *flags])
    misses = false = 0
    for entry, (x, y) in zip(json.loads(out.getvalue()), truth, strict=True):
        near = [math.hypot(p[0] - x, p[1] - y) <= 0.75 for p in entry["people"]]
        misses += not any(near)
        false += len(near) - any(near)
    return misses, false


def run(seeds: list[int]) -> None:
    warnings.simplefilter("ignore")
    keep = tp.WEAK_KEEP_S
    with tempfile.TemporaryDirectory() as tmp:
        for seed in seeds:
            bag = Path(tmp) / f"follow{seed}.bag"
            truth = following_bag(bag, seed)
            row = []
            for name, value in (("shipped", keep), ("no confirmed weak legs", -1.0)):
                tp.WEAK_KEEP_S = value
                for flags in ((), ("--laser-frame",)):
                    m, f = score(bag, truth, *flags)
                    frame = "laser frame" if flags else "world frame"
                    row.append(f"{name}, {frame}: misses {m}, false {f}")
            tp.WEAK_KEEP_S = keep
            print(f"seed {seed}, {len(truth)} scans: " + "; ".join(row), flush=True)


if __name__ == "__main__":
    run([int(a) for a in sys.argv[1:]] or [0, 1, 2])
