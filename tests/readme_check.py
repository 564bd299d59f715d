"""The examples of the README and of docs/, run: every code block with ``$ command`` lines is
executed in a scratch folder and its output compared with the document's, timings aside; and
``docs/commands.md``, the command reference, written from the parsers.

``python -m tests.readme_check`` checks every block (``--fast``: the ones that take seconds, as
``make test`` does); ``--write`` (``make readme``) rewrites the blocks with what the commands
print now, and the command reference. A block the table below does not know is an error: a new
example cannot go unchecked.
"""

from __future__ import annotations

import argparse
import difflib
import os
import re
import shlex
import subprocess
import sys
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
COMMANDS_MD = ROOT / "docs" / "commands.md"
DOCUMENTS = [README, *sorted(p for p in (ROOT / "docs").glob("*.md") if p != COMMANDS_MD)]
SHARED = ROOT.parent / "shared"
TIMING = [  # what changes from run to run: wall time and what is computed from it
    (re.compile(r"in [\d.,]+ s \([\d.,]+x real time, [\d,]+ msgs/s\)"), "in _ s (_x real time)"),
    (re.compile(r"^(seconds\s+)[\d.]+$"), r"\1_"),
    (re.compile(r"(simulated, [\d,]+ messages), [\d.]+ s\)"), r"\1, _ s)"),
    (re.compile(r"^((?:positions|laser|camera) .*%.*\))\s+[\d.]+$"), r"\1 _"),  # eval's s/run
]


@dataclass(frozen=True)
class Block:
    """One code block of commands: the document, where in it, its commands and their output."""

    document: Path
    start: int  # line index of its first line inside the fence
    end: int  # line index of the closing fence
    commands: list[str]
    lines: list[str]  # every line inside the fence, commands included

    @property
    def key(self) -> str:
        return self.commands[0]

    def __str__(self) -> str:
        return self.key[:60]


def _office(sensor: str, name: str) -> Callable[[Path], None]:
    def make(cwd: Path) -> None:
        from tests.engine import office_bag

        office_bag.write(cwd / name, duration=240.0, sensor=sensor)

    return make


def _link_shared_bag(cwd: Path) -> None:
    bag = SHARED / "data/laser/leg_tracker/demo_stationary_simple_environment.bag"
    (cwd / bag.name).symlink_to(bag)


def _simulate(*args: str) -> Callable[[Path], None]:
    def make(cwd: Path) -> None:
        _shell(shlex.join(["harstream", "simulate", *args]), cwd)

    return make


@dataclass(frozen=True)
class Recipe:
    setup: Callable[[Path], None] | None = None
    slow: bool = False  # minutes: make readme only (make test checks that the commands parse)
    shared: bool = False  # needs ../shared/data


RECIPES: dict[str, Recipe] = {
    "harstream demo": Recipe(slow=True),
    "harstream run office_laser.bag --quiet": Recipe(_office("laser", "office_laser.bag")),
    "harstream run floor.bag --quiet": Recipe(
        _simulate("floor.bag", "--layout", "random", "--seed", "7", "--duration", "1800"),
        slow=True,
    ),
    "harstream eval --worlds 20 --seed 2000 --jobs 2": Recipe(slow=True),
    "harstream eval --worlds 30 --regime all --seed 430 --duration 1200 --methods presence": Recipe(
        slow=True
    ),
    "harstream eval --worlds 10 --regime all --seed 420 --duration 1200 --methods presence": Recipe(
        slow=True
    ),
    "harstream eval --worlds 10 --regime all --seed 400 --duration 1200 --methods presence": Recipe(
        slow=True
    ),
    "harstream eval --worlds 10 --regime all --seed 410 --duration 1200 --methods presence": Recipe(
        slow=True
    ),
    "harstream eval-people "
    "../shared/data/laser/leg_tracker_benchmarks/general_tracking_moving_1.bag "
    "--bearings=-80,12": Recipe(shared=True),
    "harstream regions ../shared/data/positions/eth_ucy/students001.txt --hars-out "
    "recordings/students001.hars.geojson --points-out recordings/students001.points.csv": Recipe(
        shared=True
    ),
    "harstream regions ../shared/data/positions/eth_ucy/students001.txt --method thesis --sigma "
    "0.5 --theta 0.4 --eps 1.4 --min-pts 3 --points-out recordings/students001.t.csv": Recipe(
        shared=True
    ),
    "harstream simulate office.csv --format positions --duration 3600": Recipe(),
    "harstream simulate weeks.csv --format positions --days 21 --seed 7": Recipe(slow=True),
    "harstream eval --forecast --worlds 20 --seed 100": Recipe(slow=True),
    "harstream simulate office.bag --duration 60 --seed 1": Recipe(),
    "harstream simulate site.bag --duration 120 --seed 4": Recipe(),
    "head -c 1372874 demo_stationary_simple_environment.bag > half.bag": Recipe(
        _link_shared_bag, shared=True
    ),
    "harstream detect ../shared/data/images/basketball1.png --model "
    "../shared/data/models/yolox_nano/yolox_nano.onnx": Recipe(shared=True),
    "harstream regions nope.csv": Recipe(shared=True),
}


CRASH_MARKS = ("stack backtrace", "panicked at", "Traceback (most recent call last)")


