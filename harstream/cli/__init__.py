"""The ``harstream`` command line. Library errors become one line on stderr and exit code 1;
usage errors exit 2; no traceback reaches the user."""

from __future__ import annotations

import argparse
import sys
import warnings
from collections.abc import Sequence

from harstream.errors import HarstreamError


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (no usage dump)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    """The parser with every subcommand."""
    from harstream import __version__
    from harstream.cli import (
        demo,
        detect,
        eval_people,
        evaluate,
        info,
        legs,
        regions,
        report,
        run,
        simulate,
        snapshot,
        watch,
    )

    parser = _Parser(prog="harstream", description="Human Activity Regions from robot recordings.")
    parser.add_argument("--version", action="version", version=f"harstream {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for module in (
        info,
        simulate,
        run,
        detect,
        legs,
        regions,
        evaluate,
        eval_people,
        demo,
        snapshot,
        report,
        watch,
    ):
        module.register(sub)
    return parser


def _warn(message: Warning | str, category: type[Warning], *_: object, **__: object) -> None:
    sys.stderr.write(f"harstream: warning: {message}\n")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    warnings.showwarning = _warn
    try:
        return int(args.run(args) or 0)
    except HarstreamError as err:
        sys.stderr.write(f"harstream {args.command}: error: {err}\n")
        return 1
    except KeyboardInterrupt:
        sys.stderr.write(f"harstream {args.command}: interrupted\n")
        return 130
