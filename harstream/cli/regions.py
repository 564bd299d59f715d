"""``harstream regions``: Human Activity Regions from position files."""

from __future__ import annotations

import argparse
from typing import Any

from harstream.cli import help_of
from harstream.cli.common import (
    REGION_KEYS,
    add_config_option,
    add_input_options,
    add_run_options,
    config_of,
    load_inputs,
    summary,
)
from harstream.engine.regions import RegionsResult, find_regions
from harstream.engine.values import PATH, arg
from harstream.presence.model import PresenceModel
from harstream.presence.result import PresenceResult
from harstream.sinks.geojson import write_hars
from harstream.sinks.table import write_points


def register(sub: Any) -> None:
    """Add the subcommand."""
    p = sub.add_parser(
        "regions",
        help=help_of("regions"),
        description="Pre-process positions and find HARs: by default where people dwell for a "
        "large share of the time they are observed (presence); --method thesis "
        "density-filters and clusters them (Algorithms 1 and 2).",
    )
    add_input_options(p)
    add_run_options(p, REGION_KEYS)
    add_config_option(p)  # a run's config: the keys that are not the method's are not used
    p.add_argument(
        "--hars-out", type=arg(PATH), metavar="F.geojson", help="write the HARs as GeoJSON"
    )
    p.add_argument(
        "--points-out",
        type=arg(PATH),
        metavar="F.csv",
        help="one row per position, input order: t,x,y,density,kept,cluster (thesis) or "
        "t,x,y,track,status,rate,cluster (presence)",
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run the subcommand."""
    result = regions_of(args)
    if args.hars_out:
        write_hars(args.hars_out, result.hars, meta_of(result))
    if args.points_out:
        write_points(args.points_out, result)
    print(summary(result))
    return 0


def regions_of(args: argparse.Namespace) -> RegionsResult | PresenceResult:
    """The chosen method over the position files of the parsed options."""
    from harstream.presence.batch import find_presence

    cfg = config_of(args)
    obs, track, occupancy = load_inputs(args)
    if cfg.method == "thesis":
        return find_regions(obs, cfg.regions, occupancy)
    return find_presence(obs, cfg.presence, occupancy, track)


def meta_of(result: RegionsResult | PresenceResult) -> dict[str, Any]:
    """The method and parameters a HAR file records about how it was made."""
    if isinstance(result, PresenceResult):
        return {
            "method": "presence",
            **presence_params(result),
            "n_positions": len(result.obs),
            "n_dwell": int((result.status == "dwell").sum()),
        }
    p = result.params
    return {
        "method": "thesis",
        "sigma_m": result.sigma,
        "theta": p.theta,
        "eps_m": result.eps,
        "min_pts": p.min_pts,
        "peak_density": result.peak,
        "n_positions": len(result.obs),
        "n_kept": int(result.kept.sum()),
    }


def presence_params(result: PresenceResult | PresenceModel) -> dict[str, Any]:
    """The presence method's parameters as recorded in outputs (units in the names), of a
    result or of a model (its sigma and observer as of now)."""
    p = result.params
    return {
        "sigma_m": result.sigma,
        "sigma_choice": result.sigma_note,
        "cell_m": p.cell,
        "rate_threshold": p.rate,
        "rate_units": "person-seconds of dwell per observed second",
        "credible": p.credible,
        "min_observed_s": p.min_observed_s,
        "tau_s": p.tau_s,
        "outline": p.outline,
        "dwell_speed_m_s": p.dwell_speed,
        "dwell_min_s": p.dwell_min_s,
        "view_range_m": p.reach,
        "max_range_m": p.max_range,
        "half_life_s": p.half_life_s,
        "observer": result.observer,
    }