def blocks(document: Path) -> list[Block]:
    """Every fenced block of a document whose first line is a ``$ `` command."""
    lines = document.read_text().split("\n")
    out, k = [], 0
    while k < len(lines):
        if lines[k].startswith("```"):
            end = next(j for j in range(k + 1, len(lines)) if lines[j].startswith("```"))
            body = lines[k + 1 : end]
            if body and body[0].startswith("$ "):
                cmds = [line[2:] for line in body if line.startswith("$ ")]
                out.append(Block(document, k + 1, end, cmds, body))
            k = end
        k += 1
    return out


def _env() -> dict[str, str]:
    env = dict(os.environ, PYTHONUNBUFFERED="1", COLUMNS="100")
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    env["PYTHONPATH"] = f"{ROOT}{os.pathsep}{env.get('PYTHONPATH', '')}"
    return env


def _shell(command: str, cwd: Path) -> str:
    r = subprocess.run(
        ["bash", "-c", command + " 2>&1"],
        cwd=cwd,
        env=_env(),
        capture_output=True,
        text=True,
        timeout=3600,
    )
    return r.stdout


def _progress(line: str) -> bool:
    """Progress lines on stderr (the README leaves them out)."""
    progress = r"harstream (run|demo|eval): .*(\d+ ?%|\d+/\d+ worlds)"
    return "\r" in line or bool(re.match(progress, line))


def run_block(block: Block, scratch: Path) -> list[str]:
    """The block's lines as its commands print them now, in a fresh folder under ``scratch``
    (``recordings/`` inside it, ``../shared`` beside it)."""
    cwd = scratch / "work"
    cwd.mkdir(parents=True)
    (cwd / "recordings").mkdir()
    if SHARED.exists():
        (scratch / "shared").symlink_to(SHARED)
    recipe = RECIPES[block.key]
    if recipe.setup:
        recipe.setup(cwd)
    out: list[str] = []
    for command in block.commands:
        out.append(f"$ {command}")
        printed = _shell(command, cwd).rstrip("\n").split("\n")
        out += [line for line in printed if line and not _progress(line)]
    return out


def normalise(lines: list[str]) -> list[str]:
    out = []
    for line in lines:
        for pattern, repl in TIMING:
            line = pattern.sub(repl, line)
        if line.strip():
            out.append(line.rstrip())
    return out


def check_parses(block: Block) -> list[str]:
    """The block's harstream commands parse with today's flags (for blocks too slow to run)."""
    from harstream.cli import build_parser

    bad = []
    for command in block.commands:
        argv = shlex.split(command)
        if argv[0] != "harstream":
            continue
        try:
            build_parser().parse_args(argv[1:])
        except SystemExit:
            bad.append(command)
    return bad


def every_block() -> list[Block]:
    """The blocks of every document, in order."""
    return [b for doc in DOCUMENTS for b in blocks(doc)]


def command_reference() -> str:
    """docs/commands.md: every command's help, from the parsers (100 columns)."""
    from harstream.cli import COMMANDS, build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    out = [
        "# Commands",
        "",
        "Every command and option, as `harstream COMMAND --help` prints it. Written from the",
        "parsers by `make readme`; a test fails when this file is out of date. Values are",
        "converted once, where they enter: a bad one is one line on stderr and exit code 2. The",
        "run options (`run`, `watch`, `batch`, and the method's on `regions` and `eval`) are also",
        "the keys of a `--config` TOML file, with `_` for `-` (see [usage.md](usage.md)).",
        "",
    ]
    columns = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = "100"  # argparse wraps to the terminal's width
    try:
        for name in COMMANDS:
            help_text = sub.choices[name].format_help().rstrip()
            out += [f"## {name}", "", "```", help_text, "```", ""]
    finally:
        if columns is None:
            del os.environ["COLUMNS"]
        else:
            os.environ["COLUMNS"] = columns
    return "\n".join(out)


def main() -> int:
    p = argparse.ArgumentParser(prog="python -m tests.readme_check", description=__doc__)
    p.add_argument("--write", action="store_true", help="rewrite the blocks and docs/commands.md")
    p.add_argument("--fast", action="store_true", help="skip the blocks that take minutes")
    p.add_argument("--only", metavar="TEXT", help="the blocks whose first command contains TEXT")
    a = p.parse_args()
    if a.write and a.only is None:
        COMMANDS_MD.write_text(command_reference())
    found = every_block()
    texts = {doc: doc.read_text().split("\n") for doc in DOCUMENTS}
    unknown = [b.key for b in found if b.key not in RECIPES]
    if unknown:
        print("blocks without a recipe in tests/readme_check.py:", *unknown, sep="\n  ")
        return 1
    failed = 0
    for b in reversed(found):  # from the end, so that rewriting keeps the earlier indices
        recipe = RECIPES[b.key]
        wanted = a.only is None or a.only in b.key
        if not wanted or (a.fast and recipe.slow) or (recipe.shared and not SHARED.exists()):
            print(f"skipped  {b.key}")
            continue
        with tempfile.TemporaryDirectory(prefix="harstream-readme-") as tmp:
            got = run_block(b, Path(tmp))
        diff = list(difflib.unified_diff(normalise(b.lines), normalise(got), lineterm="", n=1))
        print(f"{'same' if not diff else 'CHANGED'}     {b.key}")
        if diff:
            failed += 1
            print("\n".join(diff[2:]))
            if a.write and any(m in line for line in got for m in CRASH_MARKS):
                print("  not written: the output has a crash in it (a viewer without a graphics")
                print("  adapter? apt-get install mesa-vulkan-drivers)")
            elif a.write:
                texts[b.document][b.start : b.end] = got
    if a.write:
        for doc, lines in texts.items():
            doc.write_text("\n".join(lines))
        return 0
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
