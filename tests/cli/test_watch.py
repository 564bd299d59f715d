"""harstream watch: a recording written in parts into a watched folder, the watcher killed
(SIGKILL) between parts and started again, ends with what one harstream run of the whole file
gives; a state of another config is refused; SIGTERM ends a watch with everything written."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest
from rerun.chunk import RrdReader

from harstream.cli import main
from harstream.sim.recording import simulate_recording
from harstream.sinks import entities as E

WATCH = [sys.executable, "-m", "harstream", "watch"]


@pytest.fixture(scope="module")
def office(office_75s, tmp_path_factory):
    """A 75-s office bag and what harstream run makes of it."""
    tmp = tmp_path_factory.mktemp("watch")
    bag = office_75s.path
    assert main(["run", str(bag), "--out", str(tmp / "run.rrd"), "--quiet"]) == 0
    return bag, tmp


def _wait_for(pred, timeout=120.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return True
        time.sleep(0.2)
    return False


def _watch_to_the_end(args):
    """A watch in a child process, until 1 s without new data; it must end well."""
    done = subprocess.run(
        [*WATCH, *args, "--idle-exit", "1"], capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr


def _runs(state):
    try:
        return json.loads((state / "state.json").read_text())["runs"]
    except (OSError, ValueError, KeyError):
        return 0


def _same_as_the_run(state, ref):
    """The watch ended with what harstream run wrote: HARs, events, statuses, positions."""
    whole = json.loads((ref / "run.summary.json").read_text())
    watched_summary = json.loads((state / "summary.json").read_text())
    assert whole["hars"], "the reference run should find HARs"
    assert whole["series"]["hars"] and whole["series"]["bin_s"] == 900
    for key in ("hars", "series", "events", "by_status", "positions", "messages"):
        assert watched_summary[key] == whole[key], key
    assert (state / "positions.csv").read_bytes() == (ref / "run.positions.csv").read_bytes()


def _running(state):
    """The summary is a running watch's (not the last one's at its end)."""
    try:
        return json.loads((state / "summary.json").read_text()).get("running", False)
    except (OSError, ValueError):
        return False


def test_killed_between_parts_and_restarted_it_ends_as_one_run(office, tmp_path):
    bag, _ = office
    data = bag.read_bytes()
    watched, state = tmp_path / "watched", tmp_path / "state"
    watched.mkdir()
    growing = watched / "office.bag"
    cuts = [int(0.4 * len(data)), int(0.75 * len(data)), len(data)]
    growing.write_bytes(data[: cuts[0]])
    cfg = tmp_path / "often.toml"  # updates (and checkpoints) every 5 s of bag time
    cfg.write_text("recluster_every = 5\n")
    out = tmp_path / "ref" / "run.rrd"
    assert main(["run", str(bag), "--out", str(out), "--config", str(cfg), "--quiet"]) == 0
    ref = out.parent
    args = [str(watched), "--state", str(state), "--quiet", "--poll", "0.1", "--config", str(cfg)]
    _watch_to_the_end(args)
    assert _runs(state) == 1
    with growing.open("ab") as fh:
        fh.write(data[cuts[0] : cuts[1]])
    proc = subprocess.Popen(
        [*WATCH, *args, "--idle-exit", "120"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:  # killed once it has checkpointed (it goes on from the snapshot: the new part)
        assert _wait_for(lambda: _runs(state) == 2 and _running(state)), "no checkpoint"
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == -signal.SIGKILL
    assert "resuming" in proc.stderr.read()
    mid = json.loads((state / "summary.json").read_text())  # rewritten at each update
    assert mid["running"] and mid["reclusterings"] >= 1
    assert json.loads((state / "hars.geojson").read_text())["type"] == "FeatureCollection"
    with growing.open("ab") as fh:
        fh.write(data[cuts[1] :])
    _watch_to_the_end(args)
    _same_as_the_run(state, ref)
    assert json.loads((state / "summary.json").read_text())["leg_model"] == "real+sim"
    # the state folder forecasts its HARs from the series it kept
    code = main(["forecast", str(state), "--horizon", "1h", "--out", str(tmp_path / "f.json")])
    assert code == 0
    doc = json.loads((tmp_path / "f.json").read_text())
    whole = json.loads((ref / "run.summary.json").read_text())["series"]
    assert [h["id"] for h in doc["hars"]] == [h["id"] for h in whole["hars"]]
    assert doc["hars"][0]["bins"][0][3] == pytest.approx(whole["hars"][0]["observed_s"][0])
    doc = json.loads((state / "state.json").read_text())
    assert doc["finished"] and doc["runs"] == 3
    assert doc["inputs"] == [{"path": str(growing), "bytes_read": len(data), "done": True}]
    # a file from each watch's start: the first's, then from the bag time each resumed at
    files = sorted(state.glob("*.rrd"))
    assert files[0].name == "2026-01-05T09-00-00Z.rrd" and 2 <= len(files) <= 3, files
    assert not list(state.glob("*.partial"))
    for f in files:  # each readable, the map in each
        entities = {str(c.entity_path).lstrip("/") for c in RrdReader(f).stream().to_chunks()}
        assert E.MAP in entities and E.HARS in entities, f


def test_a_state_of_another_config_is_refused_in_one_line(office, tmp_path, capsys):
    bag, _ = office
    state = tmp_path / "state"
    assert main(["watch", str(bag), "--state", str(state), "--idle-exit", "0.5", "--quiet"]) == 0
    capsys.readouterr()
    cfg = tmp_path / "c.toml"
    cfg.write_text("recluster_every = 10\n")
    code = main(["watch", str(bag), "--state", str(state), "--config", str(cfg), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert code == 1 and len(err.splitlines()) == 1 and "made with another config" in err
    (state / "state.json").write_text("{not json")
    assert main(["watch", str(bag), "--state", str(state), "--quiet"]) == 1
    assert "not a harstream watch state" in capsys.readouterr().err
    assert main(["watch", str(tmp_path / "nowhere"), "--state", str(state)]) == 1
    assert "no such file or folder to watch" in capsys.readouterr().err


def test_sigterm_ends_the_watch_and_writes_everything(office, tmp_path, capsys):
    bag, _ = office
    watched, state = tmp_path / "watched", tmp_path / "state"
    watched.mkdir()
    (watched / "office.bag").write_bytes(bag.read_bytes())
    proc = subprocess.Popen(
        [*WATCH, str(watched), "--state", str(state), "--quiet"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert _wait_for(lambda: _runs(state) == 1), "the watch never checkpointed"
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert "recording: " in out
    assert json.loads((state / "state.json").read_text())["finished"]
    for name in ("hars.geojson", "positions.csv", "summary.json"):
        assert (state / name).stat().st_size > 0
    assert len(list(state.glob("*.rrd"))) == 1
    # the watch's folder is a report's input as it stands: its segment, its summary
    assert main(["report", str(state), "--no-snapshots"]) == 0
    html = (state / "report.html").read_text()
    hars = json.loads((state / "summary.json").read_text())["hars"]
    assert hars and all(f"<td>HAR {h['id']}</td>" in html for h in hars)
    capsys.readouterr()
    assert main(["report", str(watched)]) == 1  # a folder with no .rrd: one line
    err = capsys.readouterr().err.strip()
    assert "a folder with no .rrd" in err and "\n" not in err


def test_half_life_makes_old_presence_fade(office, tmp_path, capsys):
    from harstream.engine.values import DURATION, KindError

    assert [DURATION(t) for t in ("90", "90s", "30m", "12h", "7d", "2w", 60)] == [
        90.0,
        90.0,
        1800.0,
        43200.0,
        604800.0,
        1209600.0,
        60.0,
    ]
    for bad in ("0", "-5m", "soon", "nan", "infs", True, 0):
        with pytest.raises(KindError, match="must be a duration"):
            DURATION(bad)
    bag, ref = office
    out = tmp_path / "decay.rrd"
    assert main(["run", str(bag), "--out", str(out), "--half-life", "20s", "--quiet"]) == 0
    decayed = json.loads(out.with_name("decay.summary.json").read_text())
    whole = json.loads((ref / "run.summary.json").read_text())
    assert decayed["params"]["half_life_s"] == 20.0 and whole["params"]["half_life_s"] is None
    # 75 s of bag time at a 20-s half-life: what was learnt early counts for little
    assert decayed["totals"]["dwell_person_s"] < 0.6 * whole["totals"]["dwell_person_s"]
    assert main(["run", str(bag), "--half-life", "soon"]) == 2
    assert "--half-life: must be a duration" in capsys.readouterr().err


def _viewer(port):
    """A headless viewer listening on ``port``, or a skip saying why there is none."""
    rx = pytest.importorskip("rerun.experimental")
    exe = os.path.join(os.path.dirname(sys.executable), "rerun")
    os.environ.setdefault("XDG_RUNTIME_DIR", "/tmp")
    try:
        viewer = rx.ViewerClient.spawn(headless=True, port=port, executable_path=exe)
    except (RuntimeError, OSError, TimeoutError) as err:
        pytest.skip(f"no headless viewer here: {err}")
    try:  # a viewer with no adapter to draw with dies at its first frame: draw one
        viewer.take_screenshot(max_size=64)
    except Exception as err:  # whatever the client raises for a viewer gone
        pytest.skip(f"no headless viewer here (it ended at once: no Vulkan adapter?): {err}")
    return viewer


def _free_port():
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _shown(viewer, end_ns):
    recs = viewer.get_state().recordings
    return any(r.timelines and r.timelines[0].end == end_ns for r in recs)


def test_a_live_watch_shows_in_a_viewer_it_connects_to_or_that_connects_to_it(office, tmp_path):
    bag, ref = office
    end = json.loads((ref / "run.summary.json").read_text())["end_ns"]
    port = _free_port()
    viewer = _viewer(port)
    try:  # --connect: into a viewer started with rerun --port P
        url = f"rerun+http://127.0.0.1:{port}/proxy"
        done = subprocess.run(
            [
                *WATCH,
                str(bag),
                "--state",
                str(tmp_path / "a"),
                "--idle-exit",
                "1",
                "--quiet",
                "--connect",
                url,
            ],
            capture_output=True,
            text=True,
            timeout=300,
            check=False,
        )
        assert done.returncode == 0, done.stderr
        assert _wait_for(lambda: _shown(viewer, end), 60), viewer.get_state().recordings
    finally:
        viewer.quit()
    serve = _free_port()  # --serve: a viewer connects to the watch (127.0.0.1 only)
    viewer = _viewer(_free_port())  # started first: the watch ends 4 s after its data
    proc = subprocess.Popen(
        [
            *WATCH,
            str(bag),
            "--state",
            str(tmp_path / "b"),
            "--idle-exit",
            "4",
            "--quiet",
            "--serve",
            str(serve),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert _wait_for(lambda: _runs(tmp_path / "b") == 1), "the watch never checkpointed"
        viewer.open(f"rerun+http://127.0.0.1:{serve}/proxy")
        assert _wait_for(lambda: _shown(viewer, end), 60), viewer.get_state().recordings
    finally:
        viewer.quit()
        proc.terminate()
        _, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    assert f"rerun --connect rerun+http://127.0.0.1:{serve}/proxy" in err


def test_segments_are_files_of_their_own_that_together_hold_the_run(office, tmp_path):
    from tests.engine.test_stream import read_rrd

    bag, ref = office
    state = tmp_path / "state"
    args = [str(bag), "--state", str(state), "--idle-exit", "0.5", "--segment", "30s", "--quiet"]
    assert main(["watch", *args]) == 0
    names = sorted(p.name for p in state.glob("*.rrd"))
    assert names == [
        "2026-01-05T09-00-00Z.rrd",
        "2026-01-05T09-00-30Z.rrd",
        "2026-01-05T09-01-00Z.rrd",
    ]
    summary = json.loads((state / "summary.json").read_text())
    assert [os.path.basename(p) for p in summary["outputs"]["rrd_segments"]] == names
    whole = read_rrd(ref / "run.rrd")
    parts = [read_rrd(state / n) for n in names]
    start = summary["start_ns"]
    for k, part in enumerate(parts):  # each: its own map and status legend, its own time
        assert part["static"]["/world/map"] == 1 and part["static"]["/world/positions"] == 1
        times = [  # positions go to the segment of the update that decided them: not here
            t for e, ts in part["times"].items() if not e.startswith("/world/positions") for t in ts
        ]
        lo, hi = start + k * 30 * 10**9, start + (k + 1) * 30 * 10**9
        assert min(times) >= lo - 10**9  # a scan waits up to its latency for TF
        assert max(times) <= hi + 30 * 10**9  # up to the update that ended the segment
    for entity in ("/world/positions/dwell", "/world/hars", "/camera/image", "/world/scan"):
        assert sum(p["rows"][entity] for p in parts) == whole["rows"][entity], entity


def test_a_watch_writes_hour_files_by_default_and_one_file_when_asked():
    """A watch runs for weeks: by default its .rrd is a file per hour of bag time (a viewer
    opens each whole, and the footer Rerun keeps in memory per file stays small)."""
    from harstream.cli import build_parser

    p = build_parser()
    assert p.parse_args(["watch", "x", "--state", "s"]).segment == 3600.0
    assert p.parse_args(["watch", "x", "--state", "s", "--segment", "none"]).segment is None
    assert p.parse_args(["watch", "x", "--state", "s", "--segment", "1d"]).segment == 86400.0


def test_a_resumed_watch_goes_on_from_its_snapshot_without_reading_done_files(tmp_path):
    """Two bags one after the other: the first watched to its end, then overwritten (as a
    rotation might) before the second arrives; the watch started again does not read it."""
    from harstream.sim.recording import START_NS

    parts = [
        simulate_recording(tmp_path / f"{name}.bag", "bag", length, seed, start_ns=start).path
        for name, length, seed, start in (
            ("a", 75.0, 2, START_NS),
            ("b", 30.0, 5, START_NS + 75 * 10**9),
        )
    ]
    cfg = tmp_path / "often.toml"
    cfg.write_text("recluster_every = 5\n")
    ref = tmp_path / "ref"
    run = ["run", *map(str, parts), "--out", str(ref / "run.rrd"), "--config", str(cfg)]
    assert main([*run, "--quiet"]) == 0
    watched, state = tmp_path / "watched", tmp_path / "state"
    watched.mkdir()
    (watched / "a.bag").write_bytes(parts[0].read_bytes())
    args = [str(watched), "--state", str(state), "--quiet", "--poll", "0.1", "--config", str(cfg)]
    _watch_to_the_end(args)
    assert (state / "snapshot.npz").exists()
    (watched / "a.bag").write_bytes(b"\0" * parts[0].stat().st_size)  # no longer a bag
    (watched / "b.bag").write_bytes(parts[1].read_bytes())
    done = subprocess.run(
        [*WATCH, *args, "--idle-exit", "1"], capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    assert "from its snapshot" in done.stderr and "1 recording(s) done" in done.stderr
    _same_as_the_run(state, ref)


def test_a_snapshot_of_another_build_is_not_used_the_inputs_are_replayed(
    office, tmp_path, capsys, monkeypatch
):
    from harstream.sinks import watch_state

    bag, _ = office
    state = tmp_path / "state"
    args = ["watch", str(bag), "--state", str(state), "--idle-exit", "0.5", "--quiet"]
    assert main(args) == 0
    first = json.loads((state / "summary.json").read_text())
    capsys.readouterr()
    monkeypatch.setattr(watch_state, "build_digest", lambda: "another")
    assert main(args) == 0
    err = capsys.readouterr().err
    assert "snapshot.npz is of another build" in err and "replaying the 1 recording" in err
    again = json.loads((state / "summary.json").read_text())
    assert again["hars"] == first["hars"] and again["positions"] == first["positions"]
