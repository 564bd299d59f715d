"""harstream snapshot: pictures from a headless viewer (skipped where no adapter exists)."""

from __future__ import annotations

import subprocess
import sys

import cv2
import numpy as np
import pytest

from harstream.cli import main
from harstream.engine.regions import RegionParams, find_regions
from harstream.errors import ParameterError
from harstream.sim.positions import simulate_positions
from harstream.sinks.rerun_sink import write_regions_rrd
from harstream.sinks.snapshot import moment_name, parse_moment, time_span


def test_moments_are_seconds_minutes_and_seconds_or_the_end():
    assert parse_moment("95") == 95.0 and parse_moment("1:35") == 95.0
    assert parse_moment("0:07.5") == 7.5 and parse_moment("end") is None
    for bad in ("-3", "1:75", "soon", "nan"):
        with pytest.raises(ParameterError, match="seconds from the start, M:SS or end"):
            parse_moment(bad)
    assert moment_name("1:35") == "1m35" and moment_name("end") == "end"


def test_bad_input_is_one_line(tmp_path, capsys):
    assert main(["snapshot", str(tmp_path / "none.rrd"), "--at", "end"]) == 1
    assert capsys.readouterr().err.strip().endswith("none.rrd: no such recording")
    assert main(["snapshot", str(tmp_path / "none.rrd"), "--at", "later"]) == 2
    assert "--at: must be seconds from the start, M:SS or end, got 'later'" in (
        capsys.readouterr().err
    )
    assert main(["snapshot", str(tmp_path / "x.rrd"), "--at", "1", "--size", "big"]) == 2
    assert "--size: must be WxH in pixels, e.g. 1280x720, got 'big'" in capsys.readouterr().err


def test_snapshots_at_two_moments_are_pictures_that_differ(tmp_path):
    obs = simulate_positions(600, seed=3).obs
    path = tmp_path / "regions.rrd"
    write_regions_rrd(path, find_regions(obs, RegionParams(sigma=0.5)))
    start, end = time_span(path)
    assert (start, end) == (int(obs.t_ns.min()), int(obs.t_ns.max()))
    cmd = [sys.executable, "-m", "harstream", "snapshot", str(path), "--at", "0:01", "end"]
    cmd += ["--out", str(tmp_path / "shots"), "--size", "640x360", "--view", "map (top-down)"]
    try:  # a subprocess: a viewer that cannot start must not hang the suite
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=180, check=False)
    except subprocess.TimeoutExpired:
        pytest.skip("the headless viewer did not answer within 180 s")
    if done.returncode != 0:
        assert "graphics adapter" in done.stderr or "viewer" in done.stderr, done.stderr
        pytest.skip(f"no headless viewer here: {done.stderr.strip().splitlines()[-1]}")
    pngs = sorted((tmp_path / "shots").glob("*.png"))
    assert [p.name for p in pngs] == [
        "regions-0m01-map-top-down.png",
        "regions-0m01.png",
        "regions-end-map-top-down.png",
        "regions-end.png",
    ]
    views = [cv2.imread(str(p)) for p in pngs[::2]]  # one view alone: smaller, not blank
    assert all(0 < v.shape[0] < 1080 and float(v.std()) > 2.0 for v in views)
    images = [cv2.imread(str(p)) for p in pngs[1::2]]
    assert all(img.shape == (360, 640, 3) for img in images)
    assert all(float(img.std()) > 5.0 for img in images)  # not blank
    assert float(np.abs(images[0].astype(int) - images[1]).mean()) > 0.5  # moments differ
