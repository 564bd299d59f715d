"""``harstream eval``: HARs against truth.

Two forms:

* ``eval POSITIONS... --truth F.csv --regions F.geojson``: one set of positions against its
  marked places (which got a HAR, transit HARs, areas) and, for the thesis method, the thesis's
  filter and clustering tables (6.3, 6.4);
* ``eval --worlds N``: N random simulated floors, each method on each source, scored against
  the places the robot could have known about (:mod:`harstream.evaluation.worlds`).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from harstream.cli import help_of
from harstream.cli.common import (
    REGION_KEYS,
    add_config_option,
    add_input_options,
    add_run_options,
    config_of,
    options_of,
)
from harstream.engine.regions import RegionsResult
from harstream.engine.values import (
    COUNT,
    FRACTION,
    INTEGER,
    PATH,
    POSITIVE,
    arg,
    names_of,
    numbers_of,
)
from harstream.errors import ParameterError, UsageError
from harstream.evaluation.metrics import (
    Confusion,
    clustering_confusion,
    filter_confusion,
    read_truth,
)
from harstream.evaluation.places import score_places
from harstream.presence.result import PresenceResult
from harstream.sinks.files import json_text
from harstream.sinks.geojson import read_regions

DEFAULT_THETAS = "0.1,0.2,0.3,0.4,0.5"


def register(sub: Any) -> None:
    """Add the subcommand."""
    from harstream.evaluation.worlds import DURATION_S, METHODS, SOURCES
    from harstream.sim.regimes import REGIMES

    p = sub.add_parser(
        "eval",
        help=help_of("eval"),
        description="Score HARs against marked places (found, transit HARs, area), with the "
        "thesis's filter table (6.3) and clustering table (6.4) for --method thesis; or, "
        "with --worlds N, simulate N random floors and score every method on each.",
    )
    add_input_options(p, required=False)
    p.add_argument("--truth", type=arg(PATH), metavar="F.csv", help="CSV with a 'truth' column")
    p.add_argument(
        "--regions",
        type=arg(PATH),
        metavar="F.geojson",
        help="marked places (Polygons; kind 'har' or 'passing')",
    )
    p.add_argument(
        "--thetas",
        type=arg(numbers_of(FRACTION)),
        default=DEFAULT_THETAS,
        help=f"theta sweep ({DEFAULT_THETAS})",
    )
    p.add_argument("--json", action="store_true", help="print the results as JSON")
    w = p.add_argument_group("simulated worlds")
    w.add_argument("--worlds", type=arg(COUNT), metavar="N", help="simulate N random floors")
    w.add_argument("--seed", type=arg(INTEGER), default=0, help="first world's seed (0)")
    w.add_argument(
        "--duration",
        type=arg(POSITIVE),
        default=DURATION_S,
        help=f"seconds per world ({DURATION_S:g})",
    )
    w.add_argument(
        "--sources",
        type=arg(names_of(SOURCES)),
        default=SOURCES,
        help=f"comma-separated, of: {', '.join(SOURCES)} (both)",
    )
    w.add_argument(
        "--methods",
        type=arg(names_of(METHODS)),
        default=tuple(METHODS),
        help=f"comma-separated, of: {', '.join(METHODS)} (all)",
    )
    w.add_argument(
        "--regime",
        type=arg(names_of((*REGIMES, "all"))),
        default=("default",),
        metavar="NAME|all",
        help="what each world pins, comma-separated, or all: one row per regime per source "
        f"and method; of: {', '.join(REGIMES)} (default)",
    )
    w.add_argument(
        "--forecast",
        action="store_true",
        help="weeks of patrols instead: each HAR's forecast of the last week against the "
        "schedules (per place kind: FreMEn, day profiles and both baselines)",
    )
    w.add_argument(
        "--days", type=arg(COUNT), default=21, help="with --forecast: days per world (21)"
    )
    w.add_argument(
        "--fit-days",
        type=arg(COUNT),
        default=14,
        help="with --forecast: the first days fitted, the rest forecast (14)",
    )
    w.add_argument("--jobs", type=arg(COUNT), help="worker processes (default: 2 or the cores)")
    w.add_argument(
        "--keep", type=arg(PATH), metavar="DIR", help="keep (and reuse) the worlds' bags here"
    )
    add_run_options(p, REGION_KEYS)
    add_config_option(p)  # a run's config: the keys that are not the method's are not used
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run the subcommand."""
    if args.forecast:
        if not args.worlds:
            raise UsageError("--forecast needs --worlds N")
        return run_forecasts(args)
    if args.worlds:
        return run_worlds(args)
    if not args.positions or args.regions is None:
        raise ParameterError("eval needs POSITIONS and --regions (or --worlds N)")
    from harstream.cli.regions import regions_of

    result = regions_of(args)
    places = [
        {"name": name, "kind": kind, "polygon": poly.tolist()}
        for kind in ("har", "passing")
        for name, poly in read_regions(args.regions, kinds=(kind,))
    ]
    score = score_places(result.hars, places)
    tables: dict[str, Any] = {
        "method": "presence" if isinstance(result, PresenceResult) else "thesis",
        "places": score.as_dict(),
    }
    if isinstance(result, RegionsResult):
        if args.truth is None:
            raise ParameterError("the thesis's tables need --truth F.csv")
        thetas = list(args.thetas)
        truth = read_truth(args.truth, len(result.obs))
        tables.update(evaluate(result, truth, read_regions(args.regions), thetas))
    else:
        tables["clustering"] = _presence_clustering(result, read_regions(args.regions))
    print(json_text(tables) if args.json else format_tables(tables) + "\n", end="")
    return 0


