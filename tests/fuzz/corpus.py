"""The fuzz suite's seeds: small valid inputs of every kind harstream reads, each with the
commands it is run through.

Recordings are written with rosbags' and mcap's own writers (ROS1 uncompressed, LZ4 and BZ2,
a ROS2 bag in MCAP and in sqlite3, a plain ros1-encoded MCAP); position files in the three
formats ``regions`` reads; a TOML configuration used with ``run``.
"""

from __future__ import annotations

import contextlib
import io
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from harstream.sim.recording import simulate_recording
from harstream.sources.types import base_store
from tests.sources.factory import write_mcap

SIM_S = 3.0  # seconds of simulated office: laser, camera (RGB-D) and given positions


@dataclass(frozen=True)
class Seed:
    """One valid input. ``target`` is the file mutated, relative to the seed's folder (the
    storage file of a ROS2 bag folder, the bag itself otherwise); ``argv`` the command lines
    run on it, where ``{input}`` is the path given to harstream, ``{out}`` an output folder
    and ``{bag}`` a valid recording (for configurations)."""

    name: str
    target: str
    input: str
    argv: tuple[tuple[str, ...], ...]


RECORDING_ARGV = (
    ("info", "{input}"),
    ("run", "{input}", "--out", "{out}/run.rrd", "--quiet", "--recluster-every", "1"),
)
POSITIONS_ARGV = (
    ("regions", "{input}", "--hars-out", "{out}/h.geojson", "--points-out", "{out}/p.csv"),
    ("regions", "{input}", "--method", "thesis", "--hars-out", "{out}/h.geojson"),
)
CONFIG_ARGV = (("run", "{bag}", "--config", "{input}", "--out", "{out}/run.rrd", "--quiet"),)

SEEDS = (
    Seed("ros1-none.bag", "ros1-none.bag", "ros1-none.bag", RECORDING_ARGV),
    Seed("ros1-lz4.bag", "ros1-lz4.bag", "ros1-lz4.bag", RECORDING_ARGV),
    Seed("ros1-bz2.bag", "ros1-bz2.bag", "ros1-bz2.bag", RECORDING_ARGV),
    Seed("ros2-mcap", "ros2-mcap/ros2-mcap_0.mcap", "ros2-mcap", RECORDING_ARGV),
    Seed("ros2-db3", "ros2-db3/ros2-db3_0.db3", "ros2-db3", RECORDING_ARGV),
    Seed("ros1.mcap", "ros1.mcap", "ros1.mcap", RECORDING_ARGV),
    Seed("positions.csv", "positions.csv", "positions.csv", POSITIONS_ARGV),
    Seed("eth.txt", "eth.txt", "eth.txt", POSITIONS_ARGV),
    Seed("edinburgh.txt", "edinburgh.txt", "edinburgh.txt", POSITIONS_ARGV),
    Seed("config.toml", "config.toml", "config.toml", CONFIG_ARGV),
)
BY_NAME = {s.name: s for s in SEEDS}
VALID_BAG = "ros1-none.bag"  # the recording a configuration is tried on

CONFIG = """\
# a configuration using most of the parameters
method = "thesis"
sigma = 0.5
theta = 0.4
eps = 1.4
min_pts = 3
peak_quantile = 0.99
max_range = 5.0
recluster_every = 2.0
sources = "laser,positions"
scan_every = 1
camera_every = 2
leg_threshold = 0.5
[topics]
scan = "/scan"
"""


def _recompress(src: Path, dst: Path, compression: str | None) -> None:
    """``src`` rewritten by rosbags' ROS1 writer with another chunk compression."""
    from rosbags.rosbag1 import Reader, Writer

    store = base_store(True)
    w = Writer(dst)
    if compression:
        w.set_compression(Writer.CompressionFormat[compression.upper()])
    w.chunk_threshold = 64 * 1024  # a few chunks, so damage can be survived chunk by chunk
    with Reader(src) as r, w:
        conns: dict[int, Any] = {}
        for c in r.connections:
            conns[c.id] = w.add_connection(
                c.topic,
                c.msgtype,
                msgdef=c.msgdef.data,
                md5sum=c.digest,
                typestore=store,
            )
        for c, t, data in r.messages():
            w.write(conns[c.id], t, data)


def _positions_csv(path: Path) -> None:
    from harstream.cli.simulate import write_positions

    with contextlib.redirect_stdout(io.StringIO()):
        write_positions(path, 300.0, 3)


def build(root: Path) -> Path:
    """Write every seed under ``root`` (once; reused when already there) and return it."""
    done = root / ".complete"
    if done.exists():
        return root
    if root.exists():
        shutil.rmtree(root)
    root.mkdir(parents=True)
    sim = root / "sim" / "office.bag"
    simulate_recording(sim, "bag", SIM_S, seed=1, sensors=("laser", "camera", "people"))
    _recompress(sim, root / "ros1-none.bag", None)
    _recompress(sim, root / "ros1-lz4.bag", "lz4")
    _recompress(sim, root / "ros1-bz2.bag", "bz2")
    for fmt in ("mcap", "db3"):
        folder = root / "sim" / f"ros2-{fmt}"
        simulate_recording(folder, fmt, SIM_S, seed=1, sensors=("laser", "camera", "people"))
        # a ROS2 bag folder named after its storage file, as ros2 bag record makes them
        shutil.move(folder, root / f"ros2-{fmt}")
        storage = next((root / f"ros2-{fmt}").glob(f"*.{fmt}"))
        storage.rename(storage.with_name(f"ros2-{fmt}_0.{fmt}"))
        meta = root / f"ros2-{fmt}" / "metadata.yaml"
        meta.write_text(meta.read_text().replace(storage.name, f"ros2-{fmt}_0.{fmt}"))
    write_mcap(root / "ros1.mcap", "ros1")
    _positions_csv(root / "sim" / "positions.csv")
    shutil.copy(root / "sim" / "positions.csv", root / "positions.csv")
    (root / "eth.txt").write_text(
        "".join(
            f"{f}\t{pid}.0\t{1.0 + 0.01 * f + pid:.2f}\t{3.0 + 0.002 * f:.2f}\n"
            for f in range(0, 4000, 10)
            for pid in (1, 2, 3)
        )
    )
    tracks = []
    for r in range(1, 30):
        rows = ";".join(f"[{100 + r + k % 7} {200 + 2 * k % 5} {900 * r + k}]" for k in range(40))
        head = f"Properties.R{r}=[40 {900 * r} {900 * r + 39} 1 2 3];\n"
        tracks.append(f"{head} TRACK.R{r}=[{rows}];\n")
    (root / "edinburgh.txt").write_text(
        f"% Total number of trajectories in file are  {len(tracks)}\n\n" + "".join(tracks)
    )
    (root / "config.toml").write_text(CONFIG)
    shutil.rmtree(root / "sim")
    for s in SEEDS:
        assert (root / s.target).is_file(), s.target
    done.touch()
    return root
