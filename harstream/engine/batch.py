"""Many recordings at once (``harstream batch``): every recording an independent robot run.

1. **Runs** (one task per recording, in parallel): the engine streams the recording with no
   sink — perception, placement, tracks, dwell, the presence grids — and keeps its positions
   (with their statuses and tracks) in a work file. What the regions need comes back: the
   run's grids and counters (:class:`harstream.presence.merge.Part`), small beside the bag.
2. **Regions, once**: the parts' grids are summed in the inputs' order (so the sums, hence the
   HARs, are the same whatever the number of workers or the order they finish in) and the
   merged model's one final update finds the HARs.
3. **Tables** (one task per recording): each run's positions with the rate and HAR of the
   merged regions at their cells, written as ``<stem>.positions.csv``.

Tasks are handed paths and small objects, never a recording's data. ``submit`` is anything
with ``submit(fn, *args) -> future`` and ``gather(futures) -> results`` (a
``distributed.Client``; :class:`Inline` runs them here, in order).
"""

from __future__ import annotations

import contextlib
import os
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from harstream.clustering.hars import Har, HarEvent
from harstream.engine.config import RunConfig
from harstream.errors import HarstreamError, ParameterError
from harstream.observation import Observations
from harstream.presence.merge import Part, merged, part_of
from harstream.presence.model import PresenceModel
from harstream.presence.result import CellTable, PresenceResult

_FIELDS = ("t_ns", "xy", "source", "robot_xy", "score", "status", "track")


@dataclass
class RunPart:
    """One recording's run: its share of the grids and what the summary says of it."""

    path: Path
    part: Part
    work: Path  # the run's positions (npz, no pickles), for the table task
    positions: int
    by_status: dict[str, int]
    messages: dict[str, int]
    scans: int
    frames: int
    start_ns: int
    end_ns: int
    wall_s: float
    warnings: list[str] = field(default_factory=list)


@dataclass
class BatchResult:
    """The HARs of all runs together, the merged model and each run's part."""

    hars: list[Har]
    events: list[HarEvent]
    model: PresenceModel
    runs: list[RunPart]
    tables: list[Path]
    seconds: dict[str, float]


class Inline:
    """Runs tasks at once, in this process (one worker, no cluster)."""

    def submit(self, fn: Callable[..., Any], *args: Any) -> Any:
        return fn(*args)

    def gather(self, futures: Sequence[Any]) -> list[Any]:
        return list(futures)


def run_one(path: Path, cfg: RunConfig, work: Path, threads: int | None = None) -> RunPart:
    """Task 1: stream one recording, keep its positions in ``work``, return its part.
    ``threads``: the models' threads in this process (a worker process is one core: 1)."""
    from harstream.engine.stream import Engine
    from harstream.perception import THREADS_ENV

    if threads is not None:
        os.environ[THREADS_ENV] = str(threads)

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        engine = Engine(cfg)
        assert isinstance(engine.model, PresenceModel)
        engine.model.keep_thinned = True
        try:
            result = engine.run([path])
        except HarstreamError as err:  # which recording, once
            if str(err).startswith(str(path)):
                raise
            raise type(err)(f"{path}: {err}") from err
    said = [str(w.message) for w in caught]
    r = result.regions
    assert isinstance(r, PresenceResult)
    arrays = {
        "t_ns": r.obs.t_ns,
        "xy": r.obs.xy,
        "source": r.obs.source.astype(str),
        "robot_xy": r.obs.robot_xy,
        "score": r.obs.score,
        "status": r.status.astype(str),
        "track": r.track,
    }
    work.parent.mkdir(parents=True, exist_ok=True)
    np.savez(work, **arrays)  # type: ignore[arg-type]
    status, n = np.unique(r.status, return_counts=True)
    return RunPart(
        path,
        part_of(engine.model),
        work,
        len(r.obs),
        {str(k): int(v) for k, v in zip(status, n, strict=True)},
        dict(result.stats.messages),
        result.stats.scans,
        result.stats.frames,
        result.start_ns,
        result.end_ns,
        result.stats.seconds,
        said,
    )


def write_table(work: Path, cells: CellTable, out: Path, cfg: RunConfig) -> Path:
    """Task 3: a run's positions table, with the merged regions' rate and HAR at each."""
    from harstream.sinks.table import write_positions

    with np.load(work, allow_pickle=False) as z:
        a = {k: z[k] for k in _FIELDS}
    obs = Observations(a["t_ns"], a["xy"], a["source"], a["robot_xy"], a["score"])
    rate, har = cells.at_positions(obs.xy, a["status"])
    p = cfg.presence
    result = PresenceResult(
        obs, a["status"], a["track"], rate, har, [], p, float("nan"), "", "", {}
    )
    write_positions(out, result)
    work.unlink(missing_ok=True)
    return out


def table_names(paths: Sequence[Path], out_dir: Path) -> list[Path]:
    """``<stem>.positions.csv`` per recording; stems seen before get ``-2``, ``-3``..."""
    seen: dict[str, int] = {}
    out = []
    for p in paths:
        stem = p.name if p.is_dir() else p.stem
        seen[stem] = seen.get(stem, 0) + 1
        name = stem if seen[stem] == 1 else f"{stem}-{seen[stem]}"
        out.append(out_dir / f"{name}.positions.csv")
    return out


def run_batch(
    paths: Sequence[Path],
    cfg: RunConfig,
    out_dir: Path,
    client: Any = None,
    progress: Callable[[str], None] | None = None,
) -> BatchResult:
    """Run every recording (as tasks of ``client``; None: here, one after the other), find the
    regions of their merged grids, write each run's positions table into ``out_dir``."""
    if cfg.method != "presence":
        raise ParameterError(
            "harstream batch merges the presence method's grids; the thesis method clusters "
            "every position at once: use harstream run for it"
        )
    if not paths:
        raise ParameterError("no recording given")
    client = client or Inline()
    clock = time.perf_counter()
    tables = table_names(paths, out_dir)
    works = [out_dir / ".batch" / f"{t.name}.npz" for t in tables]
    threads = None if isinstance(client, Inline) else 1  # a worker process is one core
    futures = [
        client.submit(run_one, p, cfg, w, threads) for p, w in zip(paths, works, strict=True)
    ]
    runs: list[RunPart] = client.gather(futures)
    ran = time.perf_counter()
    if progress:
        progress(f"ran {len(runs)} recording(s) in {ran - clock:.1f} s; finding the regions")
    model = merged([r.part for r in runs], cfg.presence)
    end = max(r.end_ns for r in runs)
    up = model.update(end, final=True)
    found = time.perf_counter()
    cells = model.cell_table()
    futures = [
        client.submit(write_table, r.work, cells, t, cfg) for r, t in zip(runs, tables, strict=True)
    ]
    written: list[Path] = client.gather(futures)
    with_tables = time.perf_counter()
    with contextlib.suppress(OSError):  # the work files went with their tables
        (out_dir / ".batch").rmdir()
    return BatchResult(
        up.hars,
        list(up.events),
        model,
        runs,
        written,
        {
            "runs": ran - clock,
            "regions": found - ran,
            "tables": with_tables - found,
            "total": with_tables - clock,
        },
    )
