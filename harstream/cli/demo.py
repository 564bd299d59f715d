"""``harstream demo``: simulate an office recording (camera, depth, laser, TF, map), run it,
write ``recordings/demo.rrd`` and ``recordings/demo.hars.geojson``, and check the HARs against
the simulator's truth."""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path
from typing import Any

import numpy as np

from harstream.cli import help_of
from harstream.cli.run import add_report_options
from harstream.engine.config import RunConfig
from harstream.engine.values import INTEGER, PATH, POSITIVE, arg, choice


def register(sub: Any) -> None:
    """Add the subcommand."""
    p = sub.add_parser(
        "demo",
        help=help_of("demo"),
        description="Simulate a small office recording with camera, depth and laser, "
        "stream it through the pipeline and write recordings/demo.rrd, "
        "recordings/demo.hars.geojson, a positions table, a summary and a review report "
        "(recordings/demo.report.html).",
    )
    p.add_argument(
        "--out-dir", type=arg(PATH), default=Path("recordings"), help="default: recordings/"
    )
    p.add_argument("--duration", type=arg(POSITIVE), default=300.0, help="simulated seconds (300)")
    p.add_argument(
        "--seed",
        type=arg(INTEGER),
        default=1,
        help="simulator seed (1; seed 0 has a localisation burst in room B)",
    )
    p.add_argument(
        "--format",
        type=arg(choice(("bag", "mcap", "db3"))),
        metavar="bag|mcap|db3",
        default="bag",
        help="bag (ROS1, default), mcap or db3 (ROS2 bag folders)",
    )
    add_report_options(p, default=True)
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run the subcommand."""
    from harstream.cli.run import Progress, report, run_to, write_review
    from harstream.sim.recording import simulate_recording, truth_path
    from harstream.sinks.rerun_sink import RerunSink

    out: Path = args.out_dir
    bag = out / ("demo.bag" if args.format == "bag" else "demo")
    for old in (bag, truth_path(bag)):
        if old.is_dir():
            shutil.rmtree(old)
        elif old.exists():
            old.unlink()
    sys.stderr.write(f"harstream demo: simulating {args.duration:g} s of an office into {bag}\n")
    sim = simulate_recording(bag, args.format, args.duration, args.seed)
    paths = {
        "rrd": out / "demo.rrd",
        "hars": out / "demo.hars.geojson",
        "positions": out / "demo.positions.csv",
        "summary": out / "demo.summary.json",
    }
    # the defaults, as a user gets them
    cfg = RunConfig()
    result, sink = run_to([sim.path], cfg, paths, Progress(args.quiet), RerunSink)
    print(report(result, paths, sink.counts, where=False))
    print()
    print(check_against_truth(result.regions.hars, sim.truth))
    print()
    write_review(args, paths)
    print(f"recording: {paths['rrd']}   (open it with: rerun {paths['rrd']})")
    return 0


def check_against_truth(hars: list[Any], truth_file: Path) -> str:
    """Per marked place: its HARs, how long the robot's laser could see it and someone
    staying there, and for a place without a HAR why (never looked at, too little seen, or
    missed: it had to be found); then whether any HAR sits in the corridor."""
    from harstream.geometry.polygon import contains

    truth = json.loads(Path(truth_file).read_text())
    lines = [f"{'marked place':<16}  {'HAR':<5}  {'looked at':>9}  {'someone there':>13}"]
    marked = [p for p in truth["places"] if p["kind"] == "har"]
    why: dict[str, str] = {}  # a place without a HAR: why
    for p in marked:
        poly = np.asarray(p["polygon"], dtype=np.float64)
        ids = [h.id for h in hars if contains(poly, h.centroid[None, :])[0]]
        if not ids:
            why[p["name"]] = (
                "never looked at"
                if p["observed_s"] == 0
                else "missed" if p["must_find"] else "too little seen"
            )  # fmt: skip
        lines.append(
            f"{p['name']:<16}  {', '.join(map(str, ids)) or '-':<5}  {p['observed_s']:>7.0f} s"
            f"  {p['occupied_s']:>11.0f} s  {why.get(p['name'], '')}".rstrip()
        )
    unseen = [name for name, w in why.items() if w == "never looked at"]
    missed = [name for name, w in why.items() if w == "missed"]
    corridor = [
        np.asarray(p["polygon"], np.float64) for p in truth["places"] if p["kind"] == "passing"
    ]
    in_corridor = [h.id for h in hars if any(contains(c, h.centroid[None, :])[0] for c in corridor)]
    lines.append(
        f"{len(marked) - len(why)} of {len(marked)} marked places have a HAR"
        + (f"; never looked at: {', '.join(unseen)}" if unseen else "")
        + f"; missed: {', '.join(missed) or 'none'}"
        + f"; HARs in the corridor: {', '.join(map(str, in_corridor)) or 'none'}"
    )
    return "\n".join(lines)