def run_worlds(args: argparse.Namespace) -> int:
    """``eval --worlds N``."""
    from harstream.evaluation.worlds import (
        default_jobs,
        evaluate_worlds,
        format_summary,
        method_configs,
        summarise,
    )
    from harstream.sim.regimes import REGIMES

    def progress(done: int, total: int) -> None:
        sys.stderr.write(f"harstream eval: {done}/{total} worlds\n")

    regimes = tuple(REGIMES) if "all" in args.regime else tuple(dict.fromkeys(args.regime))
    try:  # the method options given apply to every world's runs
        configs = method_configs(options_of(args))
    except ParameterError as err:
        raise UsageError(str(err)) from err

    runs = evaluate_worlds(
        args.worlds,
        args.seed,
        args.duration,
        args.sources,
        args.methods,
        args.keep,
        args.jobs or default_jobs(),
        progress,
        regimes,
        configs,
    )
    rows = summarise(runs)
    if args.json:
        detail = [
            {
                "seed": r.seed,
                "regime": r.regime,
                "source": r.source,
                "method": r.method,
                **r.score.as_dict(),
            }
            for r in runs
        ]
        print(json_text({"summary": rows, "runs": detail}), end="")
        return 0
    last = args.seed + args.worlds - 1
    print(
        f"{args.worlds} random floors, seeds {args.seed}..{last}, {args.duration:g} s each, "
        f"regimes: {', '.join(regimes)} (the presence defaults were tuned on seeds >= 1000)"
    )
    print(format_summary(rows))
    return 0


