"""``harstream simulate``: write a simulated office recording and its ground truth."""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

from harstream.cli.common import positive


def register(sub: Any) -> None:
    """Add the subcommand."""
    p = sub.add_parser(
        "simulate",
        help="write a simulated office recording with ground truth",
        description="Simulate an office floor (desks, kitchen, corridor, a street "
        "window) patrolled by a robot with a laser and an RGB-D "
        "camera; write the recording and OUT.truth.json.",
    )
    p.add_argument(
        "out", type=Path, metavar="OUT", help="a .bag file (bag) or a ROS2 bag folder (mcap, db3)"
    )
    p.add_argument("--format", default="bag", choices=("bag", "mcap", "db3"))
    p.add_argument("--duration", type=positive, default=300.0, help="seconds (default 300)")
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run the subcommand."""
    from harstream.sim.recording import simulate_recording

    start = time.perf_counter()
    sim = simulate_recording(args.out, args.format, args.duration, args.seed)
    total = sum(sim.counts.values())
    print(
        f"wrote {sim.path} ({args.format}, {args.duration:g} s simulated, {total:,} messages, "
        f"{time.perf_counter() - start:.1f} s)"
    )
    for topic, n in sorted(sim.counts.items()):
        print(f"  {topic:<40} {n:>7,}")
    print(f"truth: {sim.truth}")
    return 0
