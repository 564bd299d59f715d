"""Every option of every command, through ``main()``: at least once with a valid value (and
what it did), and with a bad one (one line on stderr, exit 2); every config-file key the same.

The options are read from ``build_parser()``: a new option without a valid case here fails
``test_every_option_has_a_valid_case``. The run options (``engine.config.OPTIONS``) are shared
by run, watch, batch, regions and eval; run takes each one alone, the others take them together.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import re
import socket
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from harstream.cli import build_parser, main
from harstream.cli.common import options_of
from harstream.engine.config import (
    BY_KEY,
    KEYS,
    SOURCES,
    build_config,
    config_options,
    read_values,
)
from harstream.errors import HarstreamError
from harstream.perception.leg_model import default_model_path
from tests.conftest import SHARED

YOLOX = SHARED / "models/yolox_nano/yolox_nano.onnx"
IMAGE = SHARED / "images/basketball1.png"
LEGS = SHARED / "laser/leg_tracker"
MOVING = SHARED / "laser/leg_tracker_benchmarks/general_tracking_moving_1.bag"


def _commands() -> dict[str, argparse.ArgumentParser]:
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


COMMANDS = _commands()


def _options(command: str) -> list[argparse.Action]:
    return [
        a
        for a in COMMANDS[command]._actions
        if a.option_strings and not isinstance(a, argparse._HelpAction)
    ]


def _main(argv: list[str]) -> tuple[int, str, str]:
    """main() in this process: exit code, stdout, stderr."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


def _needs(*paths: Path) -> None:
    for p in paths:
        if not p.exists():
            pytest.skip(f"needs {p} (real data, not in this checkout)")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def files(short_sim, positions_bag, free_map) -> dict[str, str]:
    """What the placeholders of the cases stand for."""
    return {
        "sim": str(short_sim.path),
        "truth": str(short_sim.truth),
        "pos": str(positions_bag),
        "map": str(free_map),
        "legs": str(default_model_path("real+sim")),  # an ONNX file train-legs wrote
        "yolox": str(YOLOX),
        "image": str(IMAGE),
        "shared_legs": str(LEGS),
        "moving": str(MOVING),
    }


def _fill(words: tuple[str, ...] | list[str], files: dict[str, str], out: Path) -> list[str]:
    return [w.format(out=out, **files) for w in words]


def _beats_the_paper(got: dict[str, Any]) -> bool:
    """The Moving Robot bag, part 1, against the ICRA 2015 paper's Table III for the whole set
    (645 annotations; SOURCE.txt): misses under the best tracker's 74.4 % (480), MOTA over its
    best 11.2 % and id switches under its 2, per annotation."""
    n = got["visible"]
    return (
        n == 133
        and got["scans"] == 873
        and got["misses"] / n < 480 / 645
        and got["mota"] > 0.112
        and got["id_switches"] / n < 2 / 645
    )


# -- one value per run option, all compatible: as flags, as a config file writes it, what the
# summary's "options" then holds, the recording it needs ("pos": people as positions; "sim":
# laser, camera and positions) and what else it needs when given alone


@dataclass(frozen=True)
class Value:
    words: tuple[str, ...]
    toml: str
    expected: Any
    recording: str = "pos"
    extra: tuple[str, ...] = ()

    def want(self, files: dict[str, str]) -> Any:
        return self.expected.format(**files) if isinstance(self.expected, str) else self.expected


