"""harstream report: one self-contained HTML review of a run; the plan picture; label places."""

from __future__ import annotations

import base64
import json
import re
import subprocess
import sys

import cv2
import numpy as np
import pytest
from rerun.chunk import RrdReader

from harstream.cli import main
from harstream.geometry.occupancy import OccupancyMap
from harstream.sim.recording import simulate_recording
from harstream.sinks import entities as E
from harstream.sinks.labels import place_labels
from harstream.sinks.plan import read_layers
from harstream.sinks.rerun_sink import RerunSink
from tests.engine.test_stream import run_cli

IMG = re.compile(r"src='data:image/jpeg;base64,([A-Za-z0-9+/=]+)'")


@pytest.fixture(scope="module")
def sim_run(office_75s, office_75s_run):
    """A 75-s simulated office run with the defaults (as the user gets them)."""
    return office_75s, office_75s_run[0]


def _pictures(html: str) -> list[np.ndarray]:
    out = []
    for data in IMG.findall(html):
        img = cv2.imdecode(np.frombuffer(base64.b64decode(data), np.uint8), cv2.IMREAD_COLOR)
        assert img is not None
        out.append(img)
    return out


def test_the_summary_says_what_was_read_and_what_was_warned(sim_run):
    sim, out = sim_run
    summary = json.loads(out["summary"].read_text())
    assert summary["inputs"] == [{"path": str(sim.path), "bytes": sim.path.stat().st_size}]
    assert summary["leg_model"] == "real+sim"  # the one default, on simulated scans too
    assert isinstance(summary["warnings"], list)


def test_report_names_every_har_embeds_its_plan_and_needs_no_network(sim_run, capsys):
    _, out = sim_run
    target = out["rrd"].with_name("review.html")
    assert main(["report", str(out["rrd"]), "--out", str(target), "--no-snapshots"]) == 0
    assert capsys.readouterr().out.strip().endswith(f"wrote {target}")
    html = target.read_text()
    summary = json.loads(out["summary"].read_text())
    assert summary["hars"], "the fixture run should find HARs"
    for h in summary["hars"]:
        assert f"<td>HAR {h['id']}</td>" in html and f"HAR {h['id']}: " in html
    # nothing is fetched: no link or source outside the file
    assert not re.search(r"(src|href)\s*=\s*['\"](?!data:)", html)
    assert "http://" not in html and "https://" not in html
    (plan,) = _pictures(html)  # no snapshots asked: the plan alone
    assert plan.shape[1] >= 600 and float(plan.std()) > 20.0
    hars = (plan[:, :, 2] > 180) & (plan[:, :, 1] < 80) & (plan[:, :, 0] < 80)  # outline red
    assert hars.sum() > 100
    for w in summary["warnings"]:
        assert w.replace("'", "&#x27;") in html
    for status, n in summary["by_status"].items():
        assert f"<td>{status}</td><td class='n'>{n:,}</td>" in html


def test_each_hars_time_profile_counts_its_dwelling_positions(sim_run, tmp_path):
    import pyarrow.csv as pcsv

    _, out = sim_run
    target = tmp_path / "r.html"
    assert main(["report", str(out["rrd"]), "--out", str(target), "--no-snapshots"]) == 0
    html = target.read_text()
    table = pcsv.read_csv(out["positions"]).to_pydict()
    for h in json.loads(out["summary"].read_text())["hars"]:
        n = sum(
            1
            for s, c in zip(table["status"], table["cluster"], strict=True)
            if s == "dwell" and c == h["id"]
        )
        assert f"HAR {h['id']}: {n:,} positions</figcaption>" in html
        bars = re.search(rf"HAR {h['id']}: [\d,]+ positions</figcaption><svg(.*?)</svg>", html)
        counts = [int(v.replace(",", "")) for v in re.findall(r"<title>[^<]*: ([\d,]+)", bars[1])]
        assert len(counts) == 24 and sum(counts) == n


