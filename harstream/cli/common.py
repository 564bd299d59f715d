"""Options and helpers shared by the subcommands."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

import numpy as np

from harstream.clustering.hars import Har
from harstream.engine.config import METHODS
from harstream.engine.regions import RegionParams, RegionsResult
from harstream.geometry.occupancy import OccupancyMap
from harstream.observation import IntArray, Observations
from harstream.preprocess.reject import DEFAULT_MAX_RANGE, KEPT
from harstream.presence.dwell import MIN_S, SPEED
from harstream.presence.model import DWELL, TRANSIT, PresenceResult
from harstream.presence.params import MIN_OBSERVED_S, RATE, SIGMA, PresenceParams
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


_UNIT_S = {"s": 1.0, "m": 60.0, "h": 3600.0, "d": 86400.0, "w": 604800.0}


def duration(text: str) -> float:
    """Seconds from ``90``, ``90s``, ``30m``, ``12h``, ``7d`` or ``2w`` (> 0)."""
    t = text.strip().lower()
    unit = _UNIT_S.get(t[-1:])
    try:
        value = float(t[:-1] if unit is not None else t) * (unit or 1.0)
    except ValueError:
        value = -1.0
    if not (value > 0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"{text!r} is not a duration (90s, 30m, 12h, 7d)")
    return value


def non_negative(text: str) -> float:
    """argparse type: a finite number >= 0."""
    try:
        value = float(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from err
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text!r}")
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


def add_input_options(p: argparse.ArgumentParser, required: bool = True) -> None:
    """POSITIONS... and --format."""
    p.add_argument(
        "positions",
        nargs="+" if required else "*",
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


def add_method_options(p: argparse.ArgumentParser, method: str | None = "presence") -> Any:
    """--method, the presence method's options and --sigma; returns the group of options both
    methods share, for more to join it."""
    p.add_argument(
        "--method",
        choices=METHODS,
        default=method,
        help="presence (default): dwell per observed second; thesis: density filter + DBSCAN",
    )
    g = p.add_argument_group("presence method")
    g.add_argument(
        "--rate-threshold",
        type=non_negative,
        help=f"HAR where the rate's lower bound exceeds this (person-s per observed s; {RATE:g})",
    )
    g.add_argument(
        "--min-observed",
        type=non_negative,
        help=f"seconds a cell must be observed ({MIN_OBSERVED_S:g})",
    )
    g.add_argument(
        "--view-range", type=positive, help="metres a sensor observes (default: --max-range)"
    )
    g.add_argument("--dwell-speed", type=positive, help=f"m/s; slower is staying ({SPEED:g})")
    g.add_argument("--dwell-min", type=positive, help=f"seconds a stay must last ({MIN_S:g})")
    g.add_argument(
        "--half-life",
        type=duration,
        metavar="DURATION",
        help="forget: what was learnt counts half after this much bag time (90s, 30m, 12h, "
        "7d; default: never), so habits that ended fade out",
    )
    g = p.add_argument_group("both methods")
    g.add_argument(
        "--sigma",
        type=number_or_auto,
        help=f"kernel width in metres, or 'auto' (presence: {SIGMA:g}; thesis: auto, LSCV)",
    )
    return g


def add_region_options(p: argparse.ArgumentParser) -> None:
    """The method and its parameters (None where not given: each method has its defaults)."""
    g = add_method_options(p)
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
    g = p.add_argument_group("thesis method")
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
        "--peak-quantile",
        type=fraction,
        default=1.0,
        help="reference peak = this quantile of the densities (default 1 = max)",
    )


def params_from(args: argparse.Namespace) -> RegionParams:
    """The thesis method's RegionParams from parsed options."""
    return RegionParams(
        sigma="auto" if args.sigma is None else args.sigma,
        theta=args.theta,
        eps=args.eps,
        min_pts=args.min_pts,
        max_range=None if args.no_range_limit else args.max_range,
        peak_quantile=args.peak_quantile,
    )


def presence_params_from(args: argparse.Namespace) -> PresenceParams:
    """The presence method's parameters from parsed options (defaults where not given)."""
    given = {
        "sigma": args.sigma,
        "rate": args.rate_threshold,
        "min_observed_s": args.min_observed,
        "view_range": args.view_range,
        "dwell_speed": args.dwell_speed,
        "dwell_min_s": args.dwell_min,
        "half_life_s": args.half_life,
    }
    return PresenceParams(
        max_range=None if args.no_range_limit else args.max_range,
        **{k: v for k, v in given.items() if v is not None},
    )


