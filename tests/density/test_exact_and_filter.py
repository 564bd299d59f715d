"""Algorithm 1's exact reference and the threshold filter."""

from __future__ import annotations

import numpy as np
import pytest

from harstream.density.exact import exact_density
from harstream.density.filter import density_filter
from harstream.errors import ParameterError


def test_exact_density_excludes_self_and_sums_others():
    xy = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 2.0]])
    d = exact_density(xy, 1.0)
    e1, e4, e5 = np.exp(-0.5), np.exp(-2.0), np.exp(-2.5)
    assert d == pytest.approx([e1 + e4, e1 + e5, e4 + e5])


def test_exact_density_weighs_the_others_and_refuses_a_zero_sigma():
    xy = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 2.0]])
    e1, e4, e5 = np.exp(-0.5), np.exp(-2.0), np.exp(-2.5)
    d = exact_density(xy, 1.0, weights=[2, 3, 0.5])  # a list of ints and floats
    assert d == pytest.approx([3 * e1 + 0.5 * e4, 2 * e1 + 0.5 * e5, 2 * e4 + 3 * e5])
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ParameterError, match="sigma must be > 0"):
            exact_density(xy, bad)


def test_exact_density_chunking_does_not_change_result(rng):
    xy = rng.normal(0, 2, (500, 2))
    assert np.allclose(exact_density(xy, 0.5, chunk=7), exact_density(xy, 0.5, chunk=4096))


def test_filter_is_strict_and_relative_to_peak():
    d = np.array([0.0, 4.0, 4.0000001, 10.0])
    assert density_filter(d, 0.4).tolist() == [False, False, True, True]
    assert density_filter(d, 0.4, peak=20.0).tolist() == [False, False, False, True]
    assert density_filter(np.array([]), 0.4).tolist() == []


@pytest.mark.parametrize("theta", [-0.1, 1.5, float("nan")])
def test_filter_rejects_bad_theta(theta):
    with pytest.raises(ParameterError, match="theta"):
        density_filter(np.ones(3), theta)


def test_filter_takes_theta_at_both_ends_and_keeps_its_dtype():
    d = np.array([0.0, 1.0, 10.0])
    assert density_filter(d, 0.0).tolist() == [False, True, True]  # theta 0: density > 0
    assert density_filter(d, 1.0).tolist() == [False, False, False]  # nothing above the peak
    assert density_filter(d, 1).tolist() == [False, False, False]  # an int is a number too
    assert density_filter(np.array([]), 0.4).dtype == np.bool_
    assert density_filter([1, 4, 10], 0.4).tolist() == [False, False, True]  # ints as floats
