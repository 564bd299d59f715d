"""``harstream run``: recordings streamed into an .rrd, HARs, a positions table and a summary.

The .rrd files are read back with rerun's own RrdReader.
"""

from __future__ import annotations

import csv
import json
import warnings
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from rerun.chunk import RrdReader

from harstream.cli import main
from harstream.engine.config import RunConfig
from harstream.engine.regions import RegionParams
from harstream.engine.stream import Engine
from harstream.geometry.polygon import contains
from harstream.sim.recording import simulate_recording
from harstream.sinks import entities as E
from harstream.sinks.geojson import read_regions
from harstream.sinks.rerun_sink import RerunSink
from harstream.sources.recording import Recording
from tests.conftest import shared
from tests.engine import office_bag

DONE_WHEN = ["--sigma", "0.5", "--theta", "0.4", "--eps", "1.4", "--min-pts", "3"]
THESIS = ["--method", "thesis", *DONE_WHEN]


def read_rrd(path: Path) -> dict:
    """Per entity: rows (non-static), static rows, bag times, and the last HAR strips."""
    rows: Counter = Counter()
    static: Counter = Counter()
    times: dict[str, list[int]] = {}
    columns: dict[str, set[str]] = {}
    strips = []
    for chunk in RrdReader(path).stream().to_chunks():
        entity = str(chunk.entity_path)
        batch = chunk.to_record_batch()
        columns.setdefault(entity, set()).update(batch.schema.names)
        if chunk.is_static:
            static[entity] += chunk.num_rows
            continue
        rows[entity] += chunk.num_rows
        assert "log_time" not in batch.schema.names and "log_tick" not in batch.schema.names
        t = batch.column(E.TIMELINE).cast("int64").to_pylist()
        times.setdefault(entity, []).extend(t)
        if entity == "/" + E.HARS:
            col = batch.column("LineStrips3D:strips").to_pylist()
            strips += sorted(zip(t, col, strict=True), key=lambda x: x[0])
    return {"rows": rows, "static": static, "times": times, "strips": strips, "columns": columns}


def run_cli(tmp: Path, recording: Path, *extra: str) -> tuple[dict[str, Path], str]:
    out = {
        "rrd": tmp / "run.rrd",
        "hars": tmp / "run.hars.geojson",
        "positions": tmp / "run.positions.csv",
        "summary": tmp / "run.summary.json",
    }
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(["run", str(recording), "--out", str(out["rrd"]), "--quiet", *extra])
    assert code == 0
    return out, buf.getvalue()


@pytest.fixture(scope="module", params=["presence", "thesis"])
def sim_run(request, office_75s, office_75s_run, tmp_path_factory):
    """The simulated office run with the defaults (presence) and with the thesis method."""
    if request.param == "presence":
        return office_75s, *office_75s_run
    tmp = tmp_path_factory.mktemp("simrun")
    return office_75s, *run_cli(tmp, office_75s.path, *THESIS, "--recluster-every", "20")


def test_sim_run_rrd_has_every_entity_and_spans_the_recording(sim_run):
    sim, out, text = sim_run
    rrd = read_rrd(out["rrd"])
    rows = rrd["rows"]
    for entity in (E.IMAGE, E.BOXES, E.SCAN, E.ROBOT, E.ROBOT_PATH, E.HARS, E.EVENTS):
        assert rows["/" + entity] > 0, entity
    assert rrd["static"]["/" + E.MAP] == 1 and "GridMap:data" in rrd["columns"]["/" + E.MAP]
    assert "EncodedImage:blob" in rrd["columns"]["/" + E.IMAGE]
    with Recording([sim.path]) as rec:
        start, end = rec.start_ns, rec.end_ns
        n_images = next(t.count for t in rec.topics if t.role == "camera")
    all_t = [t for ts in rrd["times"].values() for t in ts]
    assert min(all_t) >= start and max(all_t) == end  # the final re-clustering is at the end
    assert min(rrd["times"]["/" + E.ROBOT]) - start < 1e9
    assert rows["/" + E.IMAGE] == n_images
    summary = json.loads(out["summary"].read_text())
    assert summary["start_ns"] == start and summary["end_ns"] == end
    # one HAR table, outline set and heatmap per re-clustering: every 20 s and at the end
    assert rows["/" + E.HAR_TABLE] == summary["reclusterings"] == 75 // 20 + 1
    assert rows["/" + E.HARS] == summary["reclusterings"]
    assert "recording:" in text and str(out["rrd"]) in text


