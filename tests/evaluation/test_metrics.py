"""The thesis's evaluation tables."""

from __future__ import annotations

import numpy as np
import pytest

from harstream.errors import SourceError
from harstream.evaluation.metrics import (
    clustering_confusion,
    confusion,
    filter_confusion,
    read_truth,
)


def test_confusion_and_rates():
    c = confusion([1, 1, 0, 0, 1], [1, 0, 0, 1, 1])
    assert (c.tp, c.fp, c.tn, c.fn) == (2, 1, 1, 1)
    assert c.recall == pytest.approx(2 / 3)
    assert c.precision == pytest.approx(2 / 3)
    assert c.fallout == pytest.approx(0.5)
    assert np.isnan(confusion([0], [0]).recall)


def test_filter_sweep_counts_rejected_as_filtered():
    density = np.array([10.0, 5.0, 1.0, np.nan, 9.0])
    truth = np.array([True, True, False, True, False])
    (t1, c1), (t2, c2) = filter_confusion(density, truth, [0.05, 0.6])
    assert (t1, c1.tp, c1.fp, c1.tn, c1.fn) == (0.05, 2, 2, 0, 1)
    assert (t2, c2.tp, c2.fp, c2.tn, c2.fn) == (0.6, 1, 1, 1, 2)


def test_clustering_against_regions():
    regions = [("desk", np.array([[0, 0], [1, 0], [1, 1], [0, 1.0]]))]
    xy = np.array([[0.5, 0.5], [0.6, 0.6], [5, 5], [6, 6.0]])
    c = clustering_confusion(xy, np.array([True, False, True, False]), regions)
    assert (c.tp, c.fn, c.fp, c.tn) == (1, 1, 1, 1)


def test_read_truth(tmp_path):
    f = tmp_path / "t.csv"
    f.write_text("t,x,y,truth\n0,0,0,1\n1,0,0,false\n2,0,0,person\n")
    assert read_truth(f, 3).tolist() == [True, False, True]
    with pytest.raises(SourceError, match="3 truth labels for 4"):
        read_truth(f, 4)
    f.write_text("t,truth\n0,maybe\n")
    with pytest.raises(SourceError, match="maybe"):
        read_truth(f, 1)
    f.write_text("t,x\n0,1\n")
    with pytest.raises(SourceError, match="no 'truth' column"):
        read_truth(f, 1)


def test_box_matching():
    from harstream.evaluation.boxes import match
    from harstream.geometry.boxes import iou_matrix

    truth = np.array([[0, 0, 10, 10], [20, 0, 30, 10]], dtype=float)
    pred = np.array([[1, 0, 11, 10, 0.9], [50, 50, 60, 60, 0.8], [21, 1, 31, 11, 0.7]])
    assert iou_matrix(pred, truth)[0, 0] == pytest.approx(90 / 110)
    c = match(pred, truth)
    assert (c.tp, c.fp, c.fn) == (2, 1, 0)
    c = match(pred, truth[:1], ignore=np.array([[50, 50, 60, 60.0]]))
    assert (c.tp, c.fp, c.fn) == (1, 1, 0)  # the third box overlaps nothing: still false
    assert (match(np.empty((0, 5)), truth).fn, match(pred, np.empty((0, 4))).fp) == (2, 3)
