"""``harstream eval --worlds N --regime NAME|all``: one row per regime per source."""

from __future__ import annotations

import json

import pytest

from harstream.cli import main
from harstream.evaluation import worlds as W
from harstream.evaluation.places import score_places
from harstream.sim.regimes import REGIMES


def test_eval_prints_one_row_per_regime_per_source(tmp_path, capsys):
    argv = [
        "eval",
        "--worlds",
        "2",
        "--regime",
        "fast-robot",
        "--duration",
        "120",
        "--methods",
        "presence",
        "--jobs",
        "2",
        "--keep",
        str(tmp_path),
    ]
    assert main(argv) == 0
    lines = capsys.readouterr().out.splitlines()
    assert "regimes: fast-robot" in lines[0] and lines[1].startswith("regime ")
    rows = [line.split() for line in lines[2:]]
    assert [(r[0], r[1], r[2], r[3]) for r in rows] == [
        ("fast-robot", "positions", "presence", "2"),
        ("fast-robot", "laser", "presence", "2"),
    ]
    bags = sorted(p.name for p in tmp_path.glob("*.bag"))
    assert bags == ["world0-fast-robot-120s.bag", "world1-fast-robot-120s.bag"]
    truth = json.loads((tmp_path / "world0-fast-robot-120s.bag.truth.json").read_text())
    assert truth["regime"] == "fast-robot" and truth["drawn"]["motion"]["mode"] == "continuous"
    assert main([*argv, "--json"]) == 0  # the kept bags again
    doc = json.loads(capsys.readouterr().out)
    assert {(r["regime"], r["seed"]) for r in doc["runs"]} == {("fast-robot", 0), ("fast-robot", 1)}


@pytest.mark.parametrize(
    ("words", "want"),
    [
        (None, ("default",)),
        ("all", tuple(REGIMES)),
        ("side-on,default,side-on", ("side-on", "default")),
    ],
)
def test_the_regimes_asked_for_are_the_ones_run(words, want, monkeypatch, capsys):
    seen = []

    def fake(n, first, duration, sources, methods, keep, jobs, progress, regimes, configs):
        seen.append(regimes)
        return []

    monkeypatch.setattr(W, "evaluate_worlds", fake)
    argv = ["eval", "--worlds", "1"] + ([] if words is None else ["--regime", words])
    assert main(argv) == 0
    assert seen == [want]


def test_a_bad_regime_is_a_usage_error(capsys):
    assert main(["eval", "--worlds", "1", "--regime", "underwater"]) == 2
    assert "--regime" in capsys.readouterr().err


def test_each_source_is_scored_against_what_its_own_sensor_could_see():
    places = [
        {
            "name": "desk",
            "kind": "har",
            "polygon": [[0, 0], [1, 0], [1, 1], [0, 1]],
            "must_find": False,
            "by_source": {"laser": {"must_find": False}, "positions": {"must_find": True}},
        },
    ]
    assert score_places([], places, "positions").must == 1
    assert score_places([], places, "laser").must == 0
    assert score_places([], places).must == 0  # the place's own (the laser's)


def test_the_summary_keeps_regimes_apart():
    s = score_places([], [])
    runs = [W.WorldRun(0, "laser", "presence", s, 1.0, r) for r in ("default", "side-on")]
    rows = W.summarise(runs)
    assert [r["regime"] for r in rows] == ["default", "side-on"]
    text = W.format_summary(rows).splitlines()
    assert text[1].startswith("default ") and text[2].startswith("side-on ")
