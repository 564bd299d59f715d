"""``harstream eval --forecast --worlds N``: weeks of simulated patrols, each HAR's forecast of
the last week scored against the schedule that made it.

Every world is a random floor whose places follow weekly schedules (:mod:`harstream.sim.weeks`),
``days`` long (21), written as a position file with the robot's position. harstream finds the
HARs on the first ``fit_days`` (14) exactly as ``harstream forecast --train-until`` does, fits
each one's models there and forecasts every bin of the rest. A HAR whose centroid lies in a
place's marked square is that place's; its forecast is scored on **every** bin after the fit,
watched or not, against whether someone was there (the simulator's drawn state): a forecast
must say what happens in the hours nobody watched as well. Beside FreMEn, the day profiles and
the two baselines (the mean; the same bin a week before, where that one was watched).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from harstream.geometry.polygon import contains
from harstream.presence.params import PresenceParams
from harstream.sim.schedule import DAY
from harstream.sim.weeks import TRUTH_FORMAT, simulate_weeks
from harstream.temporal.forecast import METHODS, forecast_place
from harstream.temporal.scores import auc, brier

DAYS = 21
FIT_DAYS = 14
SCHEDULED = ("desk", "meeting", "lunch")  # kinds with a schedule to find (irregular: none)


@dataclass(frozen=True)
class PlaceForecastScore:
    """One place of one world: found as a HAR or not, and its forecast's scores (NaN if not)."""

    seed: int
    place: str
    kind: str
    found: bool
    brier: dict[str, float]
    auc: dict[str, float]
    regime: dict[str, str] = field(default_factory=dict)  # what the world drew: see REGIMES


REGIMES = ("week", "patrols")  # a desk's working week; the robot's patrols a day


def world_csv(seed: int, days: int, workdir: Path) -> Path:
    """The world's position file in ``workdir`` (simulated once, kept for later runs)."""
    path = workdir / f"weeks{seed}-{days}d.csv"
    truth = Path(f"{path}.truth.json")
    try:
        fresh = json.loads(truth.read_text()).get("format") == TRUTH_FORMAT and path.exists()
    except (OSError, ValueError):
        fresh = False
    if not fresh:
        simulate_weeks(path, days, seed)
    return path


