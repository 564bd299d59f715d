"""Grid DBSCAN: scikit-learn's labels exactly, on tiny, random, tied and real inputs."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sklearn.cluster import DBSCAN

from harstream.clustering.dbscan import dbscan
from harstream.errors import ParameterError
from harstream.sources.positions import read_positions
from tests.conftest import office_like, shared


def _sklearn(xy: np.ndarray, eps: float, min_pts: int) -> tuple[np.ndarray, np.ndarray]:
    fit = DBSCAN(eps=eps, min_samples=min_pts).fit(xy)
    core = np.zeros(len(xy), dtype=bool)
    core[fit.core_sample_indices_] = True
    return fit.labels_, core


def _same_as_sklearn(xy: np.ndarray, eps: float, min_pts: int) -> None:
    ours = dbscan(xy, eps, min_pts)
    labels, core = _sklearn(xy, eps, min_pts)
    assert np.array_equal(ours.core, core)
    assert np.array_equal(ours.labels, labels)


def test_tiny_input_exact_labels():
    xy = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [10.0, 0.0], [10.5, 0.0], [30.0, 30.0]])
    res = dbscan(xy, eps=1.0, min_pts=2)
    assert res.labels.tolist() == [0, 0, 0, 1, 1, -1]
    assert res.n_clusters == 2


def test_eps_is_inclusive_and_min_pts_counts_the_point_itself():
    xy = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    res = dbscan(xy, eps=1.0, min_pts=3)
    assert res.core.tolist() == [False, True, False]  # the middle point has 3 incl. itself
    assert res.labels.tolist() == [0, 0, 0]  # the ends are border points
    assert dbscan(xy, eps=0.999, min_pts=2).labels.tolist() == [-1, -1, -1]


def test_border_point_joins_lowest_numbered_cluster():
    # two clusters share border point 3; scikit-learn gives it to the cluster found first
    x = [0.0, 0.2, 0.4, 0.6, 1.5, 2.4, 2.6, 2.8, 3.0]
    xy = np.column_stack([x, np.zeros(len(x))])
    res = dbscan(xy, eps=1.0, min_pts=4)
    assert res.core.tolist() == [True] * 4 + [False] + [True] * 4
    assert res.labels.tolist() == [0, 0, 0, 0, 0, 1, 1, 1, 1]
    rev = dbscan(xy[::-1].copy(), eps=1.0, min_pts=4)
    assert rev.labels.tolist() == [0, 0, 0, 0, 0, 1, 1, 1, 1]  # now the right-hand one is first
    _same_as_sklearn(xy, 1.0, 4)
    _same_as_sklearn(xy[::-1].copy(), 1.0, 4)


def test_min_pts_one_makes_everything_core():
    xy = np.array([[0.0, 0.0], [5.0, 5.0]])
    assert dbscan(xy, 1.0, 1).labels.tolist() == [0, 1]


def test_empty_and_single():
    assert dbscan(np.empty((0, 2)), 1.0, 3).labels.tolist() == []
    assert dbscan(np.array([[1.0, 2.0]]), 1.0, 3).labels.tolist() == [-1]


@pytest.mark.parametrize(
    ("eps", "min_pts"), [(0, 3), (-1.0, 3), (float("inf"), 3), (1.0, 0), (1.0, 2.5), (1.0, True)]
)
def test_bad_parameters(eps, min_pts):
    with pytest.raises(ParameterError):
        dbscan(np.zeros((3, 2)), eps, min_pts)


@settings(max_examples=60, deadline=None)
@given(
    st.integers(min_value=1, max_value=300),
    st.sampled_from([0.3, 0.5, 1.0, 1.4]),
    st.integers(min_value=1, max_value=8),
    st.integers(min_value=0, max_value=2),
    st.integers(min_value=0, max_value=2**31),
)
def test_random_inputs_match_sklearn(n, eps, min_pts, decimals, seed):
    # coordinates rounded to a lattice put many pairs exactly at eps: the inclusive edge case
    xy = np.random.default_rng(seed).uniform(0, 8, (n, 2)).round(decimals)
    _same_as_sklearn(xy, eps, min_pts)


def test_dense_clusters_match_sklearn(rng):
    _same_as_sklearn(office_like(rng, 20_000), 0.3, 10)


@pytest.mark.parametrize(
    ("name", "eps", "min_pts"),
    [("students001", 1.4, 3), ("students001", 0.25, 6), ("biwi_eth", 0.5, 4)],
)
def test_real_trajectories_match_sklearn(name, eps, min_pts):
    obs, _ = read_positions(shared(f"positions/eth_ucy/{name}.txt"), "ethucy")
    _same_as_sklearn(obs.xy, eps, min_pts)


def test_dense_cells_keep_eps_inclusive():
    """A surviving mutant (``<= eps**2`` -> ``<`` on the dense-cell path: the tree check and its
    exact fallback) gave 2 clusters here, where scikit-learn gives 1: two piles of 10 points
    exactly Eps apart (10 x 10 pairs: not the small-cell path)."""
    xy = np.vstack([np.zeros((10, 2)), np.tile([1.0, 0.0], (10, 1))])
    _same_as_sklearn(xy, 1.0, 3)
    assert dbscan(xy, 1.0, 3).n_clusters == 1
