"""Writing a simulated recording: rosbags' writer for ROS1 bags and ROS2 (mcap, db3) bags,
and 2-D pose arithmetic for the odometry."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from harstream.observation import FloatArray
from harstream.sim.world import DT, World
from harstream.sources.types import base_store


def compose(
    a: tuple[float, float, float], b: tuple[float, float, float]
) -> tuple[float, float, float]:
    ax, ay, ath = a
    bx, by, bth = b
    return (
        ax + bx * math.cos(ath) - by * math.sin(ath),
        ay + bx * math.sin(ath) + by * math.cos(ath),
        ath + bth,
    )


def inverse(a: tuple[float, float, float]) -> tuple[float, float, float]:
    x, y, th = a
    return (-x * math.cos(th) - y * math.sin(th), x * math.sin(th) - y * math.cos(th), -th)


class Writer:
    """rosbags' writer for the chosen format, with connections made on first use."""

    def __init__(self, out: Path, fmt: str) -> None:
        self.ros1 = fmt == "bag"
        self.store = base_store(self.ros1)
        if self.ros1:
            from rosbags.rosbag1 import Writer as W1

            self.w: Any = W1(out)
            self.w.set_compression(W1.CompressionFormat.LZ4)
        else:
            from rosbags.rosbag2 import StoragePlugin
            from rosbags.rosbag2 import Writer as W2

            plugin = StoragePlugin.MCAP if fmt == "mcap" else StoragePlugin.SQLITE3
            self.w = W2(out, version=9, storage_plugin=plugin)
        self.w.open()
        self.conns: dict[str, Any] = {}
        self.counts: dict[str, int] = {}

    def write(self, topic: str, msgtype: str, t: int, msg: Any) -> None:
        if topic not in self.conns:
            self.conns[topic] = self.w.add_connection(topic, msgtype, typestore=self.store)
            self.counts[topic] = 0
        data = (
            self.store.serialize_ros1(msg, msgtype)
            if self.ros1
            else self.store.serialize_cdr(msg, msgtype)
        )
        self.w.write(self.conns[topic], t, data)
        self.counts[topic] += 1

    def close(self) -> None:
        self.w.close()


def drifting_odometry(
    world: World, rng: np.random.Generator, duration_s: float, start_ns: int, fixed: bool
) -> tuple[FloatArray, list[dict[str, Any]]]:
    """Odometry (T, 3) with drift (scale and heading bias), and the bursts of bad localisation
    (one per 200 s); a fixed sensor (``fixed``) has neither (the draws are made all the same)."""
    n = len(world.t_ns)
    odom = np.empty((n, 3))
    odom[0] = world.robot[0]
    scale, bias = 1.0 + rng.uniform(0.01, 0.03), rng.uniform(-0.004, 0.004)
    if fixed:
        scale, bias = 1.0, 0.0
    for k in range(1, n):
        step = compose(inverse(tuple(world.robot[k - 1])), tuple(world.robot[k]))
        odom[k] = compose(
            tuple(odom[k - 1]), (step[0] * scale, step[1] * scale, step[2] + bias * DT)
        )
    bursts = []
    for _ in range(max(1, int(duration_s / 200))):
        start = rng.uniform(0.1, 0.9) * duration_s
        bursts.append(
            {
                "start_ns": start_ns + int(start * 1e9),
                "end_ns": start_ns + int((start + rng.uniform(8, 20)) * 1e9),
                "dx": float(rng.uniform(-0.6, 0.6)),
                "dy": float(rng.uniform(-0.6, 0.6)),
                "dyaw": float(rng.uniform(-0.14, 0.14)),
            }
        )
    return odom, [] if fixed else bursts
