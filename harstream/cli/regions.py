"""``harstream regions``: Human Activity Regions from position files."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from harstream.cli.common import (
    add_input_options,
    add_region_options,
    load_inputs,
    params_from,
    summary,
)
from harstream.engine.regions import RegionsResult, find_regions
from harstream.sinks.geojson import write_hars
from harstream.sinks.table import write_points


def register(sub: Any) -> None:
    """Add the subcommand."""
    p = sub.add_parser(
        "regions",
        help="find HARs in position files",
        description="Pre-process, density-filter and cluster positions into HARs.",
    )
    add_input_options(p)
    add_region_options(p)
    p.add_argument("--hars-out", type=Path, metavar="F.geojson", help="write the HARs as GeoJSON")
    p.add_argument(
        "--points-out",
        type=Path,
        metavar="F.csv",
        help="one row per position, input order: t,x,y,density,kept,cluster",
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run the subcommand."""
    params = params_from(args)
    obs, occupancy = load_inputs(args)
    result = find_regions(obs, params, occupancy)
    if args.hars_out:
        write_hars(args.hars_out, result.hars, meta_of(result))
    if args.points_out:
        write_points(args.points_out, result)
    print(summary(result))
    return 0


def meta_of(result: RegionsResult) -> dict[str, Any]:
    """The parameters a HAR file records about how it was made."""
    p = result.params
    return {
        "sigma_m": result.sigma,
        "theta": p.theta,
        "eps_m": result.eps,
        "min_pts": p.min_pts,
        "peak_density": result.peak,
        "n_positions": len(result.obs),
        "n_kept": int(result.kept.sum()),
    }
