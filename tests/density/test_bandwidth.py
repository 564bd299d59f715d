"""sigma = auto: LSCV from the pair-distance table equals LSCV from all pairs."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy.spatial.distance import pdist

from harstream.density.bandwidth import lscv_curve, lscv_sigma
from harstream.errors import ParameterError


def _exact_lscv(xy: np.ndarray, h: float) -> float:
    n = len(xy)
    d2 = pdist(xy) ** 2
    s_h = 2 * np.exp(-d2 / (2 * h * h)).sum()
    s_2h = 2 * np.exp(-d2 / (4 * h * h)).sum()
    return (n + s_2h) / (4 * np.pi * h * h * n * n) - s_h / (np.pi * h * h * n * (n - 1))


def test_lscv_curve_matches_all_pairs(rng):
    xy = np.concatenate([rng.normal(0, 1, (500, 2)), rng.normal(4, 0.3, (300, 2))])
    sig = np.array([0.05, 0.1, 0.3, 1.0, 2.0])
    exact = np.array([_exact_lscv(xy, h) for h in sig])
    assert np.allclose(lscv_curve(xy, sig), exact, rtol=2e-3)


def test_lscv_sigma_is_the_minimiser(rng):
    xy = rng.normal(0, 1, (600, 2))
    grid = np.geomspace(0.05, 3, 300)
    best = grid[np.argmin([_exact_lscv(xy, h) for h in grid])]
    assert lscv_sigma(xy) == pytest.approx(best, rel=0.05)
    # a Gaussian sample: the optimum is near the normal-reference width n^(-1/6)
    assert 0.5 * 600 ** (-1 / 6) < lscv_sigma(xy) < 2 * 600 ** (-1 / 6)


def test_lscv_warns_on_duplicates(rng):
    xy = np.repeat(rng.normal(0, 1, (50, 2)), 20, axis=0)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        lscv_sigma(xy)
    assert any("duplicates" in str(w.message) for w in caught)


@pytest.mark.parametrize("xy", [np.zeros((1, 2)), np.zeros((10, 2))])
def test_lscv_refuses_degenerate_input(xy):
    with pytest.raises(ParameterError):
        lscv_sigma(xy)


@pytest.mark.parametrize("far", [1e308, -1e308, 5e6])
def test_lscv_refuses_a_corrupt_coordinate(rng, far):
    """Found by a hostile user: a coordinate of 1e308 overflowed inside SciPy."""
    xy = np.vstack([rng.normal(0, 1, (50, 2)), [[far, 0.0]]])
    with pytest.raises(ParameterError, match="a coordinate is corrupt"):
        lscv_sigma(xy)
