"""A place's bins: added where they fall, merged by addition, unwatched bins left out."""

from __future__ import annotations

import numpy as np
import pytest

from harstream.errors import ParameterError
from harstream.temporal.series import BIN_NS, BinSeries

NS = 1_000_000_000


def _fed(rng, n: int, lo: int, hi: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    t = rng.integers(lo, hi, n) * NS
    return t, rng.uniform(0, 5, n), rng.uniform(0, 10, n)


def test_two_parts_merged_are_one_series_fed_both():
    rng = np.random.default_rng(0)
    a, b = _fed(rng, 200, 10_000, 20_000), _fed(rng, 300, 15_000, 40_000)
    one, left, right = BinSeries(), BinSeries(), BinSeries()
    for t, d, o in (a, b):
        one.add(t, d, o)
    left.add(*a)
    right.add(*b)
    for got in (left.merge(right), right.merge(left)):
        assert got.first == one.first and len(got.dwell_s) == len(one.dwell_s)
        assert np.allclose(got.dwell_s, one.dwell_s) and np.allclose(got.observed_s, one.observed_s)
    assert len(left.dwell_s) == (20_000 * NS - 1) // BIN_NS - 10_000 * NS // BIN_NS + 1
    empty = BinSeries()
    assert empty.merge(left).first == left.first and left.merge(empty).first == left.first
    with pytest.raises(ParameterError, match="bins differ"):
        left.merge(BinSeries(bin_ns=60 * NS))


def test_bins_are_aligned_on_the_epoch_and_unwatched_ones_are_missing():
    s = BinSeries(bin_ns=900 * NS)
    s.add(np.array([1799, 3600, 3601, 9000]) * NS, [0.0, 30.0, 0.0, 0.0], [60.0, 300.0, 0.0, 0.0])
    assert s.first == 1 and s.starts_ns.tolist() == [k * 900 * NS for k in range(1, 11)]
    mid, occupied, share, rate = s.states()
    assert mid.tolist() == [1350 * NS, 4050 * NS]  # bins 1 and 4; the rest nobody watched
    assert occupied.tolist() == [0.0, 1.0] and share.tolist() == [60 / 900, 300 / 900]
    assert rate.tolist() == [0.0, 0.1]
    assert len(s.states(min_observed_s=100.0)[0]) == 1
    with pytest.raises(ParameterError):
        BinSeries(bin_ns=0)
