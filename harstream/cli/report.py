"""``harstream report``: one self-contained HTML file a reviewer can read."""

from __future__ import annotations

import argparse
from typing import Any

from harstream.cli import help_of
from harstream.engine.values import PATH, TIMEZONE, arg
from harstream.errors import SinkError


def register(sub: Any) -> None:
    """Add the subcommand."""
    p = sub.add_parser(
        "report",
        help=help_of("report"),
        description="Write one HTML file (pictures embedded, no network) from a run's outputs "
        "beside its .rrd (<stem>.summary.json, .hars.geojson, the positions table): what was "
        "read, the method and parameters, the HARs, a plan of them over the map and heatmap, "
        "viewer snapshots at the end and when each HAR appeared (where a viewer can start), "
        "each HAR's presence over time, when each HAR is used (weekday by hour, observed beside "
        "forecast, for runs a day long or more), counts by status and source, events and "
        "warnings.",
    )
    p.add_argument(
        "recording",
        type=arg(PATH),
        metavar="RECORDING.rrd",
        help="a run's .rrd, or a watch's output folder (its newest segment, its summary.json; "
        "the report: FOLDER/report.html)",
    )
    p.add_argument("--out", type=arg(PATH), metavar="F.html", help="default <stem>.report.html")
    p.add_argument(
        "--summary", type=arg(PATH), metavar="F.json", help="default <stem>.summary.json"
    )
    p.add_argument(
        "--no-snapshots", action="store_true", help="no viewer pictures (the plan is drawn anyway)"
    )
    p.add_argument(
        "--timezone",
        type=arg(TIMEZONE),
        metavar="ZONE",
        help="local hours and weekdays of the week pictures: a zone name (Europe/Berlin) or "
        "an offset (UTC+9, -05:00); default: UTC for the pictures, and each HAR's quietest time "
        "starts the forecast's days",
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run the subcommand."""
    from harstream.sinks.report import write_report

    rrd, out, summary = args.recording, args.out, args.summary
    if rrd.is_dir():  # a watch's outputs: its last segment and the watch's own summary
        segments = sorted(rrd.glob("*.rrd"))
        if not segments:
            raise SinkError(f"{rrd}: a folder with no .rrd (a watch's output folder has them)")
        rrd, out = segments[-1], out or rrd / "report.html"
        summary = summary or args.recording / "summary.json"
    path, done = write_report(rrd, out, summary, not args.no_snapshots, args.timezone)
    for note in done.notes:
        print(f"harstream report: note: {note}")
    print(f"wrote {path}")
    return 0
