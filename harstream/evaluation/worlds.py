"""``harstream eval --worlds N``: simulate N random floors, run each method on each, score them.

Every world is a random floor (:mod:`harstream.sim.layout`) with its own people, traffic and
patrol, written as a real ROS1 bag (laser scans and leg-tracker-style people_msgs positions, TF,
odometry, a map) and streamed through :class:`harstream.engine.stream.Engine` once per source
(``positions``: the people_msgs topic; ``laser``: the scans through the leg detector) and per
method, exactly as ``harstream run`` would. The HARs are scored against the world's marked places
(:mod:`harstream.evaluation.places`), each source against the places its own sensor could see.
The worlds' seeds say which floors they are: the defaults of the presence method were tuned on
seeds 1000 and up (the threshold and dwell share of issue 27 on 1000-1001 under every regime),
so figures from seeds below that are on floors nobody
tuned on. Each world can be run under several regimes (:mod:`harstream.sim.regimes`): the same
floor with one axis pinned, so that a default that works only in one regime shows.
"""

from __future__ import annotations

import json
import math
import os
import warnings
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from harstream.engine.config import RunConfig
from harstream.engine.regions import RegionParams
from harstream.evaluation.places import PlaceScore, score_places

DURATION_S = 1800.0
TUNING_SEEDS = 1000  # the presence defaults were chosen on seeds >= this
SOURCES = ("positions", "laser")
METHODS: dict[str, RunConfig] = {
    "presence": RunConfig(heatmap=False),
    "thesis": RunConfig(method="thesis", heatmap=False),
    "thesis sigma 0.5": RunConfig(method="thesis", regions=RegionParams(sigma=0.5), heatmap=False),
}


@dataclass(frozen=True)
class WorldRun:
    """One method on one source of one world."""

    seed: int
    source: str
    method: str
    score: PlaceScore
    seconds: float
    regime: str = "default"


def _truth_format(path: Path) -> str | None:
    """The format a kept truth file says it has (None: none there, or not readable)."""
    try:
        return str(json.loads(path.read_text()).get("format"))
    except (OSError, ValueError, AttributeError):
        return None


def world_bag(seed: int, duration_s: float, workdir: Path, regime: str = "default") -> Path:
    """The world's recording under ``regime`` in ``workdir`` (simulated once, kept for later
    runs; simulated again when its truth file is from another version of the simulator)."""
    from harstream.sim.recording import TRUTH_FORMAT, simulate_recording, truth_path

    bag = workdir / f"world{seed}-{regime}-{duration_s:g}s.bag"
    if not (bag.exists() and _truth_format(truth_path(bag)) == TRUTH_FORMAT):
        for old in (bag, truth_path(bag)):
            old.unlink(missing_ok=True)
        simulate_recording(
            bag,
            "bag",
            duration_s,
            seed,
            layout="random",
            sensors=("laser", "people"),
            regime=regime,
        )
    return bag


def run_world(
    seed: int,
    duration_s: float,
    workdir: Path,
    sources: tuple[str, ...],
    methods: tuple[str, ...],
    regime: str = "default",
    configs: dict[str, RunConfig] | None = None,
) -> list[WorldRun]:
    """Simulate (or reuse) one world under ``regime`` and score every method on every source
    (each method's config from ``configs``, else METHODS)."""
    from harstream.engine.stream import Engine
    from harstream.sim.recording import truth_path

    bag = world_bag(seed, duration_s, workdir, regime)
    places = json.loads(truth_path(bag).read_text())["places"]
    out = []
    for source in sources:
        for name in methods:
            cfg = replace((configs or METHODS)[name], sources=(source,))
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                result = Engine(cfg).run([bag])
            out.append(
                WorldRun(
                    seed,
                    source,
                    name,
                    score_places(result.regions.hars, places, source),
                    result.stats.seconds,
                    regime,
                )
            )
    return out