LASER = ("--sources", "laser")
CAMERA = ("--sources", "camera")
THESIS = ("--method", "thesis")
VALUES: dict[str, Value] = {
    "method": Value(("presence",), '"presence"', "presence"),
    "rate_threshold": Value(("0.1",), "0.1", 0.1),
    "min_observed": Value(("15",), "15", 15.0),
    "view_range": Value(("4",), "4", 4.0),
    "dwell_speed": Value(("0.25",), "0.25", 0.25),
    "dwell_min": Value(("4",), "4", 4.0),
    "half_life": Value(("30m",), '"30m"', 1800.0),
    "sigma": Value(("0.6",), "0.6", 0.6),
    "theta": Value(("0.3",), "0.3", 0.3),
    "eps": Value(("auto",), '"auto"', "auto"),
    "min_pts": Value(("4",), "4", 4),
    "peak_quantile": Value(("0.9",), "0.9", 0.9),
    "max_range": Value(("6",), "6", 6.0),
    "no_range_limit": Value((), "true", True),
    "no_map_limit": Value((), "true", True),
    "map": Value(("{map}",), '"{map}"', "{map}"),
    "recluster_every": Value(("10",), "10", 10.0),
    "latency": Value(("0.5",), "0.5", 0.5),
    "sources": Value((",".join(SOURCES),), str(list(SOURCES)), list(SOURCES), "sim"),
    "detector": Value(("onnx",), '"onnx"', "onnx", "sim", ("--model", "{yolox}", *CAMERA)),
    "model": Value(("{yolox}",), '"{yolox}"', "{yolox}", "sim", ("--detector", "onnx", *CAMERA)),
    "leg_model": Value(("real",), '"real"', "real", "sim", LASER),
    "leg_threshold": Value(("0.6",), "0.6", 0.6, "sim", LASER),
    "lone_legs": Value((), "true", True, "sim", LASER),
    "camera_every": Value(("2",), "2", 2, "sim", CAMERA),
    "scan_every": Value(("2",), "2", 2, "sim", LASER),
    "topics": Value(("scan=/scan",), '{{ scan = "/scan" }}', {"scan": "/scan"}, "sim", LASER),
    "image_every": Value(("0",), "0", 0, "sim", CAMERA),
    "scan_log_hz": Value(("2",), "2", 2.0, "sim", LASER),
    "no_heatmap": Value((), "true", True),
}
MORE: list[tuple[str, Value]] = [  # other values worth a run of their own
    ("method", Value(("thesis",), '"thesis"', "thesis")),
    ("sigma", Value(("auto",), '"auto"', "auto", extra=THESIS)),
    ("theta", Value(("0.3",), "0.3", 0.3, extra=THESIS)),
    ("detector", Value(("depth",), '"depth"', "depth", "sim", CAMERA)),
    ("leg_model", Value(("real+sim",), '"real+sim"', "real+sim", "sim", LASER)),
    ("leg_model", Value(("{legs}",), '"{legs}"', "{legs}", "sim", LASER)),
]
RUN_CASES = [*VALUES.items(), *MORE]

# what a value does that the summary shows beyond the options: (key, words, extra) -> check
EFFECTS: dict[tuple[str, tuple[str, ...], tuple[str, ...]], Callable[[dict[str, Any]], bool]] = {
    ("method", ("thesis",), ()): lambda s: s["method"] == "thesis",
    ("rate_threshold", ("0.1",), ()): lambda s: s["params"]["rate_threshold"] == 0.1,
    ("min_observed", ("15",), ()): lambda s: s["params"]["min_observed_s"] == 15.0,
    ("dwell_speed", ("0.25",), ()): lambda s: s["params"]["dwell_speed_m_s"] == 0.25,
    ("half_life", ("30m",), ()): lambda s: s["params"]["half_life_s"] == 1800.0,
    ("sigma", ("0.6",), ()): lambda s: s["params"]["sigma_m"] == 0.6,
    ("theta", ("0.3",), THESIS): lambda s: s["params"]["theta"] == 0.3,
    ("max_range", ("6",), ()): lambda s: s["params"]["max_range_m"] == 6.0,
    ("recluster_every", ("10",), ()): lambda s: s["reclusterings"] == 3,  # 10 s, 20 s, end
    ("no_range_limit", (), ()): lambda s: "out_of_range" not in s["by_status"],
    ("sources", (",".join(SOURCES),), ()): lambda s: set(s["by_source"]) == set(SOURCES),
    ("leg_model", ("real",), LASER): lambda s: s["leg_model"] == "real",
    ("leg_model", ("real+sim",), LASER): lambda s: s["leg_model"] == "real+sim",
    ("leg_model", ("{legs}",), LASER): lambda s: s["leg_model"].endswith("legs_sim.onnx"),
    ("camera_every", ("2",), CAMERA): lambda s: s["frames"] == 20,  # of 40
    ("scan_every", ("2",), LASER): lambda s: s["scans"] == 100,  # of 200
    ("model", ("{yolox}",), ("--detector", "onnx", *CAMERA)): lambda s: s["frames"] == 40,
}