def run_forecasts(args: argparse.Namespace) -> int:
    """``eval --forecast --worlds N``."""
    import tempfile
    from dataclasses import asdict

    from harstream.evaluation.forecasts import (
        evaluate_forecasts,
        format_forecasts,
        summarise_forecasts,
    )
    from harstream.evaluation.worlds import default_jobs

    if args.fit_days >= args.days:
        raise UsageError(f"--fit-days ({args.fit_days}) must be less than --days ({args.days})")
    cfg = config_of(args)
    if cfg.method != "presence":
        raise UsageError("--forecast needs the presence method")

    def progress(done: int, total: int) -> None:
        sys.stderr.write(f"harstream eval: {done}/{total} worlds\n")

    with tempfile.TemporaryDirectory(prefix="harstream-weeks-") as tmp:
        scores = evaluate_forecasts(
            args.worlds,
            args.seed,
            args.keep or Path(tmp),
            args.days,
            args.fit_days,
            cfg.presence,
            args.jobs or default_jobs(),
            progress,
        )
    rows = summarise_forecasts(scores)
    if args.json:
        print(json_text({"summary": rows, "places": [asdict(s) for s in scores]}), end="")
        return 0
    last = args.seed + args.worlds - 1
    print(
        f"{args.worlds} simulated floors, seeds {args.seed}..{last}, {args.days} days each: "
        f"HARs found on the first {args.fit_days}, each forecast on every bin of the rest "
        "against who was there (Brier / AUC; 'beats both': FreMEn's Brier under the mean's "
        "and the week-before's)"
    )
    print(format_forecasts(rows))
    return 0


def evaluate(
    result: RegionsResult, truth: np.ndarray, regions: list[Any], thetas: list[float]
) -> dict[str, Any]:
    """The thesis's two tables as plain data."""
    sweep = filter_confusion(result.density, truth, thetas, peak=result.peak)
    kept = result.kept
    clus = clustering_confusion(result.obs.xy[kept], result.cluster[kept] >= 0, regions)
    return {
        "filter": [{"theta": th, **c.as_dict()} for th, c in sweep],
        "clustering": {
            "theta": float(result.params.theta),
            "eps": result.eps,
            "n_regions": len(regions),
            **clus.as_dict(),
        },
    }


def _presence_clustering(result: PresenceResult, regions: list[Any]) -> dict[str, Any]:
    """Table 6.4's counts over the dwell positions: in a HAR vs inside a marked place."""
    dwell = result.status == "dwell"
    c = clustering_confusion(result.obs.xy[dwell], result.cluster[dwell] >= 0, regions)
    return {"n_regions": len(regions), "over": "dwell positions", **c.as_dict()}


def _pct(v: float) -> str:
    return "   n/a" if math.isnan(v) else f"{100 * v:5.1f}%"


def format_tables(tables: dict[str, Any]) -> str:
    """The tables as text."""
    pl = tables["places"]
    ratios = ", ".join(f"{r:.2f}" for r in pl["area_ratios"]) or "-"
    out = [
        f"Marked places ({tables['method']}): {pl['found']} of {pl['must']} have a HAR "
        f"(missed: {', '.join(pl['missed']) or 'none'}); transit HARs {pl['transit_hars']}, "
        f"HARs elsewhere {pl['elsewhere_hars']}; area / marked area: {ratios}",
    ]
    if "filter" in tables:
        out += [
            "",
            "Density filter (thesis Table 6.3)",
            "theta      TP      FP      TN      FN  recall  fall-out  precision",
        ]
        for row in tables["filter"]:
            c = Confusion(row["tp"], row["fp"], row["tn"], row["fn"])
            out.append(
                f"{row['theta']:5.2f} {c.tp:7d} {c.fp:7d} {c.tn:7d} {c.fn:7d}  {_pct(c.recall)}"
                f"    {_pct(c.fallout)}     {_pct(c.precision)}"
            )
    cl = tables["clustering"]
    c = Confusion(cl["tp"], cl["fp"], cl["tn"], cl["fn"])
    if "theta" in cl:
        title = (
            f"Clustering (thesis Table 6.4): theta {cl['theta']:g}, eps {cl['eps']:.4g} m, "
            f"{cl['n_regions']} marked regions, over the kept positions"
        )
    else:
        title = (
            f"In a HAR vs in a marked place ({cl['n_regions']} places), over the dwell positions"
        )
    out += [
        "",
        title,
        "     TP      FP      TN      FN  precision  recall",
        f"{c.tp:7d} {c.fp:7d} {c.tn:7d} {c.fn:7d}     {_pct(c.precision)}  {_pct(c.recall)}",
    ]
    return "\n".join(out)
