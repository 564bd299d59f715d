"""``harstream run``: stream recordings into an ``.rrd``, HARs, a positions table and a summary."""

from __future__ import annotations

import argparse
import contextlib
import sys
import time
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from harstream.cli import help_of
from harstream.cli.common import (
    add_config_option,
    add_run_options,
    config_of,
    har_table,
    presence_rule,
)
from harstream.cli.regions import meta_of, presence_params
from harstream.engine.config import RunConfig, config_options
from harstream.engine.values import PATH, arg
from harstream.errors import HarstreamError, ParameterError
from harstream.presence.result import PresenceResult
from harstream.sinks.geojson import event_json, har_json
from harstream.temporal.cells import series_json

NS = 1_000_000_000


def register(sub: Any) -> None:
    """Add the subcommand."""
    p = sub.add_parser(
        "run",
        help=help_of("run"),
        description="Stream one or more recordings once in bag-time order: detect people "
        "(camera + depth, laser legs, given positions), place them in the map, learn where "
        "they dwell for a large share of the time the robot looks (presence; --method "
        "thesis: filter by density and cluster), update the HARs every --recluster-every s, "
        "and write an .rrd keyed by bag time, HARs as GeoJSON, a positions table and a "
        "summary JSON. Options may also come from --config FILE.toml (same names, '_' for "
        "'-'); flags win.",
    )
    p.add_argument("recordings", nargs="+", type=arg(PATH), metavar="RECORDING")
    p.add_argument(
        "--out", type=arg(PATH), metavar="FILE.rrd", help="default recordings/<name>.rrd"
    )
    add_config_option(p)
    p.add_argument("--hars-out", type=arg(PATH), metavar="F.geojson")
    p.add_argument("--positions-out", type=arg(PATH), metavar="F.csv", help="or F.parquet")
    p.add_argument("--summary-out", type=arg(PATH), metavar="F.json")
    add_run_options(p)
    add_report_options(p)
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(run=run)


def add_report_options(p: argparse.ArgumentParser, default: bool = False) -> None:
    """--report (or --no-report) and --no-snapshots."""
    p.add_argument(
        "--report",
        action=argparse.BooleanOptionalAction,
        default=default,
        help="write <stem>.report.html at the end (harstream report)"
        + (" (default)" if default else ""),
    )
    p.add_argument(
        "--no-snapshots",
        action="store_true",
        help="the report without the viewer's pictures (the plan is drawn anyway)",
    )


def write_review(args: argparse.Namespace, out: dict[str, Path]) -> None:
    """The review report of a finished run, when asked for (see ``harstream report``)."""
    if not args.report:
        return
    from harstream.sinks.report import write_report

    if not args.quiet:
        sys.stderr.write("harstream: writing the review report\n")
    path, done = write_report(out["rrd"], None, out["summary"], not args.no_snapshots)
    for note in done.notes:
        sys.stderr.write(f"harstream: note: {note}\n")
    print(f"report: {path}")


def default_paths(args: argparse.Namespace) -> dict[str, Path]:
    """Where the outputs go: next to ``--out`` or in recordings/ under the first input's name."""
    first = args.recordings[0]
    stem = first.name if first.is_dir() else first.stem
    rrd = args.out or Path("recordings") / f"{stem}.rrd"
    base = rrd.with_suffix("")
    return {
        "rrd": rrd,
        "hars": args.hars_out or base.with_name(base.name + ".hars.geojson"),
        "positions": args.positions_out or base.with_name(base.name + ".positions.csv"),
        "summary": args.summary_out or base.with_name(base.name + ".summary.json"),
    }


class Progress:
    """A progress bar in bag time on stderr (a line per 10 % when stderr is not a terminal)."""

    def __init__(self, quiet: bool) -> None:
        self.quiet = quiet
        self.tty = sys.stderr.isatty()
        self.wall = time.perf_counter()
        self._last_decile = -1

    def __call__(self, now: int, start: int, end: int, n_positions: int) -> None:
        if self.quiet:
            return
        span = max(end - start, 1)
        f = min(max((now - start) / span, 0.0), 1.0)
        wall = time.perf_counter() - self.wall
        text = (
            f"{_clock(now - start)} / {_clock(end - start)} bag time  {f:4.0%}  "
            f"{n_positions:,} positions  {wall:.0f} s"
        )
        if self.tty:
            bar = "#" * int(f * 30)
            sys.stderr.write(f"\r[{bar:<30}] {text}")
            if f >= 1.0:
                sys.stderr.write("\n")
        elif int(f * 10) > self._last_decile:
            self._last_decile = int(f * 10)
            sys.stderr.write(f"harstream run: {text}\n")
        sys.stderr.flush()


