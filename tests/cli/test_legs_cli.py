"""train-legs and legs, as a user runs them, on the real leg_tracker bags."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np

from tests.conftest import shared


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "harstream", *args], capture_output=True, text=True, timeout=300
    )


def test_train_then_detect(tmp_path):
    pos = shared("laser/leg_tracker/positive_2_extracted.bag")
    neg = shared("laser/leg_tracker/negative_2.bag")
    model = tmp_path / "legs.onnx"
    proc = _run(
        "train-legs",
        "--positive",
        str(pos),
        "--negative",
        str(neg),
        "--out",
        str(model),
        "--estimators",
        "10",
    )
    assert proc.returncode == 0, proc.stderr
    assert "precision" in proc.stdout and model.stat().st_size > 0
    lines = proc.stdout.splitlines()
    # one labelled recording: leave-one-bag-out cannot train without it, and says so
    assert any("positive_2_extracted.bag" in x and "not scored" in x for x in lines)
    real = next(x for x in lines if x.split()[:1] == ["real"])
    tp, _fp, fn = (int(v) for v in real.split()[1:4])
    assert tp + fn > 0  # the held-out part has labelled legs
    proc = _run("legs", str(pos), "--model", str(model), "--json")
    assert proc.returncode == 0, proc.stderr
    scans = json.loads(proc.stdout)
    assert len(scans) == 83
    assert set(scans[0]) == {"t", "frame", "legs", "people"} and scans[0]["frame"] == "right_laser"
    assert [s["t"] for s in scans] == sorted(s["t"] for s in scans)
    assert sum(len(s["legs"]) for s in scans) > 0
    people = [p for s in scans for p in s["people"]]
    assert all(len(p) == 4 and p[3] >= 1 and 0 < p[2] <= 1 for p in people)


def test_legs_with_the_shipped_model():
    proc = _run("legs", str(shared("laser/leg_tracker/positive_1_extracted.bag")))
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("197 scans:")


def test_bad_input(tmp_path):
    proc = _run("legs", str(tmp_path / "none.bag"), "--model", str(tmp_path / "m.onnx"))
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1
    assert "--model: no such file" in proc.stderr
    proc = _run("legs", str(tmp_path / "none.bag"))
    assert proc.returncode == 1 and len(proc.stderr.strip().splitlines()) == 1
    proc = _run("train-legs", "--out", str(tmp_path / "m.onnx"))
    assert proc.returncode == 1 and "--positive" in proc.stderr


def test_train_on_simulated_scans_alone(tmp_path):
    """No bag at all: --simulated trains and reports P/R on held-out simulated scans."""
    model = tmp_path / "sim.onnx"
    proc = _run("train-legs", "--simulated", "150", "--estimators", "20", "--out", str(model))
    assert proc.returncode == 0, proc.stderr
    line = next(x for x in proc.stdout.splitlines() if x.split()[:1] == ["simulated"])
    tp, _fp, _fn, precision, recall = line.split()[1:6]
    assert int(tp) > 50 and float(precision) > 0.8 and float(recall) > 0.8


def test_simulated_labels_sit_on_leg_segments():
    import numpy as np

    from harstream.perception import leg_model as L
    from harstream.sim.labelled import simulated_labelled

    scans, labels = simulated_labelled(20.0, seed=3)
    assert len(scans) == 200 and sum(len(x) for x in labels) > 50
    _, y = L.features_of(L.LabelledScans(scans, labels))
    # nearly every visible leg is one segment within LABEL_RADIUS of its centre
    assert (y == 1).sum() >= 0.9 * sum(len(x) for x in labels)
    assert np.isin(y, [-1, 0, 1]).all()


def test_train_on_random_floors(tmp_path):
    """--floors: scans of random floors (their own scanners and postures), scored in-bag."""
    model = tmp_path / "floors.onnx"
    proc = _run("train-legs", "--floors", "1", "--estimators", "20", "--out", str(model))
    assert proc.returncode == 0, proc.stderr
    line = next(x for x in proc.stdout.splitlines() if x.split()[:1] == ["simulated"])
    tp, _fp, _fn, precision, recall = line.split()[1:6]
    assert int(tp) > 20 and float(precision) > 0.7 and float(recall) > 0.7
    assert model.stat().st_size > 1000


def test_floor_labels_sit_on_leg_segments():
    from harstream.perception import leg_model as L
    from harstream.sim.labelled import floors_labelled

    scans, labels = floors_labelled(120.0, [9000, 9001], every=10)
    assert len(scans) == 240 and sum(len(x) for x in labels) > 50
    assert len({len(s.angles) for s in scans}) == 2  # each floor its own scanner
    _, y = L.features_of(L.LabelledScans(scans, labels))
    assert (y == 1).sum() >= 0.85 * sum(len(x) for x in labels)


def test_shipped_models_by_name(tmp_path):
    from harstream.errors import SourceError
    from harstream.perception.leg_model import LegClassifier, model_path

    assert model_path("real+sim").name == model_path(None).name == "legs_sim.onnx"
    assert model_path("auto").name == "legs_sim.onnx" and model_path("real").name == "legs.onnx"
    assert LegClassifier("real+sim").scores(np.zeros((3, 18), np.float32)).shape == (3,)
    try:
        LegClassifier(tmp_path / "none.onnx")
    except SourceError as err:
        assert "shipped" in str(err)
    else:
        raise AssertionError("a missing model must fail")


def test_training_without_its_extra_says_how_to_install_it(tmp_path, monkeypatch, capsys):
    from harstream.cli import main

    monkeypatch.setitem(sys.modules, "skl2onnx", None)  # as if not installed
    assert main(["train-legs", "--simulated", "10", "--out", str(tmp_path / "m.onnx")]) == 1
    assert capsys.readouterr().err.splitlines() == [
        "harstream train-legs: error: train-legs needs the training extra (no module "
        "skl2onnx): pip install 'harstream[train]'"
    ]
    assert not (tmp_path / "m.onnx").exists()


def test_people_are_scored_also_where_the_bag_labels_them(capsys):
    """train-legs' people table: over the whole scan and inside the labels' box, where a track
    outside it (unlabelled people coming and going) is nobody's false alarm."""
    import argparse

    from harstream.cli.train_legs import _people, _print_people
    from harstream.perception.leg_model import leg_classifier
    from harstream.perception.leg_training import Fold, load_bags

    bags = load_bags([shared("laser/leg_tracker/positive_4_extracted.bag")], [], [])
    clf = leg_classifier(None)  # trained on this bag: only the scorer is tested here
    whole, there = _people(bags, clf.scores, argparse.Namespace(threshold=0.49))
    assert whole.matches == there.matches > 0
    assert there.false_alarms < whole.false_alarms
    _print_people([Fold("positive_4_extracted.bag", None, 0, 0, people=(whole, there))])
    rows = capsys.readouterr().out.splitlines()
    assert rows[1].split()[-2:] == ["false*", "precision*"]
    cells = rows[2].split()
    assert cells[0] == "positive_4_extracted.bag"
    assert int(cells[3]) == whole.false_alarms and int(cells[6]) == there.false_alarms


