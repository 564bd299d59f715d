"""sigma = auto: LSCV from the pair-distance table equals LSCV from all pairs."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy.spatial.distance import pdist

from harstream.density.bandwidth import (
    far_pairs,
    lowest,
    lscv_curve,
    lscv_sigma,
    near_pairs,
    pair_distance_histogram,
)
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
    extent = np.ptp(xy, axis=0).max()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        lscv_sigma(xy)
    (w,) = caught
    # the smallest candidate is one grid cell of the 1024-bin pair table, named in the warning
    assert f"smallest candidate ({extent / 1023:.4g} m)" in str(w.message)
    assert "duplicates" in str(w.message)


@pytest.mark.parametrize(
    ("xy", "why"),
    [
        (np.zeros((1, 2)), "^sigma=auto needs at least 2 positions$"),
        (np.zeros((10, 2)), "^sigma=auto needs positions that are not all identical$"),
    ],
)
def test_lscv_refuses_degenerate_input(xy, why):
    with pytest.raises(ParameterError, match=why):
        lscv_sigma(xy)
    with pytest.raises(ParameterError, match=why):
        lscv_curve(xy, np.array([1.0]))
    if len(xy) > 1:
        with pytest.raises(ParameterError, match=why):
            pair_distance_histogram(xy)


def test_two_positions_take_the_widest_candidate_half_their_distance():
    xy = np.array([[3.0, -1.0], [3.0, 1.0]])
    assert lscv_sigma(xy) == pytest.approx(1.0, rel=1e-12)
    assert np.isfinite(lscv_curve(xy, np.array([0.1, 1.0]))).all()


def test_lscv_sigma_moves_and_scales_with_the_positions(rng):
    """Translation-invariant and scale-equivariant, also for an offset anisotropic cloud and
    spans below a metre (the pair table is built on each axis from its own minimum)."""
    xy = rng.normal(0, 1, (400, 2)) * [1.0, 0.3]
    s = lscv_sigma(xy)
    assert lscv_sigma(xy + np.array([1000.0, -50.0])) == pytest.approx(s, rel=1e-6)
    assert lscv_sigma(xy * 0.01) == pytest.approx(0.01 * s, rel=1e-6)


def test_lscv_sigma_is_the_refined_minimum_of_its_curve(rng):
    """The parabola step lands on the curve's continuous minimum (the candidates are 1.6 %
    apart; the refined value is within 0.05 % of a 4,001-point search around it)."""
    xy = np.concatenate([rng.normal(0, 1, (300, 2)), rng.normal(5, 0.4, (200, 2))])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # an inner minimum: no warning
        s = lscv_sigma(xy)
    fine = np.geomspace(0.95 * s, 1.05 * s, 4001)
    assert s == pytest.approx(fine[np.argmin(lscv_curve(xy, fine))], rel=5e-4)


def test_lowest_takes_the_vertex_of_the_parabola_through_the_best_three():
    sig = np.exp(np.linspace(-2.0, 2.0, 9))  # log-spaced, 0.5 apart in log sigma
    for best in (-1.3, -0.2, 0.1, 1.4, -1.49):
        score = 3.0 * (np.log(sig) - best) ** 2 - 7.0
        assert np.log(lowest(sig, score)) == pytest.approx(best, abs=1e-9)
    assert lowest(sig, np.log(sig)) == sig[0]  # a minimum on an edge is not refined
    assert lowest(sig, -np.log(sig)) == sig[-1]
    ties = np.r_[np.ones(4), 0.0, 0.0, np.ones(3)]  # the first of two equal: half-way
    assert lowest(sig, ties) == pytest.approx(np.sqrt(sig[4] * sig[5]), rel=1e-12)


def test_near_pairs_are_every_ordered_pair_by_exact_distance(rng):
    pts = np.vstack([rng.uniform(0, 3, (150, 2)), [[1.0, 1.0]] * 3])  # with triplicates
    r0 = 1.5
    r, c = near_pairs(pts, r0)
    d = np.r_[pdist(pts), pdist(pts)]
    edges = np.linspace(0.0, r0, 129)
    assert r[0] == 0.0 and np.allclose(r[1:], 0.5 * (edges[1:] + edges[:-1]))
    assert c[0] == np.sum(d == 0) == 6  # 3 copies: 6 ordered pairs at distance 0
    inside = d[(d > 0) & (d <= r0)]
    assert np.array_equal(c[1:], np.bincount(np.searchsorted(edges, inside) - 1, minlength=128))


def test_far_pairs_are_every_ordered_cell_pair_by_lag_length(rng):
    bins, width = 96, 0.5
    corners = [[0, 0], [bins - 1, bins - 1]] * 2
    exactly_32 = [[40, 3], [72, 3], [5, 50], [5, 82]]  # lags of exactly NEAR_CELLS
    idx = np.vstack([rng.integers(0, bins, (120, 2)), corners, exactly_32])
    r, c = far_pairs(idx, bins, width)
    lag = (idx[:, None, :] - idx[None, :, :]).reshape(-1, 2).astype(float)
    cells = np.hypot(lag[:, 0], lag[:, 1])
    steps = np.floor(cells[cells >= 32] * 4).astype(np.int64)
    want = np.bincount(steps)
    keep = np.flatnonzero(want)
    assert np.array_equal(c, want[keep]) and np.allclose(r, (keep + 0.5) * width / 4)


def test_pair_table_counts_every_ordered_pair_about_once(rng):
    """The two parts meet at 32 cells: true distance below, binned lag above."""
    xy = rng.normal(0, 1, (500, 2)) + np.array([20.0, -7.0])
    r, c, width = pair_distance_histogram(xy, bins=256)
    assert width == pytest.approx(np.ptp(xy, axis=0).max() / 255)
    assert c.sum() == pytest.approx(500 * 499, rel=2e-3)
    d = np.r_[pdist(xy), pdist(xy)]
    for h in (0.05, 0.5, 2.0):  # both kernel sums within the table's accuracy
        assert np.exp(-(r * r) / (2 * h * h)) @ c == pytest.approx(
            np.exp(-(d * d) / (2 * h * h)).sum(), rel=3e-3
        )


@pytest.mark.parametrize(
    "far", [[[1e308, 0.0]], [[-1e308, 0.0]], [[5e6, 0.0]], [[1e308, 0], [-1e308, 0]], [[np.inf, 0]]]
)
def test_lscv_refuses_a_corrupt_coordinate(rng, far):
    """Found by a hostile user: a coordinate of 1e308 overflowed inside SciPy (a span that
    overflows, or inf - inf, is refused the same way, silently on the way)."""
    xy = np.vstack([rng.normal(0, 1, (50, 2)), far, far])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no overflow warning on the way to the refusal
        with pytest.raises(ParameterError, match="a coordinate is corrupt"):
            lscv_sigma(xy)


def test_lscv_takes_a_span_of_exactly_the_limit():
    xy = np.array([[0.0, 0.0], [1e6, 0.0], [5e5, 1.0]])
    assert 0 < lscv_sigma(xy) <= 5e5


def test_the_pair_table_and_the_curve_take_the_bins_asked_for(rng):
    """1024 bins and 400 candidates by default; a ``bins`` given reaches the pair table."""
    xy = rng.normal(0, 1, (300, 2))
    extent = np.ptp(xy, axis=0).max()
    assert pair_distance_histogram(xy)[2] == extent / 1023
    sig = np.array([0.1, 0.4, 1.0])
    for bins in (64, 1024):
        r, c, _ = pair_distance_histogram(xy, bins)
        s_h = np.exp(-(r * r)[None] / (2 * sig[:, None] ** 2)) @ c
        s_2h = np.exp(-(r * r)[None] / (4 * sig[:, None] ** 2)) @ c
        n = len(xy)
        want = (n + s_2h) / (4 * np.pi * sig**2 * n * n) - s_h / (np.pi * sig**2 * n * (n - 1))
        curve = lscv_curve(xy, sig, bins) if bins != 1024 else lscv_curve(xy, sig)
        assert np.allclose(curve, want, rtol=1e-12, atol=0)
    coarse = np.geomspace(extent / 63, extent / 2, 400)
    assert lscv_sigma(xy, bins=64) == lowest(coarse, lscv_curve(xy, coarse, 64))
    assert lscv_sigma(xy) == lscv_sigma(xy, bins=1024, candidates=400)


def test_positions_all_at_infinity_are_refused_quietly():
    xy = np.array([[np.inf, 0.0], [np.inf, 1.0]])  # inf - inf: an invalid span
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ParameterError, match="a coordinate is corrupt"):
            lscv_sigma(xy)
