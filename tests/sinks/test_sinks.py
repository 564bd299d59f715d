"""GeoJSON, the points table and the .rrd, read back."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
import rerun as rr
from rerun.chunk import RrdReader

from harstream.engine.regions import RegionParams, find_regions
from harstream.errors import SinkError, SourceError
from harstream.sim.positions import simulate_positions
from harstream.sinks import entities as E
from harstream.sinks.geojson import read_regions, regions_to_geojson, write_hars
from harstream.sinks.rerun_sink import write_regions_rrd
from harstream.sinks.table import ns_to_seconds_text, write_points


@pytest.fixture(scope="module")
def result():
    return find_regions(simulate_positions(900, seed=1).obs, RegionParams(sigma=0.5))


def test_geojson_round_trip(tmp_path, result):
    path = tmp_path / "hars.geojson"
    write_hars(path, result.hars, {"sigma_m": 0.5})
    doc = json.loads(path.read_text())
    assert doc["properties"]["frame"] == "map" and doc["properties"]["units"] == "m"
    assert doc["properties"]["sigma_m"] == 0.5
    assert len(doc["features"]) == len(result.hars) > 0
    feat = doc["features"][0]
    ring = feat["geometry"]["coordinates"][0]
    assert ring[0] == ring[-1]
    assert feat["properties"]["n_positions"] == result.hars[0].n_positions
    back = read_regions(path)
    assert [n for n, _ in back] == [str(h.id) for h in result.hars]
    assert np.allclose(back[0][1], result.hars[0].polygon, atol=1e-6)


def test_read_regions_skips_passing_areas(tmp_path):
    sim = simulate_positions(60, seed=0)
    path = tmp_path / "marked.geojson"
    path.write_text(json.dumps(regions_to_geojson(sim.regions)))
    names = [n for n, _ in read_regions(path)]
    assert "corridor" not in names and "kitchen" in names
    assert "corridor" in [n for n, _ in read_regions(path, kinds=("passing",))]


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("{", "not a GeoJSON"),
        ('{"a": 1}', "FeatureCollection"),
        (
            '{"type": "FeatureCollection", "features": [{"geometry": {"type": "Point"}}]}',
            "not a Polygon",
        ),
    ],
)
def test_read_regions_errors(tmp_path, text, message):
    path = tmp_path / "r.geojson"
    path.write_text(text)
    with pytest.raises(SourceError, match=message):
        read_regions(path)


def test_write_to_unwritable_place_is_a_sink_error(tmp_path, result):
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(SinkError):
        write_hars(blocker / "x.geojson", result.hars)


def test_points_table_one_row_per_input_in_order(tmp_path, result):
    path = tmp_path / "points.csv"
    write_points(path, result)
    rows = list(csv.DictReader(path.open()))
    assert list(rows[0]) == ["t", "x", "y", "density", "kept", "cluster"]
    assert len(rows) == len(result.obs)
    assert [float(r["x"]) for r in rows] == result.obs.xy[:, 0].tolist()
    assert [int(r["cluster"]) for r in rows] == result.cluster.tolist()
    assert [int(r["kept"]) for r in rows] == result.kept.astype(int).tolist()
    d = np.array([float(r["density"]) for r in rows])
    assert np.allclose(d, result.density, equal_nan=True, rtol=1e-11)


def test_seconds_text_is_exact():
    assert ns_to_seconds_text(np.array([0, 1, -1_500_000_000, 1_700_000_000_123_456_789])) == [
        "0.000000000",
        "0.000000001",
        "-1.500000000",
        "1700000000.123456789",
    ]


def test_rrd_holds_positions_by_status_and_har_outlines(tmp_path, result):
    rr.set_strict_mode(True)
    path = tmp_path / "regions.rrd"
    write_regions_rrd(path, result)
    rows: dict[str, int] = {}
    times = []
    strips = None
    for chunk in RrdReader(path).stream().to_chunks():
        entity = str(chunk.entity_path).lstrip("/")
        batch = chunk.to_record_batch()
        if E.TIMELINE in batch.schema.names:
            times += batch.column(E.TIMELINE).cast("int64").to_pylist()
            assert "log_time" not in batch.schema.names
        if entity.startswith(E.POSITIONS) and not chunk.is_static:
            rows[entity] = rows.get(entity, 0) + chunk.num_rows
        if entity == E.HARS:
            strips = batch.column("LineStrips3D:strips").to_pylist()
    assert rows[E.POSITIONS_KEPT] == int(result.kept.sum())
    assert sum(rows.values()) == len(result.obs)
    assert min(times) == int(result.obs.t_ns.min()) and max(times) == int(result.obs.t_ns.max())
    assert strips is not None and len(strips[0]) == len(result.hars)
    first = np.array(strips[0][0])[:-1, :2]
    assert np.allclose(first, result.hars[0].polygon, atol=1e-5)


def test_positions_carry_no_text_and_each_har_one_label(tmp_path, result):
    """The status legend is the annotation context, so no position draws its label; a HAR's
    outline is labelled once with its id, area and what it holds."""
    from dataclasses import replace

    from harstream.sinks.rerun_draw import har_label

    rr.set_strict_mode(True)
    path = tmp_path / "regions.rrd"
    write_regions_rrd(path, result)
    show, labels = {}, None
    for chunk in RrdReader(path).stream().to_chunks():
        entity = str(chunk.entity_path).lstrip("/")
        batch = chunk.to_record_batch()
        if chunk.is_static and "Points3D:show_labels" in batch.schema.names:
            show[entity] = batch.column("Points3D:show_labels").to_pylist()[0]
        if entity == E.HARS:
            assert "LineStrips3D:labels" not in batch.schema.names  # labelled beside, once
        if entity == E.HAR_LABELS:
            labels = batch.column("Points3D:labels").to_pylist()[0]
    assert set(show) >= {E.POSITIONS_KEPT, E.POSITIONS_FILTERED, E.POSITIONS_REJECTED}
    assert all(v == [False] for v in show.values())
    assert len(labels) == len(result.hars)
    h = result.hars[0]
    assert (
        labels[0] == har_label(h) == f"HAR {h.id} · {h.area_m2:.1f} m² · {h.n_positions} positions"
    )
    sat = replace(h, dwell_s=2460.0)
    assert har_label(sat) == f"HAR {h.id} · {h.area_m2:.1f} m² · 41 min"
    assert har_label(replace(h, dwell_s=18.0)).endswith(" · 0.3 min")  # short dwell: a decimal


def _views(bp):
    import rerun.blueprint as rrb

    out, todo = [], [bp.root_container]
    while todo:
        x = todo.pop()
        if isinstance(x, rrb.View):
            out.append(x)
        elif isinstance(x, rrb.Container):
            todo += list(x.contents)
    return out


def test_the_blueprint_looks_down_on_the_map_plots_each_metric_and_follows_the_end():
    from harstream.sinks.blueprint import default_blueprint

    with_camera = {v.name for v in _views(default_blueprint((0.0, 0.0, 20.0, 10.0), True))}
    without = {v.name for v in _views(default_blueprint((0.0, 0.0, 20.0, 10.0), False))}
    metrics = {"positions per second", "share kept or dwelling (0-1)", "number of HARs"}
    metrics |= {"rate per HAR: observed, forecast"}
    assert without >= {"map (top-down)", "HAR events"} | metrics and "camera" not in without
    assert with_camera == without | {"camera"}
    (world,) = [
        v for v in _views(default_blueprint((0.0, 0.0, 20.0, 10.0))) if v.name == "map (top-down)"
    ]
    eye = world.properties["EyeControls3D"]
    at = eye.position.as_arrow_array().to_pylist()[0]
    assert at[0] == 10.0 and abs(at[1] - 5.0) < 0.1  # above the centre
    assert max(10.0, 20.0 / 1.5) < at[2] < 1.5 * max(10.0, 20.0 / 1.5)  # the map fills the view
    assert eye.look_target.as_arrow_array().to_pylist()[0] == [10.0, 5.0, 0.0]
    assert eye.eye_up.as_arrow_array().to_pylist()[0] == [0.0, 1.0, 0.0]  # north up
    assert default_blueprint().time_panel.play_state == "following"  # opens at the end
    regions = {v.name for v in _views(default_blueprint((0.0, 0.0, 20.0, 10.0), False, False))}
    assert regions == {"map (top-down)", "HAR table"}  # harstream regions: no stream views


def test_a_hars_rates_are_drawn_once_per_bin_however_often_they_are_given(tmp_path):
    """send_har_rates with what it drew so far: a fit of two bins, then of three, then the
    final one of three again: each bin end once on each series, the style once."""
    from harstream.sinks.rerun_draw import send_har_rates
    from harstream.temporal.forecast import forecast_place
    from harstream.temporal.series import BinSeries

    bin_ns = 900 * 10**9
    series = BinSeries(bin_ns)
    series.add(np.arange(3) * bin_ns + 1, dwell_s=[0.0, 300.0, 600.0], observed_s=900.0)
    path = tmp_path / "rates.rrd"
    rec = rr.RecordingStream("harstream-test")
    rec.save(path)
    done = None
    for t_ns, n in ((2 * bin_ns + 60 * 10**9, 2), (3 * bin_ns, 3), (3 * bin_ns, 3)):
        fit = forecast_place(series, t_ns, t_ns, compare=False).first_bins(n)
        done = send_har_rates(rec, 7, fit, t_ns, None, done)
    assert done == 3 * bin_ns
    rec.flush()
    rec.disconnect()
    times: dict[str, list[int]] = {}
    styles = 0
    for chunk in RrdReader(path).stream().to_chunks():
        entity = str(chunk.entity_path)
        if not entity.startswith(f"/{E.HAR_RATES}/7/"):
            continue
        if chunk.is_static:
            styles += 1
            continue
        times.setdefault(entity, []).extend(
            chunk.to_record_batch().column(E.TIMELINE).cast("int64").to_pylist()
        )
    want = [bin_ns, 2 * bin_ns, 3 * bin_ns]
    assert sorted(times[f"/{E.HAR_RATES}/7/forecast"]) == want
    assert sorted(times[f"/{E.HAR_RATES}/7/observed"]) == want
    assert styles == 2  # one per series, the first time
