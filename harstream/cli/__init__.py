"""The ``harstream`` command line. Library errors become one line on stderr and exit code 1;
usage errors (a bad flag, a bad value on the command line or in a config file) exit 2; no
traceback reaches the user.

Start-up is paid on every call, so only the command being run is imported: the others are
listed by name and help (``COMMANDS``) and their modules (scipy, onnxruntime, rerun, cv2
behind them) are not loaded."""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import warnings
from collections.abc import Sequence

from harstream.errors import HarstreamError, UsageError

# name -> (module under harstream.cli, one-line help); the order is the listing's
COMMANDS: dict[str, tuple[str, str]] = {
    "info": ("info", "topics, types, counts and time span of recordings"),
    "simulate": ("simulate", "write a simulated office recording with ground truth"),
    "run": ("run", "stream recordings into recordings/<name>.rrd and HARs"),
    "batch": ("batch", "many recordings in parallel on Dask; grids merged, HARs found once"),
    "watch": (
        "watch",
        "follow recordings as they are written (folders too); resume after a crash",
    ),
    "detect": ("detect", "people in images (boxes, pixels)"),
    "train-legs": ("legs", "train the leg classifier, report held-out P/R"),
    "legs": ("legs", "legs and people per scan (laser frame)"),
    "regions": ("regions", "find HARs in position files"),
    "forecast": ("forecast", "when each HAR is used: fit per time bin, forecast, score"),
    "eval": (
        "evaluate",
        "HARs against truth: marked places, the thesis's tables, or simulated worlds",
    ),
    "eval-people": ("eval_people", "people per scan against truth: CLEAR-MOT, recall, precision"),
    "demo": ("demo", "simulate an office bag, run it, write recordings/demo.rrd"),
    "snapshot": ("snapshot", "pictures of a recording at chosen moments"),
    "report": ("report", "a self-contained HTML review of a run"),
}


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (no usage dump)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(2)


def _command_in(argv: Sequence[str]) -> str | None:
    """The subcommand named on a command line (the first word not an option), if known."""
    for word in argv:
        if not word.startswith("-"):
            return word if word in COMMANDS else None
    return None


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The parser. With ``argv``, only the command it names is built in full (the others are
    names and help); without, every command is (for tests and tools that read all options)."""
    from harstream import __version__

    named = list(COMMANDS) if argv is None else [n for n in [_command_in(argv)] if n]
    wanted = {COMMANDS[name][0] for name in named}  # modules (legs.py adds two commands)
    parser = _Parser(prog="harstream", description="Human Activity Regions from robot recordings.")
    parser.add_argument("--version", action="version", version=f"harstream {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    built: set[str] = set()
    for name, (module, help_text) in COMMANDS.items():
        if name in built:
            continue
        if module in wanted:
            importlib.import_module(f"harstream.cli.{module}").register(sub)
            built |= {n for n, (m, _) in COMMANDS.items() if m == module}
        else:
            sub.add_parser(name, help=help_text, add_help=False)
            built.add(name)
    return parser


def help_of(name: str) -> str:
    """A command's one-line help (what ``harstream --help`` lists)."""
    return COMMANDS[name][1]


def _warn(message: Warning | str, category: type[Warning], *_: object, **__: object) -> None:
    sys.stderr.write(f"harstream: warning: {message}\n")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        args = build_parser(argv).parse_args(argv)
    except SystemExit as done:  # --help, --version, or a usage error already said
        return done.code if isinstance(done.code, int) else 0 if done.code is None else 2
    warnings.showwarning = _warn
    try:
        code = int(args.run(args) or 0)
        sys.stdout.flush()  # a closed pipe is found here, not at the interpreter's exit
        return code
    except HarstreamError as err:
        sys.stderr.write(f"harstream {args.command}: error: {err}\n")
        return 2 if isinstance(err, UsageError) else 1
    except KeyboardInterrupt:
        sys.stderr.write(f"harstream {args.command}: interrupted\n")
        return 130
    except BrokenPipeError:  # `harstream info x.bag | head`: the reader has gone, not an error
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
