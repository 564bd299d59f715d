"""The command line, invoked as a user would: exit codes, stdout, stderr, files."""

from __future__ import annotations

import csv
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from harstream.cli import main
from tests.conftest import shared


def _run(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "harstream", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=300,
    )


@pytest.fixture
def positions(tmp_path):
    rng = np.random.default_rng(0)
    xy = np.concatenate(
        [
            rng.normal((2, 2), 0.3, (200, 2)),
            rng.normal((8, 3), 0.3, (150, 2)),
            rng.uniform(0, 10, (50, 2)),
        ]
    )
    order = rng.permutation(len(xy))  # input order is not time order
    t = rng.uniform(0, 100, len(xy))
    path = tmp_path / "pos.csv"
    rows = ["t,x,y,truth"] + [
        f"{t[i]:.3f},{xy[i, 0]:.5f},{xy[i, 1]:.5f},{int(i < 350)}" for i in order
    ]
    path.write_text("\n".join(rows) + "\n")
    return path


def test_regions_writes_points_in_input_order_and_hars(tmp_path, positions):
    pts, hars = tmp_path / "points.csv", tmp_path / "hars.geojson"
    proc = _run(
        "regions",
        str(positions),
        "--method",
        "thesis",
        "--sigma",
        "0.5",
        "--points-out",
        str(pts),
        "--hars-out",
        str(hars),
    )
    assert proc.returncode == 0, proc.stderr
    assert "HARs" in proc.stdout and "positions" in proc.stdout
    rows = list(csv.DictReader(pts.open()))
    src = list(csv.DictReader(positions.open()))
    assert len(rows) == len(src) == 400
    assert [r["x"] for r in rows] == [str(float(s["x"])) for s in src]
    assert {r["kept"] for r in rows} == {"0", "1"}
    assert all(r["cluster"] == "-1" for r in rows if r["kept"] == "0")
    doc = json.loads(hars.read_text())
    assert len(doc["features"]) == 2
    assert doc["properties"]["method"] == "thesis"


@pytest.fixture
def seated(tmp_path):
    """Two people seated 60 % of the time at (2, 2) and (8, 3) seen by a robot at (5, 2.5) at
    5 Hz for 10 minutes, and passers-by walking along y = 6 (all within its 5 m)."""
    rng = np.random.default_rng(1)
    rows = ["t,x,y,robot_x,robot_y"]
    for k in range(3000):
        t = k / 5
        for cx, cy, phase in ((2.0, 2.0, 0.0), (8.0, 3.0, 0.5)):
            if (t / 100 + phase) % 1 < 0.6:
                x, y = rng.normal((cx, cy), 0.05)
                rows.append(f"{t:.2f},{x:.4f},{y:.4f},5,2.5")
        if (t % 20) < 6:  # a walker at 1.2 m/s every 20 s
            rows.append(f"{t:.2f},{2.0 + 1.2 * (t % 20):.4f},6.0,5,2.5")
    path = tmp_path / "seated.csv"
    path.write_text("\n".join(rows) + "\n")
    return path


def test_regions_presence_finds_the_seats_not_the_walkers(tmp_path, seated):
    pts, hars = tmp_path / "points.csv", tmp_path / "hars.geojson"
    proc = _run("regions", str(seated), "--points-out", str(pts), "--hars-out", str(hars))
    assert proc.returncode == 0, proc.stderr
    assert "dwell" in proc.stdout and "rate >= 0.05" in proc.stdout
    doc = json.loads(hars.read_text())
    assert doc["properties"]["method"] == "presence"
    centres = sorted(tuple(round(v) for v in f["properties"]["centroid"]) for f in doc["features"])
    assert centres == [(2, 2), (8, 3)]
    for f in doc["features"]:
        props = f["properties"]
        assert 1.0 < props["area_m2"] < 5.0  # desk-sized, not a sliver
        assert 0.3 < props["rate"] < 1.2 and 0 < props["rate_low"] < props["rate"]
    rows = list(csv.DictReader(pts.open()))
    assert list(rows[0]) == ["t", "x", "y", "track", "status", "rate", "cluster"]
    walkers = [r for r in rows if float(r["y"]) == 6.0 and r["status"] != "out_of_range"]
    assert walkers and all(r["status"] == "transit" for r in walkers)
    assert {r["cluster"] for r in walkers} == {"-1"}


