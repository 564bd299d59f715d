"""``harstream watch``: follow recordings as they are written; resume after a crash."""

from __future__ import annotations

import argparse
import signal
import sys
import time
from pathlib import Path
from typing import Any

from harstream.cli import help_of
from harstream.cli.common import add_config_option, add_run_options
from harstream.engine.values import DURATION, NON_NEGATIVE, PATH, POSITIVE, Kind, arg, number
from harstream.errors import ParameterError, SourceError

NS = 1_000_000_000


def _segment(value: Any) -> float | None:
    return None if str(value).strip().lower() in ("none", "0") else DURATION(value)


SEGMENT = Kind("a duration (30m, 1h, 1d) or 'none'", _segment)
PORT = number(at_least=1, at_most=65535, integer=True)
_VIEWER_SCHEMES = ("rerun+http://", "rerun+https://", "rerun://")


def _viewer_url(value: Any) -> str:
    text = str(value).strip()
    if not text.startswith(_VIEWER_SCHEMES):
        raise ValueError(value)
    return text


VIEWER_URL = Kind("a viewer's URL, like rerun+http://127.0.0.1:9876/proxy", _viewer_url)


def register(sub: Any) -> None:
    """Add the subcommand."""
    p = sub.add_parser(
        "watch",
        help=help_of("watch"),
        description="Read recordings as they are written: files given, and the bags, .mcap "
        "files and ROS2 bag folders that appear in the folders given, one after the other in "
        "name order, each followed as it grows. The HARs so far are rewritten to "
        "OUT/hars.geojson and OUT/summary.json at every re-clustering; at the end (after "
        "--idle-exit seconds without new data, or on SIGINT/SIGTERM) everything is written "
        "as harstream run writes it, the .rrd as a file per hour of bag time, each named by "
        "its UTC start. --state "
        "DIR keeps where the watch stands (a snapshot of it every few seconds); started again "
        "on it after a crash, the watch goes on from there (the recordings done are not read "
        "again) and ends with the same HARs as one pass.",
    )
    p.add_argument("paths", nargs="+", type=arg(PATH), metavar="PATH")
    p.add_argument("--state", type=arg(PATH), required=True, metavar="DIR")
    p.add_argument("--out-dir", type=arg(PATH), metavar="D", help="default: the --state folder")
    p.add_argument(
        "--idle-exit", type=arg(NON_NEGATIVE), metavar="S", help="end after S s without new data"
    )
    p.add_argument(
        "--poll", type=arg(POSITIVE), default=0.5, metavar="S", help="seconds between looks (0.5)"
    )
    live = p.add_mutually_exclusive_group()
    live.add_argument(
        "--connect",
        type=arg(VIEWER_URL),
        metavar="URL",
        help="stream into a running viewer too (rerun+http://HOST:PORT/proxy; a viewer "
        "started with rerun --port PORT listens there)",
    )
    live.add_argument(
        "--serve",
        type=arg(PORT),
        nargs="?",
        const=9876,
        metavar="PORT",
        help="serve the stream on 127.0.0.1:PORT (9876) for viewers to connect to",
    )
    p.add_argument(
        "--segment",
        type=arg(SEGMENT),
        default=3600.0,
        metavar="DURATION",
        help="write the .rrd in segments of this much bag time, one file each (default 1h: "
        "a file a viewer opens whole, and memory that does not grow with the watch; "
        "'none': one file)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    add_config_option(p)
    add_run_options(p)
    p.set_defaults(run=run)


class _Stop:
    """Set by SIGINT / SIGTERM: the watch ends and writes everything."""

    def __init__(self) -> None:
        self.asked = False

    def __call__(self) -> bool:
        return self.asked

    def ask(self, signum: int, frame: Any) -> None:
        self.asked = True


class WatchProgress:
    """A line on stderr every 10 s of wall time: bag time reached, positions, HARs so far."""

    def __init__(self, quiet: bool) -> None:
        self.quiet, self.next = quiet, 0.0

    def __call__(self, now: int, start: int, end: int, n_positions: int) -> None:
        if self.quiet or time.monotonic() < self.next:
            return
        self.next = time.monotonic() + 10.0
        s = max(now - start, 0) // NS
        sys.stderr.write(
            f"harstream watch: {s // 3600:d}:{s // 60 % 60:02d}:{s % 60:02d} of bag time, "
            f"{n_positions:,} positions\n"
        )


def _live(args: argparse.Namespace) -> list[Any]:
    """The Rerun sinks the watch streams to besides its file (a line saying where)."""
    import rerun as rr

    if args.connect:
        sys.stderr.write(f"harstream watch: streaming to the viewer at {args.connect}\n")
        return [rr.GrpcSink(args.connect)]
    if args.serve is not None:
        try:
            server = rr.GrpcServerSink(bind_ip="127.0.0.1", port=args.serve)
        except (OSError, RuntimeError, ValueError) as err:
            raise ParameterError(f"--serve {args.serve}: cannot listen there ({err})") from err
        sys.stderr.write(f"harstream watch: a viewer connects with: rerun --connect {server.uri}\n")
        return [server]
    return []


def run(args: argparse.Namespace) -> int:
    """Run the subcommand."""
    from harstream.cli.common import config_of
    from harstream.cli.run import report
    from harstream.sinks.progressive import ProgressiveSink, segment_name
    from harstream.sinks.watch_state import WatchState
    from harstream.sources.follow import Follower, check_paths

    cfg = config_of(args)
    check_paths(args.paths)
    stop = _Stop()
    follower = Follower(args.paths, args.poll, args.idle_exit, stop)
    state = WatchState(args.state, cfg, follower)
    note = state.resumed()
    if note:
        sys.stderr.write(f"harstream watch: {note}\n")
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, stop.ask)
    resumed = state.sink_state()  # None: a fresh start, or a replay
    if state.head is None and not follower.prime():
        raise SourceError("no recording arrived" + ("" if stop() else f" in {args.idle_exit:g} s"))
    out_dir: Path = args.out_dir or args.state
    start = int(follower.start_ns or 0)
    first = segment_name(start)
    kept: list[Path] = []
    if resumed is not None:
        assert state.head is not None
        first = ProgressiveSink.resume_name(resumed, int(state.head["t_ns"]))
        kept = keep_partials(out_dir, first)
    out = {
        "rrd": out_dir / f"{first}.rrd",
        "hars": out_dir / "hars.geojson",
        "positions": out_dir / "positions.csv",
        "summary": out_dir / "summary.json",
    }

    live = _live(args)

    segment = None if args.segment is None else (start, round(args.segment * NS))

    def sink(path: Path, recording_id: str) -> ProgressiveSink:
        meta = {"method": cfg.method}
        made = ProgressiveSink(
            path, out["hars"], out["summary"], meta, recording_id, live, segment, state.reached()
        )
        if resumed is not None:
            made.resume(resumed)
            made.segments = sorted({*made.segments, *kept} - {path})
        return made

    from harstream.cli.run import run_to

    result, made = run_to([], cfg, out, WatchProgress(args.quiet), sink, follower, state)
    state.write(result.end_ns, finished=True)
    print(report(result, out, made.counts))
    return 0


def keep_partials(out_dir: Path, first: str) -> list[Path]:
    """The segment files a killed watch left unfinished (``NAME.rrd.partial``): kept as
    ``NAME.rrd`` with what they hold, but for the one the resumed watch writes again."""
    from harstream.sinks.files import put_in_place

    kept = []
    for partial in sorted(out_dir.glob("*.rrd.partial")):
        target = partial.with_name(partial.name.removesuffix(".partial"))
        if target.name != f"{first}.rrd":
            put_in_place(partial, target)
            kept.append(target)
    return kept
