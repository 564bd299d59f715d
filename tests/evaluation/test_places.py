"""HARs against marked places, and ``harstream eval --worlds``."""

from __future__ import annotations

import json

import numpy as np

from harstream.cli import main
from harstream.clustering.hars import Har
from harstream.evaluation.places import score_places
from harstream.evaluation.worlds import WorldRun, summarise
from harstream.geometry.polygon import area, centroid, rectangle


def _har(k: int, cx: float, cy: float, size: float) -> Har:
    poly = rectangle(cx, cy, size, size)
    return Har(k, poly, centroid(poly), area(poly), 10, 0, 1)


PLACES = [
    {
        "name": "desk 1",
        "kind": "har",
        "must_find": True,
        "polygon": rectangle(2, 2, 1.6, 1.6).tolist(),
    },
    {
        "name": "desk 2",
        "kind": "har",
        "must_find": True,
        "polygon": rectangle(8, 2, 1.6, 1.6).tolist(),
    },
    {
        "name": "desk 3",
        "kind": "har",
        "must_find": False,
        "polygon": rectangle(14, 2, 1.6, 1.6).tolist(),
    },
    {"name": "corridor", "kind": "passing", "polygon": rectangle(10, 6, 20, 2).tolist()},
]


def test_found_missed_transit_elsewhere_and_area():
    hars = [
        _har(1, 2.1, 2.0, 1.6),
        _har(2, 14.0, 2.0, 1.0),
        _har(3, 5.0, 6.0, 2.0),
        _har(4, 20, 20, 1),
    ]
    s = score_places(hars, PLACES)
    assert (s.must, s.found, s.missed) == (2, 1, ["desk 2"])
    assert s.transit_hars == 1 and s.elsewhere_hars == 1  # desk 3 is neither credit nor cost
    assert np.allclose(s.area_ratios, [1.0])


def test_a_har_where_a_group_gathered_is_neither_transit_nor_elsewhere():
    group = {"name": "group 1", "kind": "gathering", "polygon": rectangle(5, 6, 2, 2).tolist()}
    places = [*PLACES[:-1], group, PLACES[-1]]  # before the corridor it lies in
    s = score_places([_har(1, 5.2, 6.1, 1.0), _har(2, 12.0, 6.0, 1.0)], places)
    assert (s.transit_hars, s.elsewhere_hars, s.gathering_hars) == (1, 0, 1)
    row = summarise([WorldRun(0, "laser", "presence", s, 1.0)])[0]
    assert row["gathering_hars"] == 1 and row["transit_hars"] == 1


def test_summary_counts_worlds_without_a_transit_har():
    good = score_places([_har(1, 2, 2, 1.6), _har(2, 8, 2, 1.6)], PLACES)
    bad = score_places([_har(1, 2, 2, 0.8), _har(2, 5, 6, 1)], PLACES)
    rows = summarise(
        [WorldRun(0, "laser", "presence", good, 1.0), WorldRun(1, "laser", "presence", bad, 3.0)]
    )
    (row,) = rows
    assert (row["must_find"], row["found"], row["worlds_without_transit_har"]) == (4, 3, 1)
    assert row["area_within_2x"] == 2 / 3 and row["seconds_per_run"] == 2.0


def test_eval_worlds_command(tmp_path, capsys):
    argv = [
        "eval",
        "--worlds",
        "1",
        "--seed",
        "7",
        "--duration",
        "180",
        "--sources",
        "positions",
        "--methods",
        "presence,thesis",
        "--keep",
        str(tmp_path),
        "--jobs",
        "1",
    ]
    assert main([*argv, "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert [r["method"] for r in doc["summary"]] == ["presence", "thesis"]
    assert {r["seed"] for r in doc["runs"]} == {7}
    assert list(tmp_path.glob("world7-*.bag"))  # kept, and reused by the next call
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "seeds 7..7" in out and "presence" in out and "must-find" in out
    # the method options apply to the worlds' runs: a threshold nothing reaches finds nothing
    found = {r["method"]: r["found"] for r in doc["summary"]}
    assert found["presence"] > 0
    assert main([*argv, "--json", "--rate-threshold", "50", "--theta", "1"]) == 0
    strict = json.loads(capsys.readouterr().out)
    assert {r["method"]: r["found"] for r in strict["summary"]} == {"presence": 0, "thesis": 0}
    assert main([*argv, "--rate-threshold", "-1"]) == 2  # a bad value: a usage error


def test_a_kept_world_from_an_older_simulator_is_simulated_again(tmp_path):
    from harstream.evaluation.worlds import world_bag
    from harstream.sim.recording import TRUTH_FORMAT, truth_path

    bag = world_bag(3, 5.0, tmp_path)
    truth = truth_path(bag)
    assert json.loads(truth.read_text())["format"] == TRUTH_FORMAT
    made = bag.stat().st_mtime_ns
    assert world_bag(3, 5.0, tmp_path) == bag and bag.stat().st_mtime_ns == made  # kept
    old = json.loads(truth.read_text())
    truth.write_text(json.dumps({**old, "format": "harstream.sim-truth/1"}))
    world_bag(3, 5.0, tmp_path)
    assert json.loads(truth.read_text())["format"] == TRUTH_FORMAT  # written again