def test_regions_on_real_edinburgh_day(tmp_path):
    """Algorithm 1 and 2 on a real day of the Edinburgh forum (111,230 positions): one row per
    input position in input order, densities that match the formula at sampled rows, kept
    exactly where the density exceeds theta x peak, and clusters that are the HARs."""
    from harstream.sources.positions import read_positions

    day = shared("positions/edinburgh_forum/tracks.01Jul.txt")
    points, hars = tmp_path / "points.csv", tmp_path / "hars.geojson"
    proc = _run(
        "regions", str(day), "--method", "thesis", "--sigma", "0.5", "--theta", "0.4",
        "--eps", "1.4", "--min-pts", "3", "--points-out", str(points), "--hars-out", str(hars),
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "positions    111,230   rejected: none" in proc.stdout
    obs, _ = read_positions(day)
    table = np.genfromtxt(points, delimiter=",", names=True)
    assert len(table) == len(obs) == 111_230
    assert np.allclose(table["t"], obs.t_ns / 1e9, atol=1e-9)
    assert np.allclose(np.column_stack([table["x"], table["y"]]), obs.xy, atol=1e-9)
    dens, kept, cluster = table["density"], table["kept"] == 1, table["cluster"].astype(int)
    for i in np.random.default_rng(0).choice(len(obs), 40, replace=False):  # the formula
        d2 = ((obs.xy - obs.xy[i]) ** 2).sum(axis=1)
        assert dens[i] == pytest.approx(np.exp(-d2 / (2 * 0.5**2)).sum() - 1.0, abs=1e-5)
    peak = dens.max()
    assert np.array_equal(kept, dens > 0.4 * peak)
    assert np.all(kept[cluster >= 0])  # only kept positions are clustered
    doc = json.loads(hars.read_text())
    sizes = {f["properties"]["id"]: f["properties"]["n_positions"] for f in doc["features"]}
    _, counts = np.unique(cluster[cluster >= 0], return_counts=True)
    assert sorted(counts.tolist()) == sorted(sizes.values()) and len(sizes) >= 1
    assert sum(sizes.values()) <= kept.sum()


def _eval(positions: Path, *extra: str) -> subprocess.CompletedProcess[str]:
    regions = _square_regions(positions.parent)
    return _run(
        "eval",
        str(positions),
        "--method",
        "thesis",
        "--truth",
        str(positions),
        "--sigma",
        "0.5",
        "--regions",
        str(regions),
        *extra,
    )


def test_eval_prints_both_tables(positions):
    proc = _eval(positions)
    assert proc.returncode == 0, proc.stderr
    assert "Table 6.3" in proc.stdout and "Table 6.4" in proc.stdout
    rows = [ln.split() for ln in proc.stdout.splitlines() if ln.startswith(" 0.")]
    assert [r[0] for r in rows] == ["0.10", "0.20", "0.30", "0.40", "0.50"]
    for r in rows:  # theta TP FP TN FN recall fall-out precision, of 350 people and 50 not
        tp, fp, tn, fn = map(int, r[1:5])
        assert tp + fn == 350 and fp + tn == 50
        assert r[5] == f"{100 * tp / 350:.1f}%" and r[6] == f"{100 * fp / 50:.1f}%"
    assert [int(r[1]) for r in rows] == sorted((int(r[1]) for r in rows), reverse=True)
    assert "Marked places (thesis): 2 of 2 have a HAR (missed: none)" in proc.stdout


def _strict_json(text: str):
    def refuse(name: str):
        raise ValueError(f"{name} is not JSON")

    return json.loads(text, parse_constant=refuse)


def test_eval_json(positions):
    """The fixture: 350 people (200 at desk a, 150 at desk b) and 50 false detections."""
    proc = _eval(positions, "--json", "--thetas", "0.2,0.4")
    doc = _strict_json(proc.stdout)  # strict JSON: an undefined fall-out is null, not NaN
    assert [r["theta"] for r in doc["filter"]] == [0.2, 0.4]
    for r in doc["filter"]:
        assert r["tp"] + r["fn"] == 350 and r["fp"] + r["tn"] == 50
        assert r["recall"] == pytest.approx(r["tp"] / 350)
        assert r["precision"] == pytest.approx(r["tp"] / (r["tp"] + r["fp"]))
        assert r["fallout"] == pytest.approx(r["fp"] / 50)
    low, high = doc["filter"]
    assert low["tp"] >= high["tp"] and low["fp"] >= high["fp"]  # a higher theta keeps less
    assert high["recall"] > 0.9 and high["precision"] > 0.99
    assert doc["places"]["must"] == doc["places"]["found"] == 2 and doc["places"]["missed"] == []
    assert doc["clustering"]["fallout"] is None  # no negatives among the kept
    c = doc["clustering"]
    at_04 = doc["filter"][1]  # the run's theta is 0.4: the clustering table covers its kept set
    assert c["tp"] + c["fp"] + c["tn"] + c["fn"] == at_04["tp"] + at_04["fp"]
    assert c["recall"] > 0.9


def _square_regions(folder: Path) -> Path:
    path = folder / "regions.geojson"
    feats = [
        {
            "type": "Feature",
            "properties": {"name": n},
            "geometry": {
                "type": "Polygon",
                "coordinates": [
                    [[x - 1, y - 1], [x + 1, y - 1], [x + 1, y + 1], [x - 1, y + 1], [x - 1, y - 1]]
                ],
            },
        }
        for n, x, y in (("a", 2, 2), ("b", 8, 3))
    ]
    path.write_text(json.dumps({"type": "FeatureCollection", "features": feats}))
    return path


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["regions", "missing.csv"], "no such file"),
        (["regions", "{pos}", "--theta", "2"], "must be a number in [0, 1], got '2'"),
        (["regions", "{pos}", "--sigma", "-1"], "must be a number > 0 or 'auto'"),
        (["regions", "{pos}", "--eps", "wide"], "must be a number > 0 or 'auto', got 'wide'"),
        (["regions", "{pos}", "--min-pts", "0"], "must be an integer >= 1"),
        (["regions", "{pos}", "--format", "xml"], "--format: must be one of auto, "),
        (["regions", "{bad}"], "cannot tell the format"),
        (["regions", "{pos}", "--map", "none.yaml"], "no such file"),
        (
            ["eval", "{pos}", "--method", "thesis", "--truth", "{bad}", "--regions", "{bad}"],
            "not a GeoJSON file",
        ),
        (["eval", "{pos}"], "needs POSITIONS and --regions"),
        (["eval", "--worlds", "1", "--sources", "sonar"], "--sources: must be a list"),
        (["regions", "{pos}", "--rate-threshold", "-1"], "must be a number >= 0"),
        (["regions", "{pos}", "--method", "density"], "must be one of presence, thesis"),
        (["frobnicate"], "invalid choice"),
    ],
)
def test_bad_input_is_one_line_and_nonzero(tmp_path, positions, args, message, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    bad = tmp_path / "bad.txt"
    bad.write_text("nonsense\n")
    argv = [a.format(pos=positions, bad=bad) for a in args]
    assert main(argv) != 0  # in this process: an exception would escape here
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1, lines
    assert message in lines[0]


def test_main_returns_exit_code_in_process(positions, capsys):
    assert main(["regions", str(positions), "--sigma", "0.5"]) == 0
    assert "HARs" in capsys.readouterr().out
    assert main(["regions", str(positions) + ".nope"]) == 1


def test_demo_writes_everything(tmp_path):
    """The default demo (a 5-minute simulated bag) leaves an .rrd with images, boxes, map,
    points and HAR outlines, and finds no HAR in the corridor."""
    from tests.engine.test_stream import read_rrd

    proc = _run("demo", "--out-dir", str(tmp_path / "rec"), "--quiet", "--no-snapshots")
    assert proc.returncode == 0, proc.stderr
    rec = tmp_path / "rec"
    for name in ("demo.rrd", "demo.hars.geojson", "demo.positions.csv", "demo.summary.json"):
        assert (rec / name).stat().st_size > 0
    review = (rec / "demo.report.html").read_text()  # the review report, by default
    hars = json.loads((rec / "demo.summary.json").read_text())["hars"]
    assert hars and all(f"<td>HAR {h['id']}</td>" in review for h in hars)
    assert proc.stdout.splitlines()[-1].startswith("recording: ")  # the last line: where
    rrd = read_rrd(rec / "demo.rrd")
    for entity in ("camera/image", "camera/image/boxes", "world/scan", "world/hars"):
        assert rrd["rows"]["/" + entity] > 0, entity
    assert rrd["static"]["/world/map"] == 1
    assert rrd["rows"]["/world/positions/dwell"] > 0
    for entity in ("world/coverage", "world/rate", "world/density"):
        assert rrd["rows"]["/" + entity] > 0, entity
    for h in hars:  # each HAR's observed and forecast rate per time bin, on the bag timeline
        for kind in ("observed", "forecast"):
            assert rrd["rows"][f"/metrics/har_rate/{h['id']}/{kind}"] > 0, (h["id"], kind)
    assert rrd["strips"] and len(rrd["strips"][-1][1]) > 0
    assert "rerun " in proc.stdout and "HARs in the corridor: none" in proc.stdout
    # the README's table: rooms A, B, D and the kitchen are visited in 5 minutes, room C not
    rows = [line for line in proc.stdout.splitlines() if line.startswith(("desk ", "kitchen"))]
    row = re.compile(r"^(.{16})  (\S+)\s+\d+ s\s+\d+ s\s*(.*)$")
    places = {m[1].strip(): (m[2], m[3]) for m in map(row.match, rows) if m}
    assert len(places) == 8, rows
    found = {name for name, (har, _) in places.items() if har != "-"}
    assert found == {"desk A1", "desk A2", "desk B1", "desk B2", "desk D1", "kitchen"}, places
    assert {name: why for name, (har, why) in places.items() if har == "-"} == {
        "desk C1": "never looked at",  # not "missed": the robot was never there
        "desk C2": "never looked at",
    }
    assert "6 of 8 marked places have a HAR; never looked at: desk C1, desk C2; missed: none" in (
        proc.stdout
    )