@pytest.mark.parametrize(
    ("key", "value"), RUN_CASES, ids=[f"{k}={' '.join(v.words)}" for k, v in RUN_CASES]
)
def test_run_takes_each_option(key, value, files, tmp_path):
    if "{yolox}" in value.words + value.extra:
        _needs(YOLOX)
    argv = ["run", files[value.recording], "--out", str(tmp_path / "r.rrd"), "--quiet"]
    code, _, err = _main(argv + _fill([BY_KEY[key].cli, *value.words, *value.extra], files, Path()))
    assert code == 0, err
    summary = json.loads((tmp_path / "r.summary.json").read_text())
    assert summary["options"][key] == value.want(files)
    effect = EFFECTS.get((key, value.words, value.extra))
    assert effect is None or effect(summary), summary


def test_run_writes_where_it_is_told(files, tmp_path):
    names = {"--hars-out": "h.geojson", "--positions-out": "p.csv", "--summary-out": "s.json"}
    argv = ["run", files["pos"], "--out", str(tmp_path / "r.rrd"), "--report", "--no-snapshots"]
    argv += [w for flag, name in names.items() for w in (flag, str(tmp_path / name))]
    code, stdout, err = _main([*argv, "--quiet"])
    assert code == 0 and err == "", err
    assert all((tmp_path / name).stat().st_size > 0 for name in (*names.values(), "r.rrd"))
    assert (tmp_path / "r.report.html").exists() and "report: " in stdout
    written = json.loads((tmp_path / "s.json").read_text())["outputs"]
    assert written["hars"] == str(tmp_path / "h.geojson")


def _every_run_option(files: dict[str, str]) -> tuple[list[str], dict[str, Any]]:
    """Every run option at once (for the 'sim' recording): the words, and the options the
    summary should then hold."""
    words = [w for key in KEYS for w in (BY_KEY[key].cli, *VALUES[key].words)]
    want = {key: VALUES[key].want(files) for key in KEYS}
    want["max_range"] = None  # --no-range-limit is given too
    return _fill(words, files, Path()), want


def test_watch_takes_every_option(files, tmp_path):
    _needs(YOLOX)
    run_options, want = _every_run_option(files)
    cfg = tmp_path / "w.toml"
    cfg.write_text("recluster_every = 20\n")  # the flag (10) wins
    state, out_dir = tmp_path / "state", tmp_path / "out"
    argv = ["watch", files["sim"], "--state", str(state), "--out-dir", str(out_dir)]
    argv += ["--idle-exit", "0", "--poll", "0.1", "--segment", "10s", "--quiet"]
    code, _, err = _main([*argv, "--config", str(cfg), "--serve", str(_free_port()), *run_options])
    assert code == 0, err
    summary = json.loads((out_dir / "summary.json").read_text())
    assert summary["options"] == want
    assert len(summary["outputs"]["rrd_segments"]) == 2  # 20 s in segments of 10 s
    assert any(state.iterdir())  # where the watch stands


def test_watch_streams_to_a_viewer_it_connects_to(files, tmp_path):
    import rerun as rr

    host = rr.RecordingStream("host")
    url = rr.serve_grpc(grpc_port=_free_port(), recording=host)  # takes a stream, as a viewer
    argv = ["watch", files["pos"], "--state", str(tmp_path), "--idle-exit", "0", "--quiet"]
    code, _, err = _main([*argv, "--connect", url, "--segment", "none"])
    assert code == 0, err
    assert f"streaming to the viewer at {url}" in err
    assert len(list(tmp_path.glob("*.rrd"))) == 1  # one file: no segments


def test_batch_takes_every_option(files, tmp_path):
    pytest.importorskip("distributed")
    _needs(YOLOX)
    run_options, want = _every_run_option(files)
    cfg = tmp_path / "b.toml"
    cfg.write_text("sigma = 0.9\n")  # the flag (0.6) wins
    out_dir = tmp_path / "batch"
    argv = ["batch", files["sim"], "--scheduler", "local", "--workers", "1", "--quiet"]
    code, _, err = _main([*argv, "--out-dir", str(out_dir), "--config", str(cfg), *run_options])
    assert code == 0, err
    summary = json.loads((out_dir / "summary.json").read_text())
    assert summary["options"] == want and summary["workers"] == 1
    assert (out_dir / "hars.geojson").exists()


