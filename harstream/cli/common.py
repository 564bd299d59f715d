"""Options and helpers shared by the subcommands."""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from harstream.clustering.hars import Har
from harstream.engine.config import KEYS, OPTIONS, RunConfig, build_config, read_toml
from harstream.engine.regions import RegionsResult
from harstream.engine.values import FILE, FLAG, PATH, arg, choice
from harstream.errors import ParameterError, UsageError
from harstream.geometry.occupancy import OccupancyMap
from harstream.observation import IntArray, Observations
from harstream.preprocess.reject import KEPT
from harstream.presence.result import DWELL, TRANSIT, UNKNOWN, PresenceResult
from harstream.sources.positions import FORMATS, read_positions


def add_input_options(p: argparse.ArgumentParser, required: bool = True) -> None:
    """POSITIONS... and --format."""
    p.add_argument(
        "positions",
        nargs="+" if required else "*",
        type=arg(PATH),
        metavar="POSITIONS",
        help="position files (read one after another)",
    )
    p.add_argument(
        "--format",
        default="auto",
        type=arg(choice(("auto", *FORMATS))),
        metavar="|".join(("auto", *FORMATS)),
        help=f"file format: auto (default: detect from the content), {', '.join(FORMATS)}",
    )


def add_run_options(p: argparse.ArgumentParser, keys: tuple[str, ...] = KEYS) -> None:
    """The run options of ``keys`` (:data:`harstream.engine.config.OPTIONS`), under their
    groups' headings; each left None when not given (the config's defaults apply)."""
    groups: dict[str, Any] = {}
    for o in OPTIONS:
        if o.key not in keys:
            continue
        if o.group not in groups:
            groups[o.group] = p.add_argument_group(o.group)
        g = groups[o.group]
        if o.kind is FLAG:
            g.add_argument(o.cli, dest=o.key, action="store_true", default=None, help=o.help)
        else:
            many = "append" if o.key == "topics" else "store"  # --topic once per role
            g.add_argument(
                o.cli, dest=o.key, action=many, type=arg(o.kind), metavar=o.metavar, help=o.help
            )


# the options of regions and eval: the method's, the range limit and the map
REGION_KEYS = (
    "method",
    "rate_threshold",
    "min_observed",
    "view_range",
    "dwell_speed",
    "dwell_min",
    "half_life",
    "sigma",
    "theta",
    "eps",
    "min_pts",
    "peak_quantile",
    "max_range",
    "no_range_limit",
    "map",
)
# the presence method's alone (forecast: the thesis method keeps no time bins)
PRESENCE_KEYS = tuple(
    k for k in REGION_KEYS if k not in ("method", "theta", "eps", "min_pts", "peak_quantile")
)


def add_config_option(p: argparse.ArgumentParser) -> None:
    """--config FILE.toml: the run options from a file (flags win)."""
    p.add_argument(
        "--config",
        type=arg(FILE),
        metavar="FILE.toml",
        help="run options from a TOML file: the same names with '_' for '-' (min_pts = 3, "
        'sources = ["laser"], a [topics] table); flags given win',
    )


def add_online_option(p: argparse.ArgumentParser) -> None:
    """--online: people as the tracker knew them at each scan (``legs``, ``eval-people``)."""
    p.add_argument(
        "--online",
        action="store_true",
        help="report each scan's people as an online tracker knew them then (default: a "
        "track a standing laser confirmed also lists where it was seen before, as harstream "
        "run reports it)",
    )


def options_of(args: argparse.Namespace) -> dict[str, Any]:
    """The run options of parsed arguments over those of their --config file (flags win)."""
    config = getattr(args, "config", None)
    values: dict[str, Any] = read_toml(config) if config else {}
    for key in KEYS:
        v = getattr(args, key, None)
        if v is None:
            continue
        if key == "topics":  # one --topic per role, over the file's table
            v = {**values.get("topics", {}), **{r: t for item in v for r, t in item.items()}}
        values[key] = v
    return values


def config_of(args: argparse.Namespace) -> RunConfig:
    """The RunConfig of parsed arguments (and their --config file); a value it cannot take is
    a usage error (exit 2), like a bad flag."""
    try:
        return build_config(options_of(args))
    except UsageError:
        raise
    except ParameterError as err:
        raise UsageError(str(err)) from err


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
    decided = (KEPT, "filtered", DWELL, TRANSIT, UNKNOWN)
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
            f"{int((result.status == TRANSIT).sum()):,}, unknown "
            f"{int((result.status == UNKNOWN).sum()):,}; "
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
