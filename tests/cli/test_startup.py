"""Start-up: every call pays it, so a command loads only its own modules (issue 14)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from harstream.cli import COMMANDS, build_parser

HEAVY = ("scipy", "sklearn", "onnxruntime", "rerun", "cv2", "numpy", "dask")

# what a command line imported, as seen from inside the process that ran it
PROBE = """
import contextlib, io, json, sys
from harstream.cli import main
with contextlib.redirect_stdout(io.StringIO()):
    try:
        code = main(sys.argv[1:])
    except SystemExit as stop:
        code = stop.code
print(json.dumps([code, sorted({m.split('.')[0] for m in sys.modules})]))
"""


def _imports(*argv: str) -> tuple[int, set[str]]:
    proc = subprocess.run(
        [sys.executable, "-c", PROBE, *argv], capture_output=True, text=True, timeout=120
    )
    code, modules = json.loads(proc.stdout.splitlines()[-1])
    return code, set(modules)


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    path = tmp_path_factory.mktemp("startup") / "office.bag"
    from harstream.cli import main

    assert main(["simulate", str(path), "--duration", "5"]) == 0
    return path


def test_help_lists_every_command_and_loads_none_of_them():
    code, modules = _imports("--help")
    assert code == 0
    assert not modules & set(HEAVY), modules & set(HEAVY)
    assert not {m for m in modules if m.startswith("harstream.cli.")}


def test_info_reads_a_bag_without_numpy_or_the_pipeline(bag):
    code, modules = _imports("info", str(bag), "--json")
    assert code == 0
    assert not modules & set(HEAVY), modules & set(HEAVY)


def test_the_command_run_is_built_in_full_and_the_others_listed():
    parser = build_parser(["regions", "x.csv"])
    sub = next(a for a in parser._actions if a.dest == "command")
    assert set(sub.choices) == set(COMMANDS)
    assert parser.parse_args(["regions", "x.csv", "--sigma", "0.5"]).sigma == 0.5
    # listed commands carry the help the full parser has
    full = next(a for a in build_parser()._actions if a.dest == "command")
    lazy = {c.dest: c.help for c in sub._choices_actions}
    assert lazy == {c.dest: c.help for c in full._choices_actions}


def test_a_closed_pipe_ends_quietly(bag):
    """`harstream info x.bag | head -1`: the reader goes away; no traceback."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "harstream", "info", str(bag)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.readline()
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=60) in (0, 141), err
    assert "Traceback" not in err, err