# -- the config file's keys: each the value its flag gives, all of them in one run, a bad one
# refused in one line


def test_every_config_key_has_a_value_here():
    assert list(VALUES) == list(KEYS)


@pytest.mark.parametrize("key", KEYS)
def test_a_config_value_is_what_its_flag_gives(key, files):
    v = VALUES[key]
    if "{yolox}" in v.words + v.extra:
        _needs(YOLOX)
    from_file = read_values(tomllib.loads(f"{key} = {v.toml}".format(**files)))
    words = [BY_KEY[key].cli, *_fill(v.words, files, Path())]
    from_flag = options_of(COMMANDS["run"].parse_args([files["pos"], *words]))
    assert from_file == from_flag  # one conversion: the same value, of the same type
    needs = options_of(COMMANDS["run"].parse_args([files["pos"], *_fill(v.extra, files, Path())]))
    assert config_options(build_config({**needs, **from_file}))[key] == from_file[key]


def test_a_config_file_takes_every_option(files, tmp_path):
    """Every key in one TOML file, through main(): the run holds what the flags give."""
    _needs(YOLOX)
    lines = [f"{k} = {VALUES[k].toml}" for k in KEYS if k != "topics"]
    cfg = tmp_path / "all.toml"
    cfg.write_text("\n".join(lines).format(**files) + '\n[topics]\nscan = "/scan"\n')
    argv = ["run", files["sim"], "--out", str(tmp_path / "r.rrd"), "--config", str(cfg)]
    code, _, err = _main([*argv, "--quiet"])
    assert code == 0, err
    summary = json.loads((tmp_path / "r.summary.json").read_text())
    assert summary["options"] == _every_run_option(files)[1]


TOML_BAD = ('"nope"', "-1", "5", '"yes"', "true", "[1]")  # the first one a key refuses


@pytest.mark.parametrize("key", KEYS)
def test_a_bad_config_value_is_one_line_and_exit_2(key, files, tmp_path):
    def refused(text: str) -> bool:
        try:
            build_config(read_values(tomllib.loads(f"{key} = {text}")))
        except HarstreamError:
            return True
        return False

    bad = next((t for t in TOML_BAD if refused(t)), None)
    assert bad is not None, f"{key} takes every value tried"
    cfg = tmp_path / "bad.toml"
    cfg.write_text(f"{key} = {bad}\n")
    code, out, err = _main(["run", files["pos"], "--config", str(cfg), "--quiet"])
    assert code == 2 and out == "" and err.count("\n") == 1, err
    assert err.startswith("harstream run: error: ") and key in err, err


# -- the other commands: argv (placeholders filled) and a check of what it did


@dataclass(frozen=True)
class Case:
    argv: tuple[str, ...]
    check: Callable[[Path, str], bool]
    needs: tuple[Path, ...] = ()

    @property
    def command(self) -> str:
        return self.argv[0]


def _has(geojson: Path, **want: Any) -> bool:
    """The HAR file records these parameters."""
    props = json.loads(geojson.read_text())["properties"]
    return {k: props.get(k) for k in want} == want


