"""Options and helpers shared by the subcommands."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from harstream.clustering.hars import Har
from harstream.engine.regions import RegionParams, RegionsResult
from harstream.geometry.occupancy import OccupancyMap
from harstream.observation import Observations
from harstream.preprocess.reject import DEFAULT_MAX_RANGE, KEPT
from harstream.sources.positions import FORMATS, read_positions


def number_or_auto(text: str) -> float | str:
    """argparse type: a positive number or the word ``auto``."""
    if text == "auto":
        return text
    try:
        value = float(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(f"expected a number or 'auto', got {text!r}") from err
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return value


def positive(text: str) -> float:
    """argparse type: a finite number > 0."""
    value = number_or_auto(text)
    if value == "auto":
        raise argparse.ArgumentTypeError("'auto' is not allowed here")
    return float(value)


def fraction(text: str) -> float:
    """argparse type: a number in [0, 1]."""
    try:
        value = float(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from err
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"must be in [0, 1], got {text!r}")
    return value


def count(text: str) -> int:
    """argparse type: an integer >= 1."""
    try:
        value = int(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from err
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {text!r}")
    return value


def add_input_options(p: argparse.ArgumentParser) -> None:
    """POSITIONS... and --format."""
    p.add_argument(
        "positions",
        nargs="+",
        type=Path,
        metavar="POSITIONS",
        help="position files (read one after another)",
    )
    p.add_argument(
        "--format",
        default="auto",
        choices=("auto", *FORMATS),
        help="file format (default: detect from the content)",
    )


def add_region_options(p: argparse.ArgumentParser) -> None:
    """The pipeline parameters (thesis defaults)."""
    g = p.add_argument_group("pipeline")
    g.add_argument(
        "--sigma",
        type=number_or_auto,
        default="auto",
        help="kernel width in metres, or 'auto' (LSCV; default)",
    )
    g.add_argument(
        "--theta", type=fraction, default=0.4, help="keep density > theta * peak (default 0.4)"
    )
    g.add_argument(
        "--eps",
        type=number_or_auto,
        default=1.4,
        help="DBSCAN radius in metres, or 'auto' (k-distance knee; default 1.4)",
    )
    g.add_argument(
        "--min-pts",
        type=count,
        default=3,
        help="DBSCAN MinPts, the point itself included (default 3)",
    )
    g.add_argument(
        "--max-range",
        type=positive,
        default=DEFAULT_MAX_RANGE,
        help="reject positions farther from the robot, where its position is known "
        f"(default {DEFAULT_MAX_RANGE:g} m)",
    )
    g.add_argument("--no-range-limit", action="store_true", help="switch the range limit off")
    g.add_argument(
        "--map",
        type=Path,
        metavar="MAP.yaml",
        help="map_server map: reject positions outside it or in occupied cells",
    )
    g.add_argument(
        "--peak-quantile",
        type=fraction,
        default=1.0,
        help="reference peak = this quantile of the densities (default 1 = max)",
    )


def params_from(args: argparse.Namespace) -> RegionParams:
    """RegionParams from parsed options."""
    return RegionParams(
        sigma=args.sigma,
        theta=args.theta,
        eps=args.eps,
        min_pts=args.min_pts,
        max_range=None if args.no_range_limit else args.max_range,
        peak_quantile=args.peak_quantile,
    )


def load_inputs(args: argparse.Namespace) -> tuple[Observations, OccupancyMap | None]:
    """Read every position file (in order) and the map, if given."""
    obs = Observations.concat([read_positions(p, args.format)[0] for p in args.positions])
    occupancy = OccupancyMap.from_yaml(args.map) if getattr(args, "map", None) else None
    return obs, occupancy


def _peak_at(result: RegionsResult) -> str:
    if not np.isfinite(result.density).any():
        return ""
    x, y = result.obs.xy[int(np.nanargmax(result.density))]
    return f" at ({x:.1f}, {y:.1f})"


def summary(result: RegionsResult) -> str:
    """A short human-readable summary: counts, parameters, time, and the HAR table."""
    n = len(result.obs)
    rejected: dict[str, int] = {}
    for s in result.status.tolist():
        if s not in (KEPT, "filtered"):
            rejected[s] = rejected.get(s, 0) + 1
    why = ", ".join(f"{k} {v:,}" for k, v in sorted(rejected.items())) or "none"
    kept = int(result.kept.sum())
    secs = sum(result.seconds.values())
    lines = [
        f"positions {n:>10,}   rejected: {why}",
        f"kept      {kept:>10,}   density > {result.params.theta:g} x peak {result.peak:.6g}"
        f"{_peak_at(result)} (sigma {result.sigma:.4g} m)",
        f"HARs      {len(result.hars):>10,}   DBSCAN eps {result.eps:.4g} m",
        f"seconds   {secs:>10.2f}",
    ]
    return "\n".join(lines + har_table(result.hars))


def har_table(hars: list[Har]) -> list[str]:
    """The HAR table of a summary (no lines when there are no HARs)."""
    if not hars:
        return []
    return ["  id  centroid x  centroid y   area m2  positions"] + [
        f"{h.id:>4}  {h.centroid[0]:>10.2f}  {h.centroid[1]:>10.2f}  {h.area_m2:>8.2f}"
        f"  {h.n_positions:>9,}"
        for h in hars
    ]