def load_inputs(
    args: argparse.Namespace,
) -> tuple[Observations, IntArray, OccupancyMap | None]:
    """Read every position file (in order), their track ids (-1: none; ids of different files
    never collide) and the map, if given."""
    parts = [read_positions(p, args.format) for p in args.positions]
    obs = Observations.concat([o for o, _ in parts])
    ids = [np.where(t >= 0, t + (k << 40), -1) for k, (_, t) in enumerate(parts)]
    track = np.concatenate(ids) if ids else np.zeros(0, np.int64)
    occupancy = OccupancyMap.from_yaml(args.map) if getattr(args, "map", None) else None
    return obs, track, occupancy


def _peak_at(result: RegionsResult) -> str:
    if not np.isfinite(result.density).any():
        return ""
    x, y = result.obs.xy[int(np.nanargmax(result.density))]
    return f" at ({x:.1f}, {y:.1f})"


def rejected_counts(status: np.ndarray) -> str:
    """``reason count, ...`` of the rejected positions ("none" when there are none)."""
    decided = (KEPT, "filtered", DWELL, TRANSIT)
    names, counts = np.unique(status[~np.isin(status, decided)], return_counts=True)
    return (
        ", ".join(f"{k} {v:,}" for k, v in zip(names.tolist(), counts.tolist(), strict=True))
        or "none"
    )


def summary(result: RegionsResult | PresenceResult) -> str:
    """A short human-readable summary: counts, parameters, time, and the HAR table."""
    n = len(result.obs)
    why = rejected_counts(result.status)
    secs = sum(result.seconds.values())
    if isinstance(result, PresenceResult):
        lines = [
            f"positions {n:>10,}   rejected: {why}",
            f"dwell     {int((result.status == DWELL).sum()):>10,}   transit "
            f"{int((result.status == TRANSIT).sum()):,}; "
            f"{len(np.unique(result.track[result.track >= 0])):,} tracks",
            f"HARs      {len(result.hars):>10,}   {presence_rule(result)}",
            f"seconds   {secs:>10.2f}",
        ]
        return "\n".join(lines + har_table(result.hars))
    kept = int(result.kept.sum())
    lines = [
        f"positions {n:>10,}   rejected: {why}",
        f"kept      {kept:>10,}   density > {result.params.theta:g} x peak {result.peak:.6g}"
        f"{_peak_at(result)} (sigma {result.sigma:.4g} m)",
        f"HARs      {len(result.hars):>10,}   DBSCAN eps {result.eps:.4g} m",
        f"seconds   {secs:>10.2f}",
    ]
    return "\n".join(lines + har_table(result.hars))


def presence_rule(result: PresenceResult) -> str:
    """What made a HAR, in one line."""
    p = result.params
    observer = "; fixed observer (no robot in the data)" if result.observer == "fixed" else ""
    return (
        f"rate >= {p.rate:g} person-s per observed s ({100 * p.credible:g} % bound), observed "
        f">= {p.min_observed_s:g} s; sigma {result.sigma:.3g} m ({result.sigma_note.split(':')[0]})"
        f"{observer}"
    )


def har_table(hars: list[Har]) -> list[str]:
    """The HAR table of a summary (no lines when there are no HARs); the presence method's
    HARs also show their dwell, the time observed and the rate with its bound."""
    if not hars:
        return []
    presence = any(np.isfinite(h.rate) for h in hars)
    head = "  id  centroid x  centroid y   area m2  positions"
    if presence:
        head += "  dwell min  observed min  rate  bound"
    out = [head]
    for h in hars:
        row = (
            f"{h.id:>4}  {h.centroid[0]:>10.2f}  {h.centroid[1]:>10.2f}  {h.area_m2:>8.2f}"
            f"  {h.n_positions:>9,}"
        )
        if presence:
            row += (
                f"  {h.dwell_s / 60:>9.1f}  {h.observed_s / 60:>12.1f}  {h.rate:>4.2f}"
                f"  {h.rate_low:>5.2f}"
            )
        out.append(row)
    return out
