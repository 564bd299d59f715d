"""``harstream info``: topics, types, exact counts, time span and roles of recordings."""

from __future__ import annotations

import argparse
import warnings
from pathlib import Path
from typing import Any

from harstream.cli import help_of
from harstream.engine.values import PATH, arg
from harstream.sinks.files import json_text
from harstream.sources.recording import Recording


def register(sub: Any) -> None:
    """Add the subcommand."""
    p = sub.add_parser(
        "info",
        help=help_of("info"),
        description="List what recordings hold (ROS1 .bag, ROS2 bag directories, "
        ".mcap, .db3); damaged files are read as far as they go.",
    )
    p.add_argument("recordings", nargs="+", type=arg(PATH), metavar="RECORDING")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(run=run)


def describe(paths: list[Path]) -> dict[str, Any]:
    """The info document of the SPEC: files, start_ns, end_ns, topics, recovered."""
    with Recording(paths) as rec:
        doc = {
            "files": [str(p) for p in paths],
            "start_ns": rec.start_ns,
            "end_ns": rec.end_ns,
            "topics": [
                {"topic": t.topic, "type": t.msgtype, "count": t.count, "role": t.role}
                for t in rec.topics
            ],
            "recovered": rec.recovered,
        }
        for line in rec.lost:
            warnings.warn(f"recovered what was readable; lost: {line}", stacklevel=2)
    return doc


def run(args: argparse.Namespace) -> int:
    """Run the subcommand."""
    doc = describe(args.recordings)
    if args.json:
        print(json_text(doc), end="")
        return 0
    start, end = _seconds(doc["start_ns"]), _seconds(doc["end_ns"])
    span = (doc["end_ns"] - doc["start_ns"]) / 1e9
    print(f"files     {', '.join(doc['files'])}")
    print(
        f"time      {start} .. {end} s  ({span:.1f} s)"
        + ("   [recovered]" if doc["recovered"] else "")
    )
    width = max([len(t["topic"]) for t in doc["topics"]] + [5])
    twidth = max([len(t["type"]) for t in doc["topics"]] + [4])
    print(f"{'topic':<{width}}  {'type':<{twidth}}  {'count':>9}  role")
    for t in doc["topics"]:
        print(f"{t['topic']:<{width}}  {t['type']:<{twidth}}  {t['count']:>9,}  {t['role']}")
    return 0


def _seconds(t_ns: int) -> str:
    """Exact decimal seconds of int nanoseconds (numpy is not loaded for two numbers)."""
    sec, frac = divmod(abs(t_ns), 1_000_000_000)
    return f"{'-' if t_ns < 0 else ''}{sec}.{frac:09d}"