def test_sim_run_positions_agree_between_rrd_table_and_geojson(sim_run):
    _, out, _ = sim_run
    rrd = read_rrd(out["rrd"])
    summary = json.loads(out["summary"].read_text())
    with out["positions"].open() as fh:
        table = list(csv.DictReader(fh))
    thesis = summary["method"] == "thesis"
    columns = ["t", "x", "y", "source", "status", "density", "cluster", "score"]
    if not thesis:
        columns = ["t", "x", "y", "source", "status", "track", "rate", "cluster", "score"]
    assert table and list(table[0]) == columns
    drawable = [r for r in table if r["x"] != ""]
    paths = (
        (E.POSITIONS_KEPT, E.POSITIONS_FILTERED)
        if thesis
        else (E.POSITIONS_DWELL, E.POSITIONS_TRANSIT)
    )
    extra = () if thesis else (E.POSITIONS_UNKNOWN,)
    n_rrd = sum(rrd["rows"].get("/" + p, 0) for p in (*paths, *extra, E.POSITIONS_REJECTED))
    assert n_rrd == len(drawable) > 0
    assert all(rrd["rows"]["/" + p] > 0 for p in paths)
    clustered = [r for r in table if int(r["cluster"]) >= 0]
    if thesis:
        assert clustered and all(r["status"] == "kept" for r in clustered)
        assert len(clustered) == sum(h["n_positions"] for h in summary["hars"])
    else:
        # a HAR's positions are the dwell detections in its cells; every one has a track
        dwell_in = [r for r in clustered if r["status"] == "dwell"]
        assert len(dwell_in) == sum(h["n_positions"] for h in summary["hars"]) > 0
        assert all(int(r["track"]) > 0 for r in table if r["status"] in ("dwell", "transit"))
        for h in summary["hars"]:
            assert h["rate_low"] > 0.08 and h["dwell_s"] > 0 and h["observed_s"] > 10
            assert 1.0 < h["area_m2"] < 6.0
        assert summary["params"]["rate_threshold"] == 0.05
        for entity in (E.COVERAGE, E.RATE, E.DENSITY):
            assert rrd["rows"]["/" + entity] == summary["reclusterings"], entity
    assert sum(summary["by_status"].values()) == len(table)
    # the last outlines in the .rrd are the HARs in the GeoJSON
    regions = read_regions(out["hars"])
    last_t = max(t for t, _ in rrd["strips"])
    last = next(s for t, s in rrd["strips"] if t == last_t)
    assert len(last) == len(regions) == len(summary["hars"]) > 0
    for strip, (name, poly) in zip(last, regions, strict=True):
        assert np.allclose(np.array(strip)[:-1, :2], poly, atol=1e-5), name


@pytest.mark.parametrize(
    ("kind", "method"), [("bag", "presence"), ("mcap", "presence"), ("bag", "thesis")]
)
def test_independent_office_recording_finds_the_desks_not_the_corridor(tmp_path, kind, method):
    """Not written by harstream: people_msgs in base_link, TF map -> odom -> base_link."""
    path = office_bag.write(tmp_path / ("office.bag" if kind == "bag" else "office"), kind)
    out, _ = run_cli(tmp_path, path, *(THESIS if method == "thesis" else []))
    hars = json.loads(out["summary"].read_text())["hars"]
    centroids = np.array([h["centroid"] for h in hars])
    near_desk = [np.hypot(*(centroids - d).T).min() < 0.3 for d in office_bag.DESKS]
    assert sum(near_desk) == 4 and len(hars) == 4  # README: all four desks, either method
    assert not contains(office_bag.CORRIDOR, centroids).any()
    rrd = read_rrd(out["rrd"])
    assert rrd["static"]["/" + E.MAP] == 1
    used = E.POSITIONS_KEPT if method == "thesis" else E.POSITIONS_DWELL
    assert rrd["rows"]["/" + used] > 0 and rrd["rows"]["/" + E.HARS] > 0
    all_t = [t for ts in rrd["times"].values() for t in ts]
    with Recording([path]) as rec:
        assert max(all_t) == rec.end_ns and min(all_t) - rec.start_ns < 1e9