def _clock(ns: int) -> str:
    s = max(ns, 0) // NS
    return f"{s // 3600:d}:{s // 60 % 60:02d}:{s % 60:02d}"


def run(args: argparse.Namespace) -> int:
    """Run the subcommand."""
    from harstream.sinks.rerun_sink import RerunSink  # rerun is slow to import

    cfg = config_of(args)
    for path in args.recordings:
        if not path.exists():
            raise ParameterError(f"{path}: no such recording")
    out = default_paths(args)
    result, sink = run_to(args.recordings, cfg, out, Progress(args.quiet), RerunSink)
    print(report(result, out, sink.counts))
    if result.stats.interrupted:
        return 130
    write_review(args, out)
    return 0


def run_to(
    recordings: list[Path],
    cfg: RunConfig,
    out: dict[str, Path],
    progress: Any,
    sink_cls: Any,
    source: Any = None,
    watch: Any = None,
) -> tuple[Any, Any]:
    """Run the engine into a Rerun sink and write the other outputs (also on an early stop);
    ``source``: a message source to read instead of the recordings, ``watch``: its state
    folder, which checkpoints the pass and may hold one to go on from (``harstream watch``)."""
    from harstream.engine.stream import Engine
    from harstream.sinks.files import check_target, json_text, put_in_place, together, write_atomic
    from harstream.sinks.geojson import write_hars
    from harstream.sinks.table import write_positions

    stem = out["rrd"].stem
    for path in out.values():  # refuse a directory or device as a target before any work
        check_target(path)
    sink = sink_cls(out["rrd"], recording_id=f"harstream-{stem}")
    try:
        with recorded_warnings() as said:
            if watch is None:
                engine = Engine(cfg, sink, progress)
            else:  # a resumed watch's summary keeps the warnings shown before it stopped
                said[:0] = watch.warnings_before()
                watch.said = said
                engine = Engine(cfg, sink, progress, watch.checkpoint, watch.positions_path)
            if source is None:
                result = engine.run(recordings)
            else:
                resume = None if watch is None else watch.engine_state(engine)
                result = engine.run_source(source, resume)
        if source is not None:
            recordings = [f.path for f in source.files]
    except HarstreamError as err:  # the run so far stays readable, beside the earlier .rrd
        _close_unfinished(sink)
        raise type(err)(f"{err} (the run so far: {sink.partial})") from err
    except BaseException:
        _close_unfinished(sink)
        raise
    # Ctrl-C included: the engine stops, and what it had is the run's output. Nothing is
    # renamed into place until every output is written (a full disk changes none of them).
    out["rrd"] = sink.path  # a watch in segments: its last one
    try:
        with together():
            sink.close(complete=False)
            put_in_place(sink.partial, out["rrd"], keep=True)
            write_hars(out["hars"], result.regions.hars, meta_of(result.regions))
            write_positions(out["positions"], result.regions)
            doc = summary_json(result, out, cfg, recordings, said)
            if getattr(sink, "segments", None):
                doc["outputs"]["rrd_segments"] = [str(x) for x in [*sink.segments, sink.path]]
            write_atomic(out["summary"], json_text(doc))
    except HarstreamError as err:
        raise type(err)(f"{err}; no output was replaced (the run so far: {sink.partial})") from err
    return result, sink


def _close_unfinished(sink: Any) -> None:
    with contextlib.suppress(HarstreamError):  # the error being raised says more
        sink.close(complete=False)


@contextlib.contextmanager
def recorded_warnings() -> Iterator[list[str]]:
    """The warnings shown inside the block, in order (each still shown as usual)."""
    said: list[str] = []
    shown = warnings.showwarning

    def show(message: Warning | str, *args: Any, **kwargs: Any) -> None:
        said.append(str(message))
        shown(message, *args, **kwargs)

    warnings.showwarning = show
    try:
        yield said
    finally:
        warnings.showwarning = shown