def test_report_of_a_run_without_its_outputs_is_one_line(tmp_path, sim_run, capsys):
    _, out = sim_run
    assert main(["report", str(tmp_path / "none.rrd")]) == 1
    assert capsys.readouterr().err.strip().endswith("none.rrd: no such recording")
    lone = tmp_path / "lone.rrd"
    lone.write_bytes(out["rrd"].read_bytes())
    assert main(["report", str(lone)]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "no run summary beside the recording" in err
    bad = tmp_path / "bad.json"
    bad.write_text("[1, 2]")
    assert main(["report", str(lone), "--summary", str(bad)]) == 1
    assert "not a harstream run summary" in capsys.readouterr().err


def test_the_map_goes_in_upside_down_as_rerun_reads_an_image_and_comes_back_right(tmp_path):
    """Rerun's GridMap is an image (top row first) whose lower-left corner sits at the
    translation; an OccupancyGrid has row 0 at its origin: the rows go in reversed."""
    data = np.zeros((4, 6), np.int8)
    data[0, 0] = 100  # the cell at the origin corner
    data[3, 5] = -1
    sink = RerunSink(tmp_path / "m.rrd")
    sink.map(0, OccupancyMap(data, 0.5, (1.0, 2.0, 0.0)))
    sink.close()
    raw = None
    for chunk in RrdReader(tmp_path / "m.rrd").stream().to_chunks():
        if str(chunk.entity_path) == "/" + E.MAP:
            raw = chunk.to_record_batch().column("GridMap:data").to_pylist()[0][0]
    image = np.asarray(raw, np.uint8).reshape(4, 6)
    assert image[3, 0] == 100 and image[0, 5] == 255  # bottom-left is the origin cell
    layer = read_layers(tmp_path / "m.rrd")["map"]
    assert np.array_equal(layer.data, data.view(np.uint8))
    assert layer.origin == (1.0, 2.0, 0.0) and layer.extent() == (1.0, 2.0, 4.0, 4.0)


def test_labels_never_cover_each_other_and_stay_inside():
    rng = np.random.default_rng(4)
    rings = []
    for _ in range(40):
        c = rng.uniform(0, 30, 2)
        rings.append(c + rng.uniform(-0.8, 0.8, (6, 2)))
    sizes = [(float(rng.uniform(2, 7)), 0.7) for _ in rings]
    bounds = (-5.0, -5.0, 35.0, 35.0)
    where = place_labels(rings, sizes, bounds)
    boxes = [
        (x - w / 2, y - h / 2, x + w / 2, y + h / 2)
        for at, (w, h) in zip(where, sizes, strict=True)
        if at is not None
        for x, y in [at]
    ]
    assert len(boxes) > 20  # most find a place
    for i, a in enumerate(boxes):
        assert bounds[0] <= a[0] and a[2] <= bounds[2] and bounds[1] <= a[1] and a[3] <= bounds[3]
        for b in boxes[:i]:
            assert not (a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3])
    # the first goes straight above its outline; two desks side by side: above, then below
    x0 = rings[0][:, 0].min()
    x1, y1 = rings[0].max(axis=0)
    assert where[0] == pytest.approx(((x0 + x1) / 2, y1 + 0.25 * 0.7 + 0.7 / 2))  # gap, half
    desk = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    a, b = place_labels([desk, np.add(desk, (2.0, 0.0))], [(5.0, 0.5), (5.0, 0.5)])
    assert a is not None and b is not None and a[1] > 1.0 > 0.0 > b[1]


def test_the_legend_gives_each_heatmaps_units_and_scale(sim_run):
    _, out = sim_run
    docs = []
    for chunk in RrdReader(out["rrd"]).stream().to_chunks():
        if str(chunk.entity_path) == "/" + E.LEGEND:
            docs += chunk.to_record_batch().column("TextDocument:text").to_pylist()
    summary = json.loads(out["summary"].read_text())
    assert len(docs) == summary["reclusterings"]
    last = docs[-1][0]
    assert "rate: 0 – 1 person-s per observed s" in last
    assert re.search(r"coverage: 0 – [\d.]+ seconds observed", last)
    assert "path over the last 120 s" in last


def test_the_map_shows_every_position_so_far_and_the_robots_last_two_minutes():
    from harstream.sinks.blueprint import default_blueprint
    from tests.sinks.test_sinks import _views

    (world,) = [v for v in _views(default_blueprint()) if v.name == "map (top-down)"]
    over = world.visualizer_overrides

    def window(path):
        (r,) = over[path].ranges.as_arrow_array().to_pylist()
        return r["timeline"], r["range"]["start"], r["range"]["end"]

    assert window(E.ROBOT_PATH) == (E.TIMELINE, -120 * 10**9, 0)  # ns before the cursor
    assert window(E.POSITIONS_DWELL) == (E.TIMELINE, None, 0)  # from the beginning


def test_report_with_the_viewers_snapshots(sim_run, tmp_path):
    """Where a viewer starts: the end and each moment HARs appeared, as pictures that differ."""
    _, out = sim_run
    target = tmp_path / "full.html"
    cmd = [sys.executable, "-m", "harstream", "report", str(out["rrd"]), "--out", str(target)]
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=240, check=False)
    except subprocess.TimeoutExpired:
        pytest.skip("the headless viewer did not answer within 240 s")
    assert done.returncode == 0, done.stderr
    if "no viewer snapshots" in done.stdout:
        pytest.skip(f"no headless viewer here: {done.stdout.strip().splitlines()[0]}")
    html = target.read_text()
    summary = json.loads(out["summary"].read_text())
    moments = {e["t_ns"] for e in summary["events"] if e["kind"] == "appeared"}
    pictures = _pictures(html)
    assert len(pictures) == 1 + 1 + min(len(moments), 5)  # plan, end, appearances
    shots = pictures[1:]
    assert all(p.shape == (720, 1280, 3) and float(p.std()) > 5.0 for p in shots)
    assert float(np.abs(shots[0].astype(int) - shots[-1]).mean()) > 0.5
    assert html.count("<figcaption>") >= len(shots) and "appeared (" in html