def test_independent_raw_laser_recording(tmp_path, capsys):
    """Not written by harstream: a ray-cast LaserScan in base_laser, TF map -> odom ->
    base_link; the one default leg model, without a word about it."""
    path = office_bag.write(tmp_path / "laser.bag", "bag", sensor="laser")
    out, _ = run_cli(tmp_path, path)
    assert "leg model" not in capsys.readouterr().err
    summary = json.loads(out["summary"].read_text())
    assert summary["leg_model"] == "real+sim" and summary["by_source"]["laser"] > 200
    centroids = np.array([h["centroid"] for h in summary["hars"]])
    # README: three desks (the fourth is seen only through a doorway), nothing else
    near = [np.hypot(*(centroids - d).T).min() < 0.3 for d in office_bag.DESKS]
    assert sum(near) == 3 and len(centroids) == 3
    assert not contains(office_bag.CORRIDOR, centroids).any()
    rrd = read_rrd(out["rrd"])
    assert rrd["rows"]["/" + E.SCAN] > 0 and rrd["static"]["/" + E.MAP] == 1


def test_same_input_same_content(tmp_path):
    path = office_bag.write(tmp_path / "office.bag", "bag", duration=60.0)
    a, _ = run_cli(tmp_path / "a", path, *DONE_WHEN)
    b, _ = run_cli(tmp_path / "b", path, *DONE_WHEN)
    assert a["positions"].read_bytes() == b["positions"].read_bytes()
    assert a["hars"].read_bytes() == b["hars"].read_bytes()
    ra, rb = read_rrd(a["rrd"]), read_rrd(b["rrd"])
    assert ra["rows"] == rb["rows"]
    assert {k: sorted(v) for k, v in ra["times"].items()} == {
        k: sorted(v) for k, v in rb["times"].items()
    }
    assert ra["strips"] == rb["strips"]


def test_the_three_formats_give_the_same_run(tmp_path):
    tables = []
    for fmt in ("bag", "mcap", "db3"):
        sim = simulate_recording(
            tmp_path / f"o_{fmt}{'.bag' if fmt == 'bag' else ''}", fmt, 30.0, 5
        )
        cfg = RunConfig(regions=RegionParams(sigma=0.5), recluster_every=10.0)
        result = Engine(cfg).run([sim.path])
        assert len(result.regions.obs) > 0
        tables.append(
            (
                result.regions.obs.t_ns.tolist(),
                result.regions.obs.xy.round(9).tolist(),
                result.regions.status.tolist(),
            )
        )
    assert tables[0] == tables[1] == tables[2]


def test_engine_memory_is_not_the_recording(tmp_path):
    """The queue of sensor messages stays small: it holds about latency (1 s) + 2 s of bag time."""
    sim = simulate_recording(tmp_path / "o.bag", "bag", 30.0, 1)
    eng = Engine(RunConfig(regions=RegionParams(sigma=0.5)))
    longest = 0
    original = eng._drain

    def watching(until):
        nonlocal longest
        longest = max(longest, len(eng._pending))
        original(until)

    eng._drain = watching
    eng.run([sim.path])
    # scans 10 Hz + camera and depth 2 Hz over <= 3 s, plus one tick of slack
    assert 0 < longest <= (10 + 2 + 2) * 4


