"""``harstream snapshot``: PNG pictures of a recording at chosen moments (headless viewer)."""

from __future__ import annotations

import argparse
import re
from pathlib import Path
from typing import Any

from harstream.cli import help_of
from harstream.engine.values import PATH, TEXT, Kind, arg


def register(sub: Any) -> None:
    """Add the subcommand."""
    p = sub.add_parser(
        "snapshot",
        help=help_of("snapshot"),
        description="Open a recording in a headless Rerun viewer and save a picture of the "
        "whole viewer at each moment (seconds from the start, M:SS, or end).",
    )
    p.add_argument("recording", type=arg(PATH), metavar="RECORDING.rrd")
    p.add_argument(
        "--at",
        nargs="+",
        type=arg(MOMENT),
        required=True,
        metavar="T",
        help="moments: 95, 1:35, end",
    )
    p.add_argument(
        "--out", type=arg(PATH), default=Path("."), metavar="DIR", help="where (default .)"
    )
    p.add_argument(
        "--size", type=arg(SIZE), metavar="WxH", help="scale each whole-viewer picture to W x H"
    )
    p.add_argument(
        "--view",
        type=arg(TEXT),
        action="append",
        default=[],
        metavar="NAME",
        help="also a picture of this view alone, as the viewer titles it: 'map (top-down)', "
        "camera, HARs, legend… (repeatable)",
    )
    p.set_defaults(run=run)


def _size(value: Any) -> tuple[int, int]:
    m = re.fullmatch(r"(\d+)x(\d+)", str(value).strip().lower())
    if not m or not 0 < int(m.group(1)) <= 8192 or not 0 < int(m.group(2)) <= 8192:
        raise ValueError(value)
    return int(m.group(1)), int(m.group(2))


def _moment(value: Any) -> str:
    from harstream.sinks.snapshot import parse_moment

    parse_moment(str(value))
    return str(value)


SIZE = Kind("WxH in pixels, e.g. 1280x720", _size)
MOMENT = Kind("seconds from the start, M:SS or end", _moment)


def run(args: argparse.Namespace) -> int:
    from harstream.sinks.snapshot import snapshot

    for png in snapshot(args.recording, args.at, args.out, args.size, args.view):
        print(f"wrote {png}")
    return 0
