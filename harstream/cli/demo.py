"""``harstream demo``: simulate an office's positions, find its HARs, write the evidence."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from harstream.cli.common import summary
from harstream.cli.evaluate import evaluate, format_tables
from harstream.cli.regions import meta_of
from harstream.engine.regions import RegionParams, find_regions
from harstream.evaluation.metrics import in_regions
from harstream.sim.positions import simulate_positions
from harstream.sinks.geojson import regions_to_geojson, write_hars
from harstream.sinks.table import ns_to_seconds_text, write_points


def register(sub: Any) -> None:
    """Add the subcommand."""
    p = sub.add_parser(
        "demo",
        help="simulate an office, find its HARs, write recordings/demo.*",
        description="Simulate an hour of human positions in an office, run the "
        "data-handling pipeline and write the results.",
    )
    p.add_argument("--out-dir", type=Path, default=Path("recordings"), help="default: recordings/")
    p.add_argument(
        "--duration", type=float, default=3600.0, help="simulated seconds (default 3600)"
    )
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run the subcommand."""
    from harstream.sinks.rerun_sink import write_regions_rrd  # rerun is slow to import

    out: Path = args.out_dir
    sim = simulate_positions(args.duration, args.seed)
    out.mkdir(parents=True, exist_ok=True)
    positions = out / "demo.positions.csv"
    t = ns_to_seconds_text(sim.obs.t_ns)
    rows = ["t,x,y,robot_x,robot_y,truth"] + [
        f"{a},{x:.4f},{y:.4f},{rx:.4f},{ry:.4f},{int(tr)}"
        for a, (x, y), (rx, ry), tr in zip(
            t, sim.obs.xy.tolist(), sim.obs.robot_xy.tolist(), sim.truth.tolist(), strict=True
        )
    ]
    positions.write_text("\n".join(rows) + "\n")
    marked = out / "demo.regions.geojson"
    marked.write_text(json.dumps(regions_to_geojson(sim.regions), indent=1) + "\n")

    params = RegionParams(sigma=0.5)
    result = find_regions(sim.obs, params)
    hars_path, points_path, rrd_path = (
        out / "demo.hars.geojson",
        out / "demo.points.csv",
        out / "demo.rrd",
    )
    write_hars(hars_path, result.hars, meta_of(result))
    write_points(points_path, result)
    write_regions_rrd(rrd_path, result, recording_id="harstream-demo")

    print(summary(result))
    har_regions = [(n, p) for n, k, p in sim.regions if k == "har"]
    print()
    print(format_tables(evaluate(result, sim.truth, har_regions, [0.1, 0.2, 0.3, 0.4, 0.5])))
    corridor = [(n, p) for n, k, p in sim.regions if k == "passing"]
    in_corridor = sum(bool(in_regions(h.centroid[None, :], corridor)[0]) for h in result.hars)
    print(f"\nHARs centred in the corridor: {in_corridor}")
    print(f"\nwrote {positions}, {marked}, {hars_path}, {points_path}")
    print(f"recording: {rrd_path}   (open it with: rerun {rrd_path})")
    return 0