def test_report_of_a_thesis_run(tmp_path):
    """The thesis method has no rate or dwell: the table leaves them empty, the profiles count
    kept positions, the plan's heatmap is the density."""
    from tests.engine.test_stream import THESIS

    sim = simulate_recording(tmp_path / "office.bag", "bag", 60.0, seed=5)
    out, _ = run_cli(tmp_path, sim.path, *THESIS, "--recluster-every", "20")
    target = tmp_path / "thesis.html"
    assert main(["report", str(out["rrd"]), "--out", str(target), "--no-snapshots"]) == 0
    html = target.read_text()
    summary = json.loads(out["summary"].read_text())
    assert summary["method"] == "thesis" and summary["hars"]
    assert "<p>thesis" in html and "<td>theta</td><td class='n'>0.4</td>" in html
    for h in summary["hars"]:
        assert f"<td>HAR {h['id']}</td>" in html
    assert len(_pictures(html)) == 1


def test_without_a_map_the_view_is_fitted_to_where_the_robot_and_the_people_were(tmp_path):
    from harstream.sinks.blueprint import default_blueprint

    sink = RerunSink(tmp_path / "nomap.rrd")
    assert sink.extent() is None
    sink.robot(np.array([1, 2]), np.array([[0.0, 0.0, 0.0], [4.0, 1.0, 0.5]]))
    sink.positions(np.array([3]), np.array([[6.0, -2.0]]), np.array([0], np.int8))
    sink.positions(np.array([4]), np.array([[np.nan, np.nan]]), np.array([2], np.int8))
    assert sink.extent() == (-1.0, -3.0, 7.0, 2.0)  # a metre around what was seen
    sink.map(0, OccupancyMap(np.zeros((4, 6), np.int8), 0.5, (1.0, 2.0, 0.0)))
    assert sink.extent() == (1.0, 2.0, 4.0, 4.0)  # a map wins
    sink.close()
    assert default_blueprint(sink.extent()) is not None


def test_a_week_of_patrols_gets_a_week_heatmap_per_har_in_local_hours(sim_run, tmp_path):
    """A run's summary with a week of series (a simulated week of patrols through the presence
    model, as a watch's summary holds it): per HAR an observed and a forecast weekday × hour
    grid, the unwatched nights grey, the hours in the --timezone given (the office's: UTC-3)."""
    from harstream.presence.batch import find_presence
    from harstream.presence.params import PresenceParams
    from harstream.sim.weeks import simulate_weeks
    from harstream.sources.positions import read_positions
    from harstream.temporal.cells import series_json

    _, out = sim_run
    csv = tmp_path / "wk.csv"
    assert simulate_weeks(csv, 7, 5)["utc_offset_h"] == -3.0
    obs, track = read_positions(csv, "csv")
    found = find_presence(obs, PresenceParams(), None, track)
    assert found.hars
    summary = json.loads(out["summary"].read_text())
    summary["hars"] = [{**summary["hars"][0], "id": h.id} for h in found.hars]
    summary["series"] = series_json(found.bins, found.hars)
    doc = tmp_path / "week.summary.json"
    doc.write_text(json.dumps(summary))
    target = tmp_path / "week.html"
    argv = ["report", str(out["rrd"]), "--summary", str(doc), "--out", str(target)]
    assert main([*argv, "--no-snapshots", "--timezone", "UTC-3"]) == 0
    html = target.read_text()
    assert "When each HAR is used" in html and "Hours in UTC-03:00" in html
    section = html[html.index("When each HAR is used") :]
    grids = re.findall(r"<svg[^>]*>.*?</svg>", section)
    assert len(grids) >= 2 * len(found.hars)
    observed, forecast = grids[0], grids[1]
    assert observed.count("<rect x=") == forecast.count("<rect x=") == 168
    assert observed.count("not watched") > 24  # the nights: nobody patrolled
    assert "not watched" not in forecast  # a forecast for every hour
    # the hours are local: in UTC the same observed grid is three hours later
    utc = tmp_path / "utc.html"
    assert main([*argv[:-2], "--out", str(utc), "--no-snapshots", "--timezone", "UTC"]) == 0
    in_utc = re.findall(r"<svg[^>]*>.*?</svg>", utc.read_text())
    in_utc = [g for g in in_utc if g.count("<rect x=") == 168]
    assert np.array_equal(
        np.roll(_grid(in_utc[0]).ravel(), -3), _grid(observed).ravel(), equal_nan=True
    )
    # a desk: its forecast busy on weekdays' working hours, not at the weekend
    busy = [_grid(g)[:5, 10:16].mean() - _grid(g)[5:, 10:16].mean() for g in grids[1::2]]
    assert max(busy) > 0.4, busy
    short = tmp_path / "short.html"
    assert main(["report", str(out["rrd"]), "--out", str(short), "--no-snapshots"]) == 0
    assert "span less than a day" in short.read_text()


def _grid(svg: str) -> np.ndarray:
    """(7, 24) of a week heatmap's cell titles (NaN: not watched)."""
    cells = re.findall(r"<title>\w+ \d\d:00: ([^<]+)</title>", svg)
    return np.array([np.nan if c == "not watched" else float(c) for c in cells]).reshape(7, 24)