CASES: list[Case] = [
    Case(
        ("simulate", "{out}/s", "--format", "mcap", "--duration", "3", "--seed", "2",
         "--layout", "random", "--sensors", "laser,people", "--traffic", "light", "--regime",
         "side-on"),
        lambda out, so: (out / "s").is_dir() and "mcap, 3 s simulated" in so
        and "regime: side-on" in so,
    ),
    Case(("info", "{sim}", "--json"), lambda out, so: len(json.loads(so)["topics"]) > 5),
    Case(
        ("detect", "{image}", "--detector", "onnx", "--model", "{yolox}", "--layout", "yolox",
         "--score", "0.3", "--json"),
        lambda out, so: len(json.loads(so)[0]["boxes"]) >= 1,
        (YOLOX, IMAGE),
    ),
    Case(
        ("detect", "{out}/rgb.png", "--depth", "{out}/depth.png", "--intrinsics",
         "525,525,319.5,239.5", "--detector", "depth"),
        lambda out, so: so.startswith(f"{out}/rgb.png: 0 people"),  # a flat wall
    ),
    Case(
        ("train-legs", "--positive", "{shared_legs}/positive_2_extracted.bag", "--negative",
         "{sim}", "--raw", "{shared_legs}/raw_positive_2.bag", "--out", "{out}/m.onnx",
         "--test-fraction", "0.2", "--estimators", "5", "--classifier", "adaboost", "--depth",
         "2", "--features", "no-jumps", "--augment", "1", "--threshold", "0.5", "--simulated",
         "10", "--sim-weight", "0.5", "--seed", "1"),
        lambda out, so: (out / "m.onnx").stat().st_size > 0 and "model: trained" in so,
        (LEGS,),
    ),
    Case(
        ("train-legs", "--simulated", "20", "--classifier", "forest", "--estimators", "5",
         "--floors", "1", "--out", "{out}/f.onnx"),
        lambda out, so: (out / "f.onnx").stat().st_size > 0,
    ),
    Case(  # gradient boosting, exported as one tree ensemble
        ("train-legs", "--simulated", "20", "--classifier", "gbdt", "--estimators", "10",
         "--depth", "3", "--out", "{out}/g.onnx"),
        lambda out, so: (out / "g.onnx").stat().st_size > 0 and "gbdt, 10 x depth 3" in so,
    ),
    Case(
        ("legs", "{sim}", "--topic", "/scan", "--model", "real+sim", "--threshold", "0.5",
         "--lone-legs", "--json"),
        lambda out, so: len(json.loads(so)) == 200,
    ),
    Case(  # people as the tracker knew them at each scan (test_first_sightings: the difference)
        ("legs", "{sim}", "--online", "--json"),
        lambda out, so: len(json.loads(so)) == 200,
    ),
    Case(  # the simulated bag has TF: without the switch its people are tracked in the world
        ("legs", "{sim}", "--laser-frame"),
        lambda out, so: so.startswith("200 scans:") and "world frame" not in so,
    ),
    Case(
        ("regions", "{out}/pos.csv", "--format", "csv", "--method", "presence",
         "--rate-threshold", "0.1", "--min-observed", "15", "--view-range", "4",
         "--dwell-speed", "0.25", "--dwell-min", "4", "--half-life", "30m", "--sigma", "0.6",
         "--theta", "0.3", "--max-range", "6", "--map", "{map}", "--hars-out",
         "{out}/h.geojson", "--points-out", "{out}/p.csv"),
        lambda out, so: (out / "p.csv").exists() and _has(
            out / "h.geojson", method="presence", rate_threshold=0.1, min_observed_s=15.0,
            view_range_m=4.0, dwell_speed_m_s=0.25, dwell_min_s=4.0, half_life_s=1800.0,
            sigma_m=0.6, max_range_m=6.0,
        ),
    ),
    Case(  # the method and theta from a run's config file (its other keys are not used)
        ("regions", "{out}/pos.csv", "--config", "{out}/run.toml", "--sigma", "auto", "--eps",
         "auto", "--min-pts", "4", "--peak-quantile", "0.9", "--no-range-limit", "--hars-out",
         "{out}/h.geojson"),
        lambda out, so: _has(out / "h.geojson", method="thesis", theta=0.3, min_pts=4)
        and "out_of_range" not in so,
    ),
    Case(  # the method from the config file
        ("eval", "{out}/pos.csv", "--format", "csv", "--truth", "{out}/pos.csv", "--regions",
         "{out}/pos.regions.geojson", "--thetas", "0.2,0.4", "--json", "--config",
         "{out}/run.toml", "--sigma", "0.5", "--theta", "0.4", "--eps", "1.4", "--min-pts",
         "3", "--peak-quantile", "1", "--max-range", "5", "--map", "{map}"),
        lambda out, so: json.loads(so)["method"] == "thesis"
        and [r["theta"] for r in json.loads(so)["filter"]] == [0.2, 0.4],
    ),
    Case(
        ("eval", "{out}/pos.csv", "--regions", "{out}/pos.regions.geojson", "--method",
         "presence", "--rate-threshold", "0.1", "--min-observed", "15", "--view-range", "4",
         "--dwell-speed", "0.25", "--dwell-min", "4", "--half-life", "1h", "--no-range-limit",
         "--json"),
        lambda out, so: json.loads(so)["method"] == "presence",
    ),
    Case(
        ("eval", "--worlds", "1", "--seed", "5", "--duration", "30", "--sources", "positions",
         "--methods", "presence", "--jobs", "1", "--keep", "{out}/worlds", "--json", "--regime",
         "given-noisy"),
        lambda out, so: len(json.loads(so)["runs"]) == 1 and any((out / "worlds").iterdir())
        and json.loads(so)["runs"][0]["regime"] == "given-noisy",
    ),
    Case(
        ("eval", "--forecast", "--worlds", "1", "--seed", "7", "--days", "3", "--fit-days",
         "2", "--jobs", "1", "--json"),
        lambda out, so: "scheduled" in [r["kind"] for r in json.loads(so)["summary"]]
        and json.loads(so)["summary"][-1]["kind"].endswith(" patrols")
        and json.loads(so)["places"][0]["seed"] == 7,
    ),
    Case(
        ("simulate", "{out}/wk.csv", "--format", "positions", "--days", "2", "--seed", "4"),
        lambda out, so: "(2 days" in so and (out / "wk.csv.truth.json").exists(),
    ),
    Case(
        ("forecast", "{out}/wk1.csv", "--format", "csv", "--train-until",
         "2026-03-02T14:00:00Z", "--horizon", "1d", "--bin", "30m", "--out", "{out}/f.json",
         "--config", "{out}/presence.toml", "--rate-threshold", "0.05", "--min-observed", "10",
         "--view-range", "6", "--dwell-speed", "0.3", "--dwell-min", "5", "--half-life", "7d",
         "--sigma", "0.5", "--max-range", "7", "--no-range-limit", "--map", "{map}",
         "--timezone", "Europe/Berlin"),
        lambda out, so: json.loads((out / "f.json").read_text())["bin_s"] == 1800
        and json.loads((out / "f.json").read_text())["timezone"] == "Europe/Berlin"
        and "HAR(s); fitted on watched 30-minute bins before 2026-03-02T14:00:00Z" in so,
    ),
    Case(
        ("eval-people", "{sim}", "--truth", "{truth}", "--topic", "/scan", "--model", "real+sim",
         "--threshold", "0.5", "--radius", "0.5", "--min-beams", "2", "--json"),
        lambda out, so: 0.0 <= json.loads(so)["recall"] <= 1.0,
    ),
    Case(
        ("eval-people", "{sim}", "--truth", "{truth}", "--online", "--json"),
        lambda out, so: 0.0 <= json.loads(so)["recall"] <= 1.0,
    ),
    Case(  # truth on a topic: the real benchmark bag's leg_tracker Person messages
        ("eval-people", "{moving}", "--truth-topic", "/ground_truth_people_tracks", "--json",
         "--bearings=-80,12"),
        lambda out, so: _beats_the_paper(json.loads(so)),
        needs=(MOVING,),
    ),
    Case(
        ("demo", "--out-dir", "{out}/demo", "--duration", "20", "--seed", "2", "--format",
         "mcap", "--report", "--no-snapshots", "--quiet"),
        lambda out, so: (out / "demo/demo.report.html").exists() and "marked place" in so,
    ),
    Case(
        ("report", "{out}/r.rrd", "--out", "{out}/review.html", "--summary",
         "{out}/r.summary.json", "--no-snapshots", "--timezone", "UTC+9"),
        lambda out, so: (out / "review.html").stat().st_size > 0,
    ),
    Case(
        ("snapshot", "{out}/r.rrd", "--at", "5", "end", "--out", "{out}/pics", "--size",
         "320x180", "--view", "legend"),
        lambda out, so: len(list((out / "pics").glob("*.png"))) == 4,
    ),
]  # fmt: skip


