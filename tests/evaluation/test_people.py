"""CLEAR-MOT on scripted scans: matches, misses, false alarms, id switches, don't-care people."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from harstream.errors import SourceError
from harstream.evaluation.people import (
    FORMAT,
    HypScan,
    TruthScan,
    clear_mot,
    hyps_from_legs,
    read_people_truth,
)

DT = 100_000_000


def truth(k: int, people: list[tuple[int, float, float]], beams: int = 5, state: int = 2):
    a = np.array(people, np.float64).reshape(-1, 3)
    n = len(a)
    return TruthScan(
        k * DT, a[:, 0].astype(np.int64), a[:, 1:], np.full(n, beams), np.full(n, state)
    )


def hyp(k: int, people: list[tuple[int, float, float]]):
    a = np.array(people, np.float64).reshape(-1, 3)
    return HypScan(k * DT, a[:, 1:], a[:, 0].astype(np.int64))


def test_a_perfect_tracker_scores_one() -> None:
    gt = [truth(k, [(1, k * 0.1, 0.0), (2, 0.0, 1.0)]) for k in range(10)]
    hy = [hyp(k, [(7, k * 0.1 + 0.05, 0.0), (9, 0.0, 1.0)]) for k in range(10)]
    s = clear_mot(gt, hy)
    assert (s.scans, s.visible, s.matches, s.misses, s.false_alarms, s.id_switches) == (
        10,
        20,
        20,
        0,
        0,
        0,
    )
    assert s.mota == 1.0 and s.recall == 1.0 and s.precision == 1.0
    assert s.motp == pytest.approx(0.025)
    assert s.state_recall("walking") == 1.0


def test_misses_false_alarms_and_an_id_switch() -> None:
    gt = [truth(k, [(1, 0.0, 0.0)]) for k in range(6)]
    hy = [
        hyp(0, [(5, 0.1, 0.0)]),
        hyp(1, [(5, 0.1, 0.0)]),
        hyp(2, []),  # missed
        hyp(3, [(6, 0.0, 0.1), (5, 3.0, 3.0)]),  # another track takes her: a switch; 5 is false
        hyp(4, [(6, 0.0, 0.1)]),
        hyp(5, [(6, 0.9, 0.0)]),  # too far: a miss and a false alarm
    ]
    s = clear_mot(gt, hy, radius=0.5)
    assert (s.visible, s.matches, s.misses, s.false_alarms, s.id_switches) == (6, 4, 2, 2, 1)
    assert s.mota == pytest.approx(1 - 5 / 6)
    assert s.recall == pytest.approx(4 / 6) and s.precision == pytest.approx(4 / 6)


def test_a_kept_pair_wins_over_a_closer_newcomer() -> None:
    """CLEAR-MOT keeps last scan's pair while it stays within the radius."""
    gt = [truth(k, [(1, 0.0, 0.0)]) for k in range(3)]
    hy = [hyp(0, [(5, 0.3, 0.0)]), hyp(1, [(5, 0.3, 0.0), (6, 0.0, 0.0)]), hyp(2, [(5, 0.3, 0)])]
    s = clear_mot(gt, hy)
    assert (s.matches, s.false_alarms, s.id_switches) == (3, 1, 0)


def test_hidden_people_are_dont_care() -> None:
    """A track on someone the laser barely saw is no false alarm; missing them is no miss."""
    gt = [truth(0, [(1, 0.0, 0.0)], beams=1), truth(1, [(1, 0.0, 0.0)], beams=1)]
    s = clear_mot(gt, [hyp(0, [(3, 0.0, 0.0)]), hyp(1, [])], min_beams=3)
    assert (s.visible, s.matches, s.misses, s.false_alarms) == (0, 0, 0, 0)
    assert s.as_dict()["recall"] is None  # JSON-safe


def test_scans_pair_by_stamp_within_tolerance() -> None:
    gt = [truth(k, [(1, 0.0, 0.0)]) for k in range(3)]
    hy = [HypScan(10_000_000, np.array([[0.0, 0.0]]), np.array([4])), hyp(2, [(4, 0.0, 0.0)])]
    s = clear_mot(gt, hy)
    assert s.scans == 2 and s.unmatched_scans == 1 and s.matches == 2


def test_truth_files(tmp_path: Path) -> None:
    f = tmp_path / "t.json"
    f.write_text(json.dumps({"format": FORMAT, "scans": [[5, [[1, 0.5, 0.25]]], [6, []]]}))
    got = read_people_truth(f)
    assert [g.t_ns for g in got] == [5, 6]
    assert got[0].xy.tolist() == [[0.5, 0.25]] and got[0].beams.tolist() == [3]
    for bad in ({"scans": []}, {"format": FORMAT, "scans": [[5, [[1, 0.5]]]]}, [1, 2]):
        f.write_text(json.dumps(bad))
        with pytest.raises(SourceError):
            read_people_truth(f)
    f.write_text("{")
    with pytest.raises(SourceError):
        read_people_truth(f)
    with pytest.raises(SourceError):
        read_people_truth(tmp_path / "missing.json")


def test_hypotheses_from_legs_entries() -> None:
    got = hyps_from_legs([{"t": 3, "people": [[1.0, 2.0, 0.9, 4]]}, {"t": 4, "people": []}])
    assert got[0].xy.tolist() == [[1.0, 2.0]] and got[0].ids.tolist() == [4]
    assert got[1].xy.shape == (0, 2)


def test_people_from_labelled_legs() -> None:
    from harstream.evaluation.people import truth_from_labels

    labels = [np.array([[1.0, 0.1], [1.0, -0.1], [3.0, 2.0]]), None, np.array([[0.0, 0.0]])]
    got = truth_from_labels([1, 2, 3], labels)
    assert got[0].xy.tolist() == [[1.0, 0.0], [3.0, 2.0]]
    assert len(got[1].ids) == 0 and got[2].xy.tolist() == [[0.0, 0.0]]
    assert len({int(i) for g in got for i in g.ids}) == 3  # every person a new id


def test_scores_pool() -> None:
    gt = [truth(0, [(1, 0.0, 0.0)])]
    a = clear_mot(gt, [hyp(0, [(2, 0.1, 0.0)])])
    b = clear_mot(gt, [hyp(0, [(2, 2.0, 0.0)])])
    s = a + b
    assert (s.visible, s.matches, s.misses, s.false_alarms) == (2, 1, 1, 1)
    assert s.by_state == {"walking": [2, 1]} and a.by_state == {"walking": [1, 1]}


def test_only_the_labelled_region_judges_false_alarms() -> None:
    """Outside the box where a bag labels people, a hypothesis is nobody's false alarm unless
    it is near someone labelled; inside, it is."""
    from harstream.evaluation.people import where_labelled

    lo, hi = np.array([0.0, -1.0]), np.array([4.0, 1.0])
    gt = [truth(0, [(1, 3.9, 0.9)]), truth(1, [])]
    hy = [
        hyp(0, [(5, 4.2, 1.1), (6, 2.0, 0.0), (7, -1.0, 2.0)]),  # outside but near her; inside
        hyp(1, [(5, 4.5, 0.0), (6, 2.0, 0.0)]),
    ]
    kept = where_labelled(hy, gt, lo, hi)
    assert [h.ids.tolist() for h in kept] == [[5, 6], [6]]
    whole, there = clear_mot(gt, hy), clear_mot(gt, kept)
    assert (whole.matches, whole.false_alarms) == (1, 4)
    assert (there.matches, there.false_alarms) == (1, 2)
