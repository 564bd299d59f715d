"""Seconds per cell per time bin: a place's series read from them, two runs' bins added, a fixed
observer's span, and the presence model filling them as it goes."""

from __future__ import annotations

import numpy as np
import pytest

from harstream.errors import ParameterError
from harstream.geometry.polygon import rectangle
from harstream.observation import Observations
from harstream.presence.batch import find_presence
from harstream.presence.params import PresenceParams
from harstream.temporal import cells as cells_module
from harstream.temporal.cells import CellBins, series_json

NS = 1_000_000_000
BIN = 900 * NS


def _fed(bins: CellBins, rng: np.random.Generator, n: int) -> None:
    for _ in range(n):
        t = int(rng.integers(0, 4 * BIN))
        i0, j0 = (int(v) for v in rng.integers(-20, 20, 2))
        bins.add_observed(i0, j0, rng.random((7, 5)) * (rng.random((7, 5)) < 0.7), t)
        bins.add_dwell(rng.uniform(-4, 4, (3, 2)), rng.random(3), rng.integers(0, 4 * BIN, 3))


def test_a_place_gets_its_own_dwell_and_the_mean_of_the_seconds_it_was_watched():
    bins = CellBins(cell=0.2, bin_ns=BIN)
    seen = np.zeros((10, 5))  # x 0..2 m, y 0..1 m: the west metre seen 10 s, the east 30 s
    seen[:5], seen[5:] = 10.0, 30.0
    bins.add_observed(0, 0, seen, t_ns=BIN + 5)
    bins.add_dwell(
        np.array([[0.5, 0.5], [1.5, 0.5], [5.0, 5.0]]),
        np.array([2.0, 3.0, 9.0]),
        np.array([BIN + 1, 2 * BIN + 1, BIN]),
    )
    west = bins.series(rectangle(0.5, 0.5, 1.0, 1.0))
    whole = bins.series(rectangle(1.0, 0.5, 2.0, 1.0))
    assert (west.first, whole.first) == (1, 1)  # bins 1 and 2 (epoch-aligned)
    assert west.observed_s.tolist() == [10.0, 0.0] and west.dwell_s.tolist() == [2.0, 0.0]
    assert whole.observed_s.tolist() == [20.0, 0.0] and whole.dwell_s.tolist() == [2.0, 3.0]
    tiny = bins.series(rectangle(1.7, 0.5, 0.05, 0.05))  # no fine cell's centre inside
    assert tiny.observed_s[0] == 30.0


@pytest.mark.parametrize(("pending", "parts"), [(7, 32), (200_000, 2), (200_000, 32)])
def test_two_runs_bins_add_up_to_one_fed_both(monkeypatch, pending, parts):
    monkeypatch.setattr(cells_module, "PENDING", pending)  # summed often, or only when read
    monkeypatch.setattr(cells_module, "PARTS", parts)  # pending arrays joined often, or not
    rng = np.random.default_rng(1)
    a, b, both = CellBins(0.2), CellBins(0.2), CellBins(0.2)
    for target in (a, both):
        _fed(target, np.random.default_rng(2), 30)
    for target in (b, both):
        _fed(target, np.random.default_rng(3), 30)
    merged = a.merge(b)
    for poly in (rectangle(*rng.uniform(-3, 3, 2), 2.0, 1.5) for _ in range(5)):
        x, y = merged.series(poly), both.series(poly)
        assert x.first == y.first
        np.testing.assert_allclose(x.observed_s, y.observed_s, rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(x.dwell_s, y.dwell_s, rtol=1e-6, atol=1e-6)
    assert len(both.observed._parts) < max(parts, 2) + 1  # what a snapshot writes stays few
    with pytest.raises(ParameterError):
        a.merge(CellBins(0.2, bin_ns=2 * BIN))


def test_a_fixed_observer_watches_every_bin_of_its_span_for_its_share():
    bins = CellBins(0.2)
    bins.add_span(np.array([0.0, 0.0]), np.array([3.0, 3.0]), BIN // 2, 3 * BIN)
    s = bins.series(rectangle(1.0, 1.0, 1.0, 1.0))
    assert s.first == 0 and s.observed_s.tolist() == [450.0, 900.0, 900.0]


def test_the_presence_model_keeps_when_each_place_was_watched_and_used():
    """A robot standing by a desk 2 x 10 minutes, half an hour apart; someone sits there the
    first time only. The desk's series: both looks watched, dwell only in the first."""
    t0 = 1_773_000_000 * NS // BIN * BIN  # a bin's start
    t = np.r_[np.arange(0, 600, 0.5), np.arange(1800, 2400, 0.5)]
    sitting = t < 600
    xy = np.where(sitting[:, None], [[2.0, 0.0]], np.nan)
    obs = Observations.create(t0 + (t * NS).astype(np.int64), xy, robot_xy=np.zeros((len(t), 2)))
    result = find_presence(obs, PresenceParams())
    assert len(result.hars) == 1
    s = result.bins.series(result.hars[0].polygon)
    assert s.first * s.bin_ns == t0 and len(s.observed_s) == 3
    # (the desk's far side is beyond the reach learnt from detections all 2 m off)
    assert 400 < s.observed_s[0] <= 600 and s.observed_s[1] == 0
    assert s.observed_s[2] == pytest.approx(s.observed_s[0], rel=0.02)
    assert s.dwell_s[0] > 500 and s.dwell_s[2] == 0
    doc = series_json(result.bins, result.hars)
    assert doc["bin_s"] == 900 and doc["hars"][0]["first_ns"] == t0
    assert doc["hars"][0]["dwell_s"][2] == 0 and doc["hars"][0]["observed_s"][1] == 0
