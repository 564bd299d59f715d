"""``harstream eval``: the thesis's filter and clustering tables (6.3, 6.4) against truth."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from harstream.cli.common import add_input_options, add_region_options, load_inputs, params_from
from harstream.engine.regions import RegionsResult, find_regions
from harstream.errors import ParameterError
from harstream.evaluation.metrics import (
    Confusion,
    clustering_confusion,
    filter_confusion,
    read_truth,
)
from harstream.sinks.geojson import read_regions

DEFAULT_THETAS = "0.1,0.2,0.3,0.4,0.5"


def register(sub: Any) -> None:
    """Add the subcommand."""
    p = sub.add_parser(
        "eval",
        help="filter and clustering metrics against truth",
        description="Filter TP/FP/TN/FN, recall and fall-out for a sweep of theta "
        "(thesis Table 6.3) and clustering TP/FP/TN/FN, precision "
        "and recall against marked regions (Table 6.4).",
    )
    add_input_options(p)
    p.add_argument(
        "--truth",
        type=Path,
        required=True,
        metavar="F.csv",
        help="CSV with a 'truth' column (1 person, 0 false positive), input order",
    )
    p.add_argument(
        "--regions",
        type=Path,
        required=True,
        metavar="F.geojson",
        help="marked regions (Polygons; features with kind 'passing' are ignored)",
    )
    p.add_argument(
        "--thetas", default=DEFAULT_THETAS, help=f"theta sweep (default {DEFAULT_THETAS})"
    )
    p.add_argument("--json", action="store_true", help="print the tables as JSON")
    add_region_options(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run the subcommand."""
    try:
        thetas = [float(v) for v in args.thetas.split(",") if v.strip()]
    except ValueError as err:
        raise ParameterError(
            f"--thetas must be numbers separated by commas: {args.thetas!r}"
        ) from err
    if not thetas or any(not 0 <= t <= 1 for t in thetas):
        raise ParameterError(f"--thetas must lie in [0, 1]: {args.thetas!r}")
    params = params_from(args)
    obs, occupancy = load_inputs(args)
    truth = read_truth(args.truth, len(obs))
    regions = read_regions(args.regions)
    result = find_regions(obs, params, occupancy)
    tables = evaluate(result, truth, regions, thetas)
    print(json.dumps(tables, indent=1) if args.json else format_tables(tables))
    return 0


def evaluate(
    result: RegionsResult, truth: np.ndarray, regions: list[Any], thetas: list[float]
) -> dict[str, Any]:
    """Both tables as plain data."""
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


def _pct(v: float) -> str:
    return "   n/a" if math.isnan(v) else f"{100 * v:5.1f}%"


def format_tables(tables: dict[str, Any]) -> str:
    """The two tables as text."""
    out = [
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
    out += [
        "",
        f"Clustering (thesis Table 6.4): theta {cl['theta']:g}, eps {cl['eps']:.4g} m, "
        f"{cl['n_regions']} marked regions, over the kept positions",
        "     TP      FP      TN      FN  precision  recall",
        f"{c.tp:7d} {c.fp:7d} {c.tn:7d} {c.fn:7d}     {_pct(c.precision)}  {_pct(c.recall)}",
    ]
    return "\n".join(out)