def _prepare(case: Case, files: dict[str, str], out: Path) -> None:
    """The inputs a case names in ``{out}``."""
    words = " ".join(case.argv)
    if "{out}/pos.csv" in words:
        argv = ["simulate", str(out / "pos.csv"), "--format", "positions", "--duration", "600"]
        assert _main(argv)[0] == 0
    if "{out}/wk1.csv" in words:
        argv = ["simulate", str(out / "wk1.csv"), "--format", "positions", "--days", "1"]
        assert _main([*argv, "--seed", "3"])[0] == 0
    if "{out}/presence.toml" in words:
        (out / "presence.toml").write_text("rate_threshold = 0.08\n")
    if "{out}/rgb.png" in words:
        import cv2
        import numpy as np

        cv2.imwrite(str(out / "rgb.png"), np.zeros((480, 640, 3), np.uint8))
        cv2.imwrite(str(out / "depth.png"), np.full((480, 640), 3000, np.uint16))
    if "{out}/run.toml" in words:  # a run's config: the method's keys are used, and no other
        (out / "run.toml").write_text('method = "thesis"\nsources = ["laser"]\ntheta = 0.3\n')
    if "{out}/r.rrd" in words:
        assert _main(["run", files["pos"], "--out", str(out / "r.rrd"), "--quiet"])[0] == 0