def test_legs_tracks_in_the_world_frame_when_tf_places_the_scans(capsys):
    """On the Moving Robot benchmark bag (TF from odometry), ``harstream legs`` tracks people
    as ``run`` and ``eval-people`` do, in the world frame, and reports them in the laser's;
    ``--laser-frame`` tracks them in the moving laser's own frame, where furniture walks: more
    false people, fewer found."""
    import argparse

    from harstream.cli import main
    from harstream.cli.eval_people import _read
    from harstream.evaluation.people import (
        BENCHMARK_RADIUS,
        clear_mot,
        hyps_from_legs,
        truth_from_people_messages,
        within_bearings,
    )

    bag = shared("laser/leg_tracker_benchmarks/general_tracking_moving_1.bag")
    scans, _, msgs, _ = _read(argparse.Namespace(recording=bag, topic=None, truth_topic=None), True)
    truth = within_bearings(
        list(truth_from_people_messages([s.t_ns for s in scans], msgs)[0]), -80, 12
    )
    scores, lone = {}, {}
    for flags in (("--lone-legs",), ("--laser-frame",)):
        assert main(["legs", str(bag), "--json", *flags]) == 0
        entries = json.loads(capsys.readouterr().out)
        assert len(entries) == len(scans)
        lone[flags] = sum(p[3] == 0 for e in entries for p in e["people"])
        for e in entries:  # the lone legs no track took are listed as track 0
            e["people"] = [p for p in e["people"] if p[3] > 0]
        hyps = within_bearings(hyps_from_legs(entries), -80, 12)
        scores[flags] = clear_mot(truth, hyps, radius=BENCHMARK_RADIUS)
    world, own = scores[("--lone-legs",)], scores[("--laser-frame",)]
    assert world.matches > own.matches and world.false_alarms < own.false_alarms
    assert world.mota > 0.112 > own.mota  # the paper's best MOTA between them
    assert lone[("--lone-legs",)] > 0 == lone[("--laser-frame",)]