def evaluate_worlds(
    n: int,
    first_seed: int = 0,
    duration_s: float = DURATION_S,
    sources: tuple[str, ...] = SOURCES,
    methods: tuple[str, ...] = tuple(METHODS),
    workdir: Path | None = None,
    jobs: int = 1,
    progress: Callable[[int, int], None] | None = None,
    regimes: tuple[str, ...] = ("default",),
    configs: dict[str, RunConfig] | None = None,
) -> list[WorldRun]:
    """Runs of every method on every source of worlds first_seed .. first_seed + n - 1, each
    under every regime (``progress`` counts world-regimes); ``configs``: the methods' configs
    (default METHODS)."""
    import tempfile

    tmp = None
    if workdir is None:
        tmp = tempfile.TemporaryDirectory(prefix="harstream-worlds-")
        workdir = Path(tmp.name)
    workdir.mkdir(parents=True, exist_ok=True)
    work = [(s, r) for r in regimes for s in range(first_seed, first_seed + n)]
    runs: list[WorldRun] = []
    try:
        if jobs <= 1:
            for k, (s, r) in enumerate(work):
                runs += run_world(s, duration_s, workdir, sources, methods, r, configs)
                if progress:
                    progress(k + 1, len(work))
        else:
            with ProcessPoolExecutor(max_workers=jobs) as pool:
                futures = [
                    pool.submit(run_world, s, duration_s, workdir, sources, methods, r, configs)
                    for s, r in work
                ]
                for k, fut in enumerate(futures):
                    runs += fut.result()
                    if progress:
                        progress(k + 1, len(work))
    finally:
        if tmp is not None:
            tmp.cleanup()
    return runs


def method_configs(given: dict[str, Any]) -> dict[str, RunConfig]:
    """METHODS with the method options given (converted values by option key) over each
    method's own: a presence option changes the presence method, a thesis option the thesis
    ones (``method`` itself is what ``--methods`` picks, not an option here)."""
    from harstream.engine.config import build_config, config_options

    given = {k: v for k, v in given.items() if k != "method" and v is not None}
    out = {}
    for name, cfg in METHODS.items():
        mine = {k: v for k, v in config_options(cfg).items() if v is not None}
        out[name] = build_config({**mine, **given})
    return out


def summarise(runs: list[WorldRun]) -> list[dict[str, Any]]:
    """Per (regime, source, method): worlds, must-find places found, worlds without a transit
    HAR, HARs elsewhere, area ratios within a factor 2 and their median, seconds per run."""
    keys = list(dict.fromkeys((r.regime, r.source, r.method) for r in runs))
    rows = []
    for regime, source, method in keys:
        mine = [r for r in runs if (r.regime, r.source, r.method) == (regime, source, method)]
        must = sum(r.score.must for r in mine)
        found = sum(r.score.found for r in mine)
        ratios = [x for r in mine for x in r.score.area_ratios]
        rows.append(
            {
                "regime": regime,
                "source": source,
                "method": method,
                "worlds": len(mine),
                "must_find": must,
                "found": found,
                "found_share": found / must if must else math.nan,
                "worlds_without_transit_har": sum(r.score.transit_hars == 0 for r in mine),
                "transit_hars": sum(r.score.transit_hars for r in mine),
                "elsewhere_hars": sum(r.score.elsewhere_hars for r in mine),
                "gathering_hars": sum(r.score.gathering_hars for r in mine),
                "area_within_2x": (
                    sum(0.5 <= x <= 2.0 for x in ratios) / len(ratios) if ratios else math.nan
                ),
                "area_ratio_median": float(np.median(ratios)) if ratios else math.nan,
                "seconds_per_run": float(np.mean([r.seconds for r in mine])),
            }
        )
    return rows


def format_summary(rows: list[dict[str, Any]]) -> str:
    """The summary as a table."""
    head = (
        "regime          source     method             worlds  must-find found     "
        "no transit HAR  elsewhere  at a group  area within 2x (median)  s/run"
    )
    out = [head]
    for r in rows:
        clean = r["worlds_without_transit_har"]
        out.append(
            f"{r.get('regime', 'default'):<15} "
            f"{r['source']:<10} {r['method']:<18} {r['worlds']:>6}  "
            f"{r['found']:>4}/{r['must_find']:<4} {_pct(r['found_share'])}  "
            f"{clean:>3}/{r['worlds']:<3} {_pct(clean / max(r['worlds'], 1))}  "
            f"{r['elsewhere_hars']:>9}  {r.get('gathering_hars', 0):>10}  "
            f"{_pct(r['area_within_2x'])} ({r['area_ratio_median']:.2f})"
            f"{'':>10}{r['seconds_per_run']:5.1f}"
        )
    return "\n".join(out)


def _pct(v: float) -> str:
    return "  n/a" if math.isnan(v) else f"{100 * v:4.0f}%"


def default_jobs() -> int:
    """Worker processes for the worlds: the cores there are, at most 2 by default."""
    return max(1, min(2, os.cpu_count() or 1))