def score_world(
    seed: int, days: int, fit_days: int, workdir: Path, params: PresenceParams
) -> list[PlaceForecastScore]:
    """Simulate (or reuse) one world, forecast its HARs, score every place."""
    from harstream.presence.batch import hars_before
    from harstream.sources.positions import read_positions

    path = world_csv(seed, days, workdir)
    truth = json.loads(Path(f"{path}.truth.json").read_text())
    obs, track = read_positions(path, "csv")
    until = truth["epoch_ns"] + fit_days * DAY
    end = truth["epoch_ns"] + days * DAY
    hars, bins = hars_before(obs, params, until, None, track)
    bin_ns = int(truth["bin_ns"])
    patrols = int(truth["deployment"]["patrols_per_day"])
    out = []
    claimed: set[int] = set()
    for place in truth["places"]:
        poly = np.array(place["polygon"])
        mine = [h for h in hars if h.id not in claimed and contains(poly, h.centroid[None, :])[0]]
        regime = {"week": _week(place), "patrols": _patrols(patrols)}
        if not mine:
            nan = dict.fromkeys(METHODS, float("nan"))
            out.append(
                PlaceForecastScore(seed, place["name"], place["kind"], False, nan, nan, regime)
            )
            continue
        har = max(mine, key=lambda h: h.dwell_s)
        claimed.add(har.id)
        f = forecast_place(bins.series(har.polygon).rebin(bin_ns), until, end)
        state = np.zeros(days * DAY // bin_ns)
        state[place["occupied"]] = 1.0
        first = truth["epoch_ns"] // bin_ns
        idx = f.starts_ns // bin_ns - first
        test = (f.starts_ns >= until) & (idx >= 0) & (idx < len(state))
        y = state[idx[test]]
        forecasts = {"fremen": f.p, **f.others}
        out.append(
            PlaceForecastScore(
                seed,
                place["name"],
                place["kind"],
                True,
                {m: brier(forecasts[m][test], y) for m in METHODS},
                {m: auc(forecasts[m][test], y) for m in METHODS},
                regime,
            )
        )
    return out


def _week(place: dict[str, Any]) -> str:
    """A desk's working week as the simulator drew it (other kinds: none)."""
    if place["kind"] != "desk":
        return ""
    days = sorted({d for b in place["schedule"]["blocks"] for d in b["days"]})
    return {(0, 1, 2, 3, 4): "desk Mon-Fri", (1, 2, 3, 4, 5): "desk Tue-Sat"}.get(
        tuple(days), "desk part-time"
    )


def _patrols(per_day: int) -> str:
    return "2-4 patrols" if per_day <= 4 else "5-8 patrols" if per_day <= 8 else "9-12 patrols"


def evaluate_forecasts(
    n: int,
    first_seed: int,
    workdir: Path,
    days: int = DAYS,
    fit_days: int = FIT_DAYS,
    params: PresenceParams | None = None,
    jobs: int = 1,
    progress: Callable[[int, int], None] | None = None,
) -> list[PlaceForecastScore]:
    """Every place of worlds first_seed .. first_seed + n - 1 (in seed order)."""
    workdir.mkdir(parents=True, exist_ok=True)
    params = params or PresenceParams()
    seeds = list(range(first_seed, first_seed + n))
    out: list[PlaceForecastScore] = []
    if jobs <= 1:
        for k, s in enumerate(seeds):
            out += score_world(s, days, fit_days, workdir, params)
            if progress:
                progress(k + 1, n)
        return out
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        futures = [pool.submit(score_world, s, days, fit_days, workdir, params) for s in seeds]
        for k, fut in enumerate(futures):
            out += fut.result()
            if progress:
                progress(k + 1, n)
    return out


def summarise_forecasts(scores: list[PlaceForecastScore]) -> list[dict[str, Any]]:
    """One row per place kind (and ``scheduled``: desk, meeting, lunch together), then the
    scheduled places by what the worlds drew (a desk's week; patrols a day): places, found,
    the share of found ones where FreMEn's Brier beats both baselines, and each method's mean
    Brier and AUC."""
    rows = []
    kinds = sorted({s.kind for s in scores}, key=lambda k: (k not in SCHEDULED, k))
    groups = [(k, [s for s in scores if s.kind == k]) for k in kinds]
    scheduled = [s for s in scores if s.kind in SCHEDULED]
    groups.append(("scheduled", scheduled))
    for key in REGIMES:
        names = sorted({s.regime.get(key, "") for s in scheduled} - {""}, key=_regime_order)
        groups += [(n, [s for s in scheduled if s.regime.get(key) == n]) for n in names]
    for name, group in groups:
        found = [s for s in group if s.found]
        wins = [s.brier["fremen"] < min(s.brier["mean"], s.brier["week"]) for s in found]
        rows.append(
            {
                "kind": name,
                "places": len(group),
                "found": len(found),
                "fremen_beats_baselines": float(np.mean(wins)) if wins else float("nan"),
                "brier": {m: _mean([s.brier[m] for s in found]) for m in METHODS},
                "auc": {m: _mean([s.auc[m] for s in found]) for m in METHODS},
            }
        )
    return rows


def _regime_order(name: str) -> tuple[int, str]:
    order = ("desk Mon-Fri", "desk part-time", "desk Tue-Sat", "2-4", "5-8", "9-12")
    return next((k for k, o in enumerate(order) if name.startswith(o)), len(order)), name


def _mean(values: list[float]) -> float:
    v = np.array(values, np.float64)
    v = v[np.isfinite(v)]
    return float(v.mean()) if len(v) else float("nan")


def format_forecasts(rows: list[dict[str, Any]]) -> str:
    """The summary as a table."""
    head = f"{'kind':<14} {'found':>9} {'beats both':>10}   " + "  ".join(
        f"{m + ' B/AUC':>13}" for m in METHODS
    )
    lines = [head]
    for r in rows:
        share = r["fremen_beats_baselines"]
        cells = "  ".join(
            f"{r['brier'][m]:>6.3f}/{r['auc'][m]:>5.2f}".rjust(13) if r["found"] else f"{'-':>13}"
            for m in METHODS
        )
        lines.append(
            f"{r['kind']:<14} {r['found']:>4}/{r['places']:<4} "
            f"{'-' if share != share else f'{share:.0%}':>10}   {cells}"
        )
    return "\n".join(lines)