def summary_json(
    result: Any,
    out: dict[str, Path],
    cfg: RunConfig,
    recordings: list[Path] | None = None,
    said: list[str] | None = None,
) -> dict[str, Any]:
    """The run's summary as JSON-ready data: the files read, every run option's value (null:
    the method's default), the method and its parameters, the counts, HARs and events, and
    the warnings shown during the run."""
    r = result.regions
    status, n_status = np.unique(r.status, return_counts=True)
    source, n_source = np.unique(r.obs.source, return_counts=True)
    if isinstance(r, PresenceResult):
        method: dict[str, Any] = {
            "method": "presence",
            "params": presence_params(r),
            "totals": {k: round(v, 3) for k, v in r.totals.items()},
        }
    else:
        p = r.params
        method = {
            "method": "thesis",
            "params": {
                "sigma_m": r.sigma,
                "theta": p.theta,
                "eps_m": r.eps,
                "min_pts": p.min_pts,
                "max_range_m": p.max_range,
                "peak_quantile": p.peak_quantile,
            },
            "peak_density": r.peak,
        }
    return {
        "inputs": [{"path": str(p), "bytes": _size_of(p)} for p in recordings or []],
        "start_ns": result.start_ns,
        "end_ns": result.end_ns,
        "duration_s": (result.end_ns - result.start_ns) / NS,
        "world_frame": result.stats.world_frame,
        "leg_model": result.stats.leg_model,
        "reach_m": result.stats.reach_m,
        "topics": result.topics,
        "options": options_json(cfg),
        **method,
        "positions": len(r.obs),
        "by_status": {str(k): int(v) for k, v in zip(status, n_status, strict=True)},
        "by_source": {str(k): int(v) for k, v in zip(source, n_source, strict=True)},
        "frames": result.stats.frames,
        "scans": result.stats.scans,
        "messages": result.stats.messages,
        "reclusterings": result.stats.reclusterings,
        "hars": [har_json(h) for h in r.hars],
        "series": series_json(getattr(r, "bins", None), r.hars),
        "events": [event_json(e) for e in result.events],
        "wall_s": round(result.stats.seconds, 3),
        "interrupted": result.stats.interrupted,
        "warnings": list(said or []),
        "outputs": {k: str(v) for k, v in out.items()},
    }


def options_json(cfg: RunConfig) -> dict[str, Any]:
    """Every run option's value in ``cfg`` as JSON (paths as text, lists as lists)."""
    return {
        k: str(v) if isinstance(v, Path) else list(v) if isinstance(v, tuple) else v
        for k, v in config_options(cfg).items()
    }


def _size_of(path: Path) -> int:
    """Bytes of a file, or of every file in a folder (a ROS 2 bag)."""
    with contextlib.suppress(OSError):
        if path.is_dir():
            return sum(f.stat().st_size for f in path.rglob("*") if f.is_file())
        return path.stat().st_size
    return 0


def report(result: Any, out: dict[str, Path], counts: dict[str, int], where: bool = True) -> str:
    """The summary a user reads at the end of a run."""
    r = result.regions
    st = result.stats
    bag_s = (result.end_ns - result.start_ns) / NS
    status, n_status = np.unique(r.status, return_counts=True)
    by_status = ", ".join(f"{k} {v:,}" for k, v in zip(status, n_status, strict=True)) or "none"
    source, n_source = np.unique(r.obs.source, return_counts=True)
    by_source = ", ".join(f"{k} {v:,}" for k, v in zip(source, n_source, strict=True)) or "none"
    n_msgs = sum(st.messages.values())
    if isinstance(r, PresenceResult):
        how = f"presence: {presence_rule(r)}"
    else:
        how = (
            f"thesis: sigma {r.sigma:.4g} m, theta {r.params.theta:g}, eps {r.eps:.4g} m, "
            f"MinPts {r.params.min_pts}"
        )
    lines = [
        f"read      {n_msgs:>10,} messages, {bag_s:,.1f} s of bag time in {st.seconds:.1f} s "
        f"({bag_s / max(st.seconds, 1e-9):.1f}x real time, {n_msgs / max(st.seconds, 1e-9):,.0f} "
        "msgs/s)",
        f"perceived {st.frames:>10,} camera frames, {st.scans:,} scans",
        f"positions {len(r.obs):>10,}   by source: {by_source}",
        f"status                by status: {by_status}",
        f"HARs      {len(r.hars):>10,}   {how}; {st.reclusterings} re-clusterings",
    ]
    lines += har_table(r.hars)
    if st.interrupted:
        lines.append("interrupted: the outputs hold what was read until then")
    logged = ", ".join(f"{k} {v:,}" for k, v in sorted(counts.items()))
    lines += [f"wrote {out['hars']}, {out['positions']}, {out['summary']}", f"logged {logged}"]
    if where:
        lines.append(f"recording: {out['rrd']}   (open it with: rerun {out['rrd']})")
    return "\n".join(lines)