def test_real_leg_tracker_bag_without_tf_runs_in_the_laser_frame(tmp_path, capsys):
    bag = shared("laser/leg_tracker/demo_stationary_simple_environment.bag")
    out, _ = run_cli(tmp_path, bag)
    assert "no TF in the recording: positions stay in the laser frame" in capsys.readouterr().err
    summary = json.loads(out["summary"].read_text())
    assert summary["world_frame"] == "laser"
    assert summary["by_source"]["laser"] > 10 and summary["scans"] == 1265
    rrd = read_rrd(out["rrd"])
    assert rrd["rows"]["/" + E.SCAN] > 0 and "/" + E.IMAGE not in rrd["rows"]


def test_config_file_and_flags(tmp_path):
    path = office_bag.write(tmp_path / "office.bag", "bag", duration=40.0)
    cfg = tmp_path / "run.toml"
    cfg.write_text('sigma = 0.7\ntheta = 0.5\nrecluster_every = 10\nsources = ["positions"]\n')
    out, _ = run_cli(tmp_path, path, "--config", str(cfg), "--theta", "0.3", "--method", "thesis")
    s = json.loads(out["summary"].read_text())
    assert s["params"]["sigma_m"] == 0.7 and s["params"]["theta"] == 0.3  # the flag wins
    assert s["reclusterings"] == 4  # at 10, 20 and 30 s, and at the end (39.95 s)
    cfg.write_text('method = "presence"\nrate_threshold = 0.2\nsigma = 0.6\n')
    out, _ = run_cli(tmp_path, path, "--config", str(cfg), "--min-observed", "15")
    s = json.loads(out["summary"].read_text())
    assert s["method"] == "presence" and s["params"]["rate_threshold"] == 0.2
    assert s["params"]["sigma_m"] == 0.6 and s["params"]["min_observed_s"] == 15


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--topic", "scan=/nope"], "unknown topic /nope"),
        (["--sources", "camera"], "nothing to detect people in"),
        (["--sources", "sonar"], "--sources: must be a list (or comma-separated text) of camera"),
        (["--config", "missing.toml"], "--config: no such file: missing.toml"),
        (["--detector", "onnx"], "needs --model"),
    ],
)
def test_bad_input_is_one_line(tmp_path, capsys, args, needle):
    path = office_bag.write(tmp_path / "office.bag", "bag", duration=5.0)
    code = main(["run", str(path), "--out", str(tmp_path / "x.rrd"), "--quiet", *args])
    err = capsys.readouterr().err.strip().splitlines()
    assert code != 0
    assert len(err) == 1 and needle in err[0], err


