"""The pipeline equals Algorithm 1 + scikit-learn DBSCAN on the same points."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.cluster import DBSCAN

from harstream.density.exact import exact_density
from harstream.engine.regions import RegionParams, find_regions
from harstream.errors import ParameterError
from harstream.observation import Observations
from harstream.sim.positions import simulate_positions
from harstream.sources.positions import read_positions
from tests.conftest import shared


def _reference(xy: np.ndarray, sigma: float, theta: float, eps: float, min_pts: int):
    dens = exact_density(xy, sigma)
    keep = dens > theta * dens.max()
    labels = np.full(len(xy), -1)
    labels[keep] = DBSCAN(eps=eps, min_samples=min_pts).fit(xy[keep]).labels_
    return dens, keep, labels


@pytest.mark.parametrize("name", ["students003", "crowds_zara02", "biwi_eth", "uni_examples"])
def test_matches_algorithm_1_and_sklearn_on_real_data(name):
    obs, _ = read_positions(shared(f"positions/eth_ucy/{name}.txt"))
    params = RegionParams(sigma=0.5, theta=0.4, eps=1.4, min_pts=3)
    res = find_regions(obs, params)
    dens, keep, labels = _reference(obs.xy, 0.5, 0.4, 1.4, 3)
    assert np.abs(res.density - dens).max() <= 1e-6 * dens.max()
    # positions within the error bound of the threshold could go either way; none are
    assert np.array_equal(res.kept, keep)
    assert np.array_equal(res.cluster, labels)
    assert len(res.hars) == labels.max() + 1


def test_simulated_office_finds_the_desks_not_the_corridor():
    sim = simulate_positions(1800, seed=3)
    res = find_regions(sim.obs, RegionParams(sigma=0.5))
    desks = [p for name, kind, p in sim.regions if kind == "har"]
    from harstream.geometry.polygon import contains

    found = sum(any(contains(d, h.centroid[None, :])[0] for h in res.hars) for d in desks)
    assert found >= 6
    corridor = next(p for _, kind, p in sim.regions if kind == "passing")
    assert not any(contains(corridor, h.centroid[None, :])[0] for h in res.hars)
    assert "out_of_range" in set(res.status.tolist())  # the window's people are rejected


def test_auto_parameters_resolve(rng):
    xy = np.concatenate(
        [
            rng.normal((0, 0), 0.3, (400, 2)),
            rng.normal((6, 6), 0.3, (400, 2)),
            rng.uniform(-5, 10, (100, 2)),
        ]
    )
    res = find_regions(
        Observations.create(np.arange(len(xy)), xy), RegionParams(sigma="auto", eps="auto")
    )
    assert 0.05 < res.sigma < 1.0
    assert 0.01 < res.eps < 3.0
    assert len(res.hars) >= 2


def test_empty_and_all_rejected():
    res = find_regions(Observations.empty(), RegionParams(sigma=0.5))
    assert res.hars == [] and len(res.status) == 0
    obs = Observations.create([0, 1], [[np.nan, 0], [np.inf, 1]])
    res = find_regions(obs, RegionParams(sigma=0.5))
    assert res.status.tolist() == ["non_finite", "non_finite"]
    assert np.isnan(res.density).all() and res.cluster.tolist() == [-1, -1]


@pytest.mark.parametrize(
    "kwargs",
    [
        {"sigma": -1},
        {"sigma": "big"},
        {"theta": 2.0},
        {"eps": 0},
        {"min_pts": 0},
        {"peak_quantile": 0},
    ],
)
def test_bad_parameters(kwargs):
    with pytest.raises(ParameterError):
        RegionParams(**kwargs)


def test_peak_quantile_takes_the_reference_peak_below_the_busiest_spot():
    """A surviving mutant ignored peak_quantile: one very busy spot then suppresses the others."""
    rng = np.random.default_rng(4)
    busy = rng.normal([0.0, 0.0], 0.3, (2000, 2))
    quiet = rng.normal([6.0, 0.0], 0.3, (150, 2))
    xy = np.vstack([busy, quiet])
    obs = Observations.create(np.arange(len(xy)) * 10**8, xy)
    by_max = find_regions(obs, RegionParams(sigma=0.5, max_range=None))
    by_q = find_regions(obs, RegionParams(sigma=0.5, max_range=None, peak_quantile=0.05))
    near_quiet = [h for h in by_q.hars if abs(h.centroid[0] - 6.0) < 1.0]
    assert len(near_quiet) == 1
    assert not [h for h in by_max.hars if abs(h.centroid[0] - 6.0) < 1.0]
