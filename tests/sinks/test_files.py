"""Outputs replace only regular files, appear whole, and are strict JSON."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from harstream.errors import SinkError
from harstream.sinks.files import check_target, json_text, write_atomic


def test_write_atomic_replaces_a_regular_file_and_leaves_no_temporary(tmp_path):
    f = tmp_path / "out.json"
    f.write_text("old")
    write_atomic(f, "new\n")
    assert f.read_text() == "new\n" and sorted(p.name for p in tmp_path.iterdir()) == ["out.json"]


@pytest.mark.parametrize("kind", ["directory", "fifo", "temporary is a directory"])
def test_a_target_that_is_not_a_regular_file_is_refused(tmp_path, kind):
    f = tmp_path / "out.json"
    if kind == "directory":
        f.mkdir()
    elif kind == "fifo":
        os.mkfifo(f)
    else:
        (tmp_path / "out.json.tmp").mkdir()
    with pytest.raises(SinkError, match=r"it exists and is (a directory|not a regular file)"):
        write_atomic(f, "x")
    if kind == "directory":
        assert f.is_dir()
    elif kind == "fifo":
        assert not f.is_file() and f.exists()  # still the FIFO


def test_a_device_is_never_renamed_over():
    if not os.path.exists("/dev/null"):
        pytest.skip("no /dev/null here")
    with pytest.raises(SinkError, match="not a regular file"):
        check_target("/dev/null")


def test_a_failed_write_is_an_error(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        if os.access(ro, os.W_OK):  # root writes anywhere
            pytest.skip("this user can write to a read-only directory")
        with pytest.raises(SinkError, match="cannot write"):
            write_atomic(ro / "x.json", "x")
    finally:
        ro.chmod(0o700)


def test_json_is_strict():
    doc = {"a": float("nan"), "b": [1.0, float("inf")], "c": np.float64(2.5), "d": (np.nan,)}
    text = json_text(doc)

    def refuse(name: str) -> None:
        raise AssertionError(f"{name} in strict JSON")

    assert json.loads(text, parse_constant=refuse) == {
        "a": None,
        "b": [1.0, None],
        "c": 2.5,
        "d": [None],
    }


@pytest.mark.parametrize("method", ["presence", "thesis"])
def test_an_empty_position_file_gives_strict_geojson(tmp_path, method):
    """Found by a hostile user: 0 rows wrote NaN into the GeoJSON (not JSON)."""
    from harstream.cli import main

    f = tmp_path / "empty.csv"
    f.write_text("t,x,y\n")
    out = tmp_path / "hars.geojson"
    assert main(["regions", str(f), "--method", method, "--hars-out", str(out)]) == 0

    def refuse(name: str) -> None:
        raise AssertionError(f"{name} in strict JSON")

    doc = json.loads(out.read_text(), parse_constant=refuse)
    assert doc["features"] == []
