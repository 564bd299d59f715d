"""``harstream batch``: many recordings in parallel on Dask; their grids merged, HARs found once."""

from __future__ import annotations

import argparse
import contextlib
import logging
import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

from harstream.cli import help_of
from harstream.cli.common import add_config_option, add_run_options
from harstream.engine.values import COUNT, PATH, Kind, arg
from harstream.errors import ParameterError

if TYPE_CHECKING:
    from harstream.engine.batch import BatchResult
    from harstream.engine.config import RunConfig

SCHEDULER_ENV = "DASK_SCHEDULER_ADDRESS"
_SCHEMES = ("tcp://", "tls://", "ws://", "wss://")


def _scheduler(value: object) -> str:
    text = str(value).strip()
    if text != "local" and not (text.startswith(_SCHEMES) and len(text) > 6):
        raise ValueError(value)
    return text


SCHEDULER = Kind("'local' or the address of a scheduler (tcp://HOST:PORT)", _scheduler)


def register(sub: Any) -> None:
    """Add the subcommand."""
    p = sub.add_parser(
        "batch",
        help=help_of("batch"),
        description="Run every recording as an independent robot run (perception, tracks, "
        "the presence grids) in parallel on Dask, merge their grids by addition and find "
        "the HARs once: the same HARs whatever the number of workers. Writes "
        "D/<recording>.positions.csv per recording, D/hars.geojson and D/summary.json. "
        "Needs the dask extra (pip install 'harstream[dask]').",
    )
    p.add_argument("recordings", nargs="+", type=arg(PATH), metavar="RECORDING")
    p.add_argument(
        "--scheduler",
        type=arg(SCHEDULER),
        default=None,
        help=f"'local' (a cluster on this machine, the default) or tcp://HOST:PORT of a "
        f"running scheduler (or ${SCHEDULER_ENV})",
    )
    p.add_argument(
        "--workers",
        type=arg(COUNT),
        metavar="N",
        help="local worker processes (default: cores, at most one per recording)",
    )
    p.add_argument(
        "--out-dir",
        type=arg(PATH),
        default=Path("recordings/batch"),
        metavar="D",
        help="default recordings/batch",
    )
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    add_config_option(p)
    add_run_options(p)
    p.set_defaults(run=run)


@contextlib.contextmanager
def client_for(scheduler: str | None, workers: int, quiet: bool) -> Iterator[Any]:
    """A Dask client: of a local cluster of ``workers`` processes (one thread each: the work
    is CPU-bound Python), or of the scheduler at an address."""
    try:
        from distributed import Client, LocalCluster
    except ImportError as err:
        raise ParameterError("harstream batch needs Dask: pip install 'harstream[dask]'") from err
    address = scheduler or os.environ.get(SCHEDULER_ENV) or "local"
    if address == "local":
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=":0",  # a free port (8787 may be taken: no warning then)
            silence_logs=logging.CRITICAL,  # a task's error is reported once, by us
        )
        client = Client(cluster)
    else:
        if not address.startswith(_SCHEMES):
            raise ParameterError(f"--scheduler {address!r}: give 'local' or tcp://HOST:PORT")
        cluster = None
        try:
            client = Client(address, timeout="10s")
        except (OSError, TimeoutError) as err:
            raise ParameterError(f"--scheduler {address}: no scheduler answers ({err})") from err
    if not quiet:
        board = client.dashboard_link if _has_bokeh() else "none (pip install bokeh)"
        n = len(client.scheduler_info().get("workers", {}))
        sys.stderr.write(f"harstream batch: {n} worker(s) at {address}; dashboard: {board}\n")
    try:
        yield client
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _has_bokeh() -> bool:
    import importlib.util

    return importlib.util.find_spec("bokeh") is not None


def run(args: argparse.Namespace) -> int:
    """Run the subcommand."""
    from harstream.cli.common import config_of, har_table
    from harstream.engine.batch import run_batch

    cfg = config_of(args)
    for path in args.recordings:
        if not path.exists():
            raise ParameterError(f"{path}: no such recording")
    workers = args.workers or max(1, min(os.cpu_count() or 1, len(args.recordings)))

    def say(line: str) -> None:
        if not args.quiet:
            sys.stderr.write(f"harstream batch: {line}\n")

    with client_for(args.scheduler, workers, args.quiet) as client:
        result = run_batch(args.recordings, cfg, args.out_dir, client, say)
        n_workers = len(client.scheduler_info().get("workers", {}))
    for run_part in result.runs:
        for line in run_part.warnings:
            sys.stderr.write(f"harstream: warning: {run_part.path}: {line}\n")
    doc = summary_doc(result, cfg, n_workers)
    hars_path, summary_path = write_outputs(result, doc, args.out_dir)
    positions = sum(r.positions for r in result.runs)
    print(
        f"ran       {len(result.runs):>10,} recordings on {n_workers} worker(s) in "
        f"{result.seconds['total']:.1f} s (runs {result.seconds['runs']:.1f} s, regions "
        f"{result.seconds['regions']:.2f} s, tables {result.seconds['tables']:.1f} s)"
    )
    print(f"positions {positions:>10,}")
    print(f"HARs      {len(result.hars):>10,}   from the grids of every recording, merged")
    for line in har_table(result.hars):
        print(line)
    tables = f"{len(result.tables)} positions tables in {args.out_dir}"
    print(f"wrote {hars_path}, {summary_path}, {tables}")
    return 0


def summary_doc(result: BatchResult, cfg: RunConfig, workers: int) -> dict[str, Any]:
    """The summary JSON: every recording's run, the merged method's parameters and totals,
    the HARs, the workers and the time each phase took."""
    from harstream.cli.regions import presence_params
    from harstream.sinks.geojson import event_json, har_json
    from harstream.temporal.cells import series_json

    runs = [
        {
            "path": str(x.path),
            "positions": x.positions,
            "by_status": x.by_status,
            "messages": x.messages,
            "scans": x.scans,
            "frames": x.frames,
            "start_ns": x.start_ns,
            "end_ns": x.end_ns,
            "wall_s": round(x.wall_s, 3),
            "positions_out": str(t),
            "warnings": x.warnings,
        }
        for x, t in zip(result.runs, result.tables, strict=True)
    ]
    from harstream.cli.run import options_json

    return {
        "inputs": [str(x.path) for x in result.runs],
        "options": options_json(cfg),
        "method": cfg.method,
        "params": presence_params(result.model),
        "totals": {k: round(v, 3) for k, v in result.model.totals().items()},
        "runs": runs,
        "positions": sum(x.positions for x in result.runs),
        "hars": [har_json(h) for h in result.hars],
        "series": series_json(result.model.bins, result.hars),
        "events": [event_json(e) for e in result.events],
        "workers": workers,
        "seconds": {k: round(v, 3) for k, v in result.seconds.items()},
    }


def write_outputs(result: BatchResult, doc: dict[str, Any], out_dir: Path) -> tuple[Path, Path]:
    """``D/hars.geojson`` and ``D/summary.json`` (both or neither replaced)."""
    from harstream.sinks.files import json_text, together, write_atomic
    from harstream.sinks.geojson import write_hars

    hars, summary = out_dir / "hars.geojson", out_dir / "summary.json"
    meta = {"method": "presence", **doc["params"], "n_positions": doc["positions"]}
    with together():
        write_hars(hars, result.hars, meta)
        write_atomic(summary, json_text(doc))
    return hars, summary