def test_bad_toml_key(tmp_path, capsys):
    path = office_bag.write(tmp_path / "office.bag", "bag", duration=5.0)
    cfg = tmp_path / "run.toml"
    cfg.write_text("sigmaa = 1\n")
    assert main(["run", str(path), "--config", str(cfg), "--quiet"]) == 2
    assert "unknown key(s) sigmaa" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("toml", "needle"),
    [
        ("topics = 5\n", "topics must be ROLE=TOPIC (a config: a table of role = topic)"),
        ("sources = 5\n", "sources must be a list (or comma-separated text) of camera"),
        ("min_pts = 9223372036854775807\n", "min_pts must be an integer from 1 to 1,000,000"),
        ("min_pts = 2.5\n", "min_pts must be an integer"),
        ("recluster_every = 1e-9\n", "recluster_every must be >= 0.1 s"),
        ("sigma = true\n", "sigma must be a number > 0 or 'auto', got True"),
        ("eps = 1e300\nmethod = 'thesis'\n", "eps must be at most 1000 m"),
        ('no_heatmap = "yes"\n', "no_heatmap must be true or false"),
    ],
)
def test_bad_toml_values_are_one_line(tmp_path, capsys, toml, needle):
    """Found by a hostile user: a TypeError, an 'array is too big', a run that never ends."""
    path = office_bag.write(tmp_path / "office.bag", "bag", duration=5.0)
    cfg = tmp_path / "run.toml"
    cfg.write_text(toml)
    code = main(
        ["run", str(path), "--config", str(cfg), "--out", str(tmp_path / "x.rrd"), "--quiet"]
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and needle in err[0], err


def test_a_stamp_from_1970_does_not_blow_up_the_robot_path(tmp_path):
    """Found by mutating bags: a TF stamped near 0 before 2023's messages made the robot-path
    sampler allocate 132 GiB."""
    from tests.sources import factory

    def early(store):
        return [("/tf", "tf2_msgs/msg/TFMessage", 1_000_000_000, factory.tf(store, 10**9, 0.0))]

    bag = factory.write_ros1(tmp_path / "early.bag", extra=early)
    code = main(["run", str(bag), "--out", str(tmp_path / "x.rrd"), "--quiet"])
    assert code == 0
    assert (tmp_path / "x.rrd").stat().st_size > 0


def test_missing_recording(tmp_path, capsys):
    assert main(["run", str(tmp_path / "nope.bag")]) == 1
    assert "no such recording" in capsys.readouterr().err


def test_sink_is_closed_and_valid_when_the_run_fails(tmp_path):
    """A recording that breaks mid-way leaves an .rrd that reads back."""
    sim = simulate_recording(tmp_path / "o.bag", "bag", 20.0, 1)
    data = sim.path.read_bytes()
    cut = tmp_path / "cut.bag"
    cut.write_bytes(data[: len(data) // 2])
    rrd = tmp_path / "cut.rrd"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sink = RerunSink(rrd)
        try:
            result = Engine(RunConfig(regions=RegionParams(sigma=0.5)), sink).run([cut])
        finally:
            sink.close()
    assert result.end_ns - result.start_ns > 0
    assert read_rrd(rrd)["rows"]["/" + E.SCAN] > 0


def test_pose_arrays_without_stamp_frame_or_tf(tmp_path, capsys):
    """A bare PoseArray topic (stamp 0, no frame id, no TF) still gives positions and HARs."""
    from rosbags.rosbag1 import Writer

    from harstream.sources.types import base_store

    store = base_store(True)
    T = store.types
    rng = np.random.default_rng(0)
    path = tmp_path / "poses.bag"
    with Writer(path) as w:
        conn = w.add_connection("/people", "geometry_msgs/msg/PoseArray", typestore=store)
        for k in range(200):
            poses = [
                T["geometry_msgs/msg/Pose"](
                    position=T["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=0.0),
                    orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
                )
                for x, y in rng.normal([2.0, 1.0], 0.1, (2, 2))
            ]
            header = T["std_msgs/msg/Header"](
                seq=0, stamp=T["builtin_interfaces/msg/Time"](sec=0, nanosec=0), frame_id=""
            )
            msg = T["geometry_msgs/msg/PoseArray"](header=header, poses=poses)
            t = office_bag.T0 + k * 200_000_000
            w.write(conn, t, store.serialize_ros1(msg, "geometry_msgs/msg/PoseArray"))
    for extra in ([], THESIS):
        out, _ = run_cli(tmp_path, path, *extra)
        err = capsys.readouterr().err
        if not extra:  # (Python shows a warning once per process)
            assert "header stamps are 0; bag time used" in err and "no frame id" in err
        s = json.loads(out["summary"].read_text())
        used = "kept" if extra else "dwell"
        assert s["positions"] == 400 and s["by_status"][used] > 300
        assert len(s["hars"]) == 1 and np.allclose(s["hars"][0]["centroid"], [2.0, 1.0], atol=0.1)


def test_positions_table_as_parquet(tmp_path):
    import pyarrow.parquet as pq

    path = office_bag.write(tmp_path / "office.bag", "bag", duration=30.0)
    out, _ = run_cli(tmp_path, path, *THESIS, "--positions-out", str(tmp_path / "p.parquet"))
    table = pq.read_table(tmp_path / "p.parquet").to_pydict()
    summary = json.loads(out["summary"].read_text())
    assert len(table["t_ns"]) == summary["positions"] > 0
    assert set(table) == {"t_ns", "x", "y", "source", "status", "density", "cluster", "score"}
    assert sum(s == "kept" for s in table["status"]) == summary["by_status"]["kept"]
    out, _ = run_cli(tmp_path, path, "--positions-out", str(tmp_path / "q.parquet"))
    table = pq.read_table(tmp_path / "q.parquet").to_pydict()
    summary = json.loads(out["summary"].read_text())
    assert list(table) == [
        "t_ns",
        "x",
        "y",
        "source",
        "status",
        "track",
        "rate",
        "cluster",
        "score",
    ]
    assert sum(s == "dwell" for s in table["status"]) == summary["by_status"]["dwell"] > 0


def test_map_to_odom_at_one_hertz_loses_nothing(tmp_path):
    """Localisation often publishes map -> odom slowly; the queue waits for it (no no_tf)."""
    path = office_bag.write(tmp_path / "slow.bag", "bag", duration=60.0, map_every=20)
    out, _ = run_cli(tmp_path, path, *DONE_WHEN)
    s = json.loads(out["summary"].read_text())
    assert "no_tf" not in s["by_status"] and s["positions"] > 100


@pytest.mark.parametrize("with_sink", [False, True])
def test_positions_spilled_to_disk_give_the_same_run(tmp_path, with_sink):
    """A long run keeps only the recent positions in memory (the rest in a temporary file):
    the same statuses, tracks, rates, clusters and HARs as keeping them all."""
    from harstream.engine.store import PositionStore

    sim = simulate_recording(tmp_path / "o.bag", "bag", 40.0, 3, sensors=("people",))
    cfg = RunConfig(recluster_every=5.0)
    runs = []
    for keep in (None, 16):
        sink = RerunSink(tmp_path / f"{keep}.rrd") if with_sink else None
        eng = Engine(cfg, sink)
        if keep is not None:
            eng.store = PositionStore(spill=True, keep=keep)
        r = eng.run([sim.path]).regions
        if sink is not None:
            sink.close()
        runs.append((eng.store.base, r))
    (base0, a), (base1, b) = runs
    assert base0 == 0 < base1  # the small store did spill
    assert len(a.obs) == len(b.obs) > 100
    np.testing.assert_array_equal(a.obs.t_ns, b.obs.t_ns)
    np.testing.assert_array_equal(a.obs.xy, b.obs.xy)
    for name in ("status", "track", "rate", "cluster"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert [h.cells.tolist() for h in a.hars] == [h.cells.tolist() for h in b.hars]


def test_scans_come_in_batches_of_6_s_once_the_leg_model_is_loaded(tmp_path):
    """Without images, scans are processed 6 s of bag time at a time once the leg model is
    loaded (a re-clustering cuts one short), a named model or the default alike; the batches
    cover every scan."""
    from harstream.engine.stream import SCAN_TICK_NS, TICK_NS

    path = office_bag.write(tmp_path / "laser.bag", "bag", duration=60.0, sensor="laser")
    sizes: dict[str, list[int]] = {}
    for model in ("real", None):
        eng = Engine(RunConfig(leg_model=model))
        stage, seen = eng._laser_stage, []

        def counted(msgs, place, stage=stage, seen=seen):
            seen.append(len(msgs))
            return stage(msgs, place)

        counted.reach_by_frame = stage.reach_by_frame  # type: ignore[attr-defined]
        eng._laser_stage = counted
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = eng.run([path])
        assert sum(seen) == res.stats.scans == res.stats.messages["scan"]
        sizes[str(model)] = seen
    hz = sum(sizes["None"]) / 60.0
    assert SCAN_TICK_NS == 3 * TICK_NS
    for named in sizes.values():
        assert max(named) <= 6 * hz + 2
        assert sum(abs(n - 6 * hz) <= 2 for n in named) >= len(named) / 2
        assert abs(named[1] - 6 * hz) <= 2