@pytest.mark.parametrize("case", CASES, ids=lambda c: re.sub(r"[{}]", "", " ".join(c.argv[:2])))
def test_a_command_takes_its_options(case, files, tmp_path):
    _needs(*case.needs)
    _prepare(case, files, tmp_path)
    code, stdout, err = _main(_fill(case.argv, files, tmp_path))
    if case.command == "snapshot" and code != 0 and "graphics adapter" in err:
        pytest.skip(f"no headless viewer here: {err.strip()}")
    assert code == 0, err
    assert case.check(tmp_path, stdout), stdout


def _covered() -> dict[str, set[str]]:
    """The options the valid cases of this file give, by command."""
    run_options = {BY_KEY[k].cli for k in KEYS}
    out: dict[str, set[str]] = {name: set() for name in COMMANDS}
    out["run"] |= run_options | {"--config", "--out", "--quiet"}  # test_run_takes_each_option
    out["run"] |= {"--hars-out", "--positions-out", "--summary-out", "--report", "--no-snapshots"}
    out["watch"] |= run_options | {"--state", "--out-dir", "--idle-exit", "--poll", "--segment"}
    out["watch"] |= {"--quiet", "--config", "--serve", "--connect"}
    out["batch"] |= run_options | {"--scheduler", "--workers", "--out-dir", "--config", "--quiet"}
    for case in CASES:
        out[case.command] |= {w.split("=")[0] for w in case.argv[1:] if w.startswith("--")}
    return out


def test_every_option_has_a_valid_case():
    covered = _covered()
    for command in COMMANDS:
        missing = {a.option_strings[0] for a in _options(command)} - covered[command]
        assert missing == set(), command


# -- a bad value for every option: one line on stderr, exit 2. The first word of BAD_WORDS the
# option refuses is given (a switch refuses any value); an option that takes them all fails.
BAD_WORDS = ("nope", "-1", "2", "0", "")


def _refuses(action: argparse.Action, word: str) -> bool:
    if action.choices is not None and word not in action.choices:
        return True
    if action.type is None:
        return False
    try:
        action.type(word)
    except (argparse.ArgumentTypeError, ValueError, TypeError):
        return True
    return False


OPTION_ACTIONS = [(c, a) for c in COMMANDS for a in _options(c)]


@pytest.mark.parametrize(
    ("command", "action"),
    OPTION_ACTIONS,
    ids=[f"{c} {a.option_strings[0]}" for c, a in OPTION_ACTIONS],
)
def test_a_bad_value_is_one_line_and_exit_2(command, action, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # no bad word names a file that exists
    flag = action.option_strings[0]
    if action.nargs == 0:
        argv = [command, f"{flag}=yes"]
    else:
        bad = next((w for w in BAD_WORDS if _refuses(action, w)), None)
        assert bad is not None, f"{command} {flag} takes any value: give it a kind"
        argv = [command, flag, bad]
    code, out, err = _main(argv)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith(f"harstream {command}: error: argument "), err


def test_the_program_s_own_options(capsys):
    from harstream import __version__

    top = [a for a in build_parser()._actions if a.option_strings]
    assert {a.option_strings[-1] for a in top} == {"--help", "--version"}
    assert _main(["--version"]) == (0, f"harstream {__version__}\n", "")
    code, out, err = _main(["--help"])
    assert code == 0 and all(f"    {name}" in out for name in COMMANDS) and err == ""
    code, out, err = _main(["--version=2"])
    assert code == 2 and out == "" and err.count("\n") == 1
