"""``harstream batch``: recordings run apart (on Dask workers or here), grids merged, HARs once."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from harstream.engine.batch import Inline, run_batch, table_names
from harstream.engine.config import RunConfig, build_config
from harstream.engine.stream import Engine
from harstream.errors import ParameterError
from harstream.presence.merge import merged, part_of
from harstream.sim.recording import simulate_recording


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    """Three robots' runs of the office (positions as a leg tracker publishes them)."""
    tmp = tmp_path_factory.mktemp("batch")
    return [
        simulate_recording(tmp / f"robot{s}.bag", "bag", 180.0, s, sensors=("people",)).path
        for s in (1, 2, 3)
    ]


def _hars(hars):
    return [(h.id, h.area_m2, h.n_positions, h.rate, tuple(h.centroid)) for h in hars]


def test_two_workers_give_exactly_what_one_process_gives(bags, tmp_path):
    distributed = pytest.importorskip("distributed", reason="needs the dask extra")
    cfg = RunConfig()
    here = run_batch(bags, cfg, tmp_path / "here", Inline())
    with (
        distributed.LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=":0") as lc,
        distributed.Client(lc) as client,
    ):
        spread = run_batch(bags, cfg, tmp_path / "spread", client)
    assert len(here.hars) >= 2
    assert _hars(spread.hars) == _hars(here.hars)
    for a, b in zip(here.tables, spread.tables, strict=True):
        assert a.name == b.name and a.read_bytes() == b.read_bytes()
    assert not (tmp_path / "spread" / ".batch").exists()  # the work files are gone


def test_one_recording_gives_the_regions_its_own_run_finds(bags, tmp_path):
    cfg = RunConfig()
    alone = Engine(cfg).run([bags[0]])
    batch = run_batch(bags[:1], cfg, tmp_path, Inline())
    key = [(h.area_m2, h.n_positions, h.rate, h.dwell_s, tuple(h.centroid)) for h in batch.hars]
    assert sorted(key) == sorted(
        (h.area_m2, h.n_positions, h.rate, h.dwell_s, tuple(h.centroid)) for h in alone.regions.hars
    )
    table = np.genfromtxt(batch.tables[0], delimiter=",", names=True, dtype=None, encoding=None)
    assert len(table) == len(alone.regions.obs)
    assert table["status"].tolist() == alone.regions.status.tolist()
    assert np.allclose(table["rate"], alone.regions.rate, equal_nan=True, rtol=1e-5)
    inside = table["cluster"] >= 0
    assert inside.any() and ((alone.regions.cluster >= 0) == inside).all()


def test_the_merged_grids_are_the_sums_of_the_runs(bags):
    cfg = RunConfig()
    models = []
    for path in bags[:2]:
        engine = Engine(cfg)
        engine.run([path])
        models.append(engine.model)
    parts = [part_of(m) for m in models]
    both = merged(parts, cfg.presence)
    for name in ("dwell", "transit", "count"):
        want = sum(getattr(m, name).total() for m in models)
        assert getattr(both, name).total() == pytest.approx(want, rel=1e-12)
    covered = sum(m.coverage.grid.total() for m in models)
    assert both.coverage.grid.total() == pytest.approx(covered, rel=1e-12)
    looked = [m.coverage.looked_s for m in models]
    assert min(looked) > 100.0 and both.coverage.looked_s == pytest.approx(sum(looked), rel=1e-12)
    assert both._n_valid == sum(m._n_valid for m in models)
    cells = np.array([[i, j] for i in range(-10, 140) for j in range(-10, 80)])  # the office
    a, b = models
    first = np.minimum(a.first.values_at(cells), b.first.values_at(cells))
    last = np.maximum(a.last.values_at(cells), b.last.values_at(cells))
    assert (first < np.iinfo(np.int64).max).sum() > 10  # cells where someone dwelt
    assert np.array_equal(both.first.values_at(cells), first)  # first dwell: the earlier
    assert np.array_equal(both.last.values_at(cells), last)  # last: the later


def test_sigma_auto_is_chosen_once_from_every_run(bags, tmp_path):
    cfg = build_config({"sigma": "auto"})
    result = run_batch(bags[:2], cfg, tmp_path, Inline())
    n = sum(len(r.part.thinned) for r in result.runs)
    assert n > 0 and f"LSCV on {n} dwell positions" in result.model.sigma_note


def test_the_thesis_method_is_refused_in_one_line(bags, tmp_path):
    with pytest.raises(ParameterError, match="harstream run"):
        run_batch(bags, build_config({"method": "thesis"}), tmp_path)


def test_recordings_of_the_same_name_get_tables_of_their_own(tmp_path):
    a, b = tmp_path / "r1" / "day.bag", tmp_path / "r2" / "day.bag"
    names = [p.name for p in table_names([a, b, tmp_path / "x.bag"], tmp_path)]
    assert names == ["day.positions.csv", "day-2.positions.csv", "x.positions.csv"]


def test_the_command_writes_tables_hars_and_a_summary(bags, tmp_path):
    pytest.importorskip("distributed", reason="needs the dask extra")
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, "-m", "harstream", "batch", *map(str, bags[:2]), "--workers", "2",
         "--out-dir", str(out)],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "2 worker(s)" in proc.stderr and "HARs" in proc.stdout
    doc = json.loads((out / "summary.json").read_text())
    assert [r["path"] for r in doc["runs"]] == [str(b) for b in bags[:2]]
    assert doc["workers"] == 2 and doc["positions"] == sum(r["positions"] for r in doc["runs"])
    hars = json.loads((out / "hars.geojson").read_text())
    assert len(hars["features"]) == len(doc["hars"]) > 0
    for r in doc["runs"]:
        rows = (out / r["positions_out"].split("/")[-1]).read_text().splitlines()
        assert len(rows) == r["positions"] + 1
    missing = subprocess.run(
        [sys.executable, "-m", "harstream", "batch", str(tmp_path / "nope.bag")],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert missing.returncode == 1 and missing.stderr.count("\n") == 1
    assert "no such recording" in missing.stderr
    bogus = tmp_path / "bogus.bag"
    bogus.write_text("not a bag\n")
    bad = subprocess.run(
        [sys.executable, "-m", "harstream", "batch", str(bogus), str(bags[0]), "--workers", "2",
         "--quiet", "--out-dir", str(tmp_path / "bad")],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert bad.returncode == 1 and bad.stderr.count("\n") == 1, bad.stderr  # no worker logs
    assert bad.stderr.count(str(bogus)) == 1 and "not a recording" in bad.stderr
