"""The grid-hashed density against the exact Algorithm 1, and its streaming properties."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from harstream.density.exact import exact_density
from harstream.density.expansion import taylor_error
from harstream.density.grid import GridDensity, merge
from harstream.errors import DensityError, ParameterError
from harstream.sources.positions import read_positions
from tests.conftest import office_like, shared


def _check_against_exact(xy: np.ndarray, sigma: float, tol: float = 1e-6) -> None:
    grid = GridDensity(sigma, tol=tol)
    grid.add(xy)
    est = grid.density(xy, exclude_self=True)
    exact = exact_density(xy, sigma)
    err = np.abs(est.values - exact)
    assert (err <= est.bound + 1e-9 * exact.max()).all(), "the stated bound must hold"
    assert est.bound.max() <= tol * exact.max(), "the bound must be within tol of the peak"
    assert err.max() <= tol * exact.max()


@pytest.mark.parametrize("sigma", [0.1, 0.5, 1.3])
def test_grid_matches_exact_on_random_office(rng, sigma):
    _check_against_exact(office_like(rng, 3000), sigma)


def test_grid_matches_exact_on_sparse_uniform(rng):
    _check_against_exact(rng.uniform(-50, 50, (2000, 2)), 0.5)


def test_grid_matches_exact_on_duplicates_and_negative_coordinates(rng):
    base = rng.normal(-7.3, 0.3, (200, 2))
    _check_against_exact(np.concatenate([base, base, base[:50]]), 0.4)


@pytest.mark.parametrize("name", ["students003", "crowds_zara01", "biwi_hotel"])
def test_grid_matches_exact_on_real_trajectories(name):
    obs, _ = read_positions(shared(f"positions/eth_ucy/{name}.txt"), "ethucy")
    _check_against_exact(obs.xy, 0.5)


def test_grid_tighter_tol_gives_tighter_bound(rng):
    xy = office_like(rng, 1500)
    loose = GridDensity(0.5, tol=1e-3)
    tight = GridDensity(0.5, tol=1e-9)
    for g in (loose, tight):
        g.add(xy)
    assert tight.order > loose.order
    exact = exact_density(xy, 0.5)
    r_tight = tight.density(xy, exclude_self=True)
    assert np.abs(r_tight.values - exact).max() <= 1e-9 * exact.max()
    assert r_tight.bound.max() < loose.density(xy, exclude_self=True).bound.max()


def test_query_at_new_points_includes_every_point(rng):
    xy = office_like(rng, 800)
    grid = GridDensity(0.7)
    grid.add(xy)
    q = rng.uniform(0, 20, (50, 2))
    d2 = ((q[:, None, :] - xy[None, :, :]) ** 2).sum(-1)
    exact = np.exp(-d2 / (2 * 0.7**2)).sum(1)
    assert np.allclose(grid.density(q).values, exact, atol=1e-6 * exact.max())


def test_taylor_error_falls_with_order():
    errs = [taylor_error(p) for p in range(4, 20)]
    assert all(a > b for a, b in itertools.pairwise(errs))
    assert errs[-1] < 1e-10


def test_memory_grows_with_cells_not_points(rng):
    grid = GridDensity(0.5)
    centre = rng.normal(3.0, 0.3, (1000, 2))
    grid.add(centre)
    cells, size = grid.n_cells, grid.nbytes()
    for _ in range(20):  # twenty times more positions in the same cells
        grid.add(centre[rng.permutation(len(centre))])
    assert grid.n_cells == cells
    assert grid.nbytes() == size
    assert grid.count == 21_000


def test_incremental_inserts_equal_one_batch(rng):
    xy = office_like(rng, 2000)
    one = GridDensity(0.5)
    one.add(xy)
    many = GridDensity(0.5)
    for chunk in np.array_split(xy, 37):
        many.add(chunk)
    q = xy[:300]
    assert np.allclose(one.density(q).values, many.density(q).values, rtol=1e-12, atol=1e-9)


@settings(max_examples=25, deadline=None)
@given(
    st.integers(min_value=0, max_value=400),
    st.integers(min_value=0, max_value=400),
    st.integers(min_value=0, max_value=2**31),
)
def test_merge_equals_state_of_both_inputs(n_a, n_b, seed):
    rng = np.random.default_rng(seed)
    a_xy = rng.normal(0, 3, (n_a, 2))
    b_xy = rng.normal(2, 3, (n_b, 2))
    a, b, both = GridDensity(0.6), GridDensity(0.6), GridDensity(0.6)
    a.add(a_xy)
    b.add(b_xy)
    both.add(np.concatenate([a_xy, b_xy]))
    merged = merge(a, b)
    assert merged.count == n_a + n_b
    assert merged.n_cells == both.n_cells
    q = rng.normal(1, 3, (40, 2))
    assert np.allclose(merged.density(q).values, both.density(q).values, rtol=1e-10, atol=1e-10)
    assert a.count == n_a and b.count == n_b, "merge must not change its inputs"


def test_merge_refuses_different_sigma():
    with pytest.raises(DensityError, match="sigma"):
        merge(GridDensity(0.5), GridDensity(0.6))


def test_decay_halves_weight_after_one_half_life():
    hl = 60 * 10**9
    grid = GridDensity(0.5, half_life_ns=hl)
    grid.add(np.array([[0.0, 0.0]]), t_ns=np.array([0]))
    at0 = grid.density(np.array([[0.0, 0.0]]), at_ns=0).values[0]
    at1 = grid.density(np.array([[0.0, 0.0]]), at_ns=hl).values[0]
    assert at0 == pytest.approx(1.0, rel=1e-9)
    assert at1 == pytest.approx(0.5, rel=1e-9)


@settings(max_examples=20, deadline=None)
@given(
    st.lists(st.integers(min_value=0, max_value=10**13), min_size=1, max_size=30),
    st.integers(min_value=0, max_value=2**31),
)
def test_decay_matches_exactly_weighted_sum(times, seed):
    rng = np.random.default_rng(seed)
    hl = 3 * 10**11  # 5 minutes
    t = np.sort(np.array(times, dtype=np.int64))
    xy = rng.normal(0, 1, (len(t), 2))
    grid = GridDensity(0.8, half_life_ns=hl)
    for k in range(len(t)):  # one by one, in bag-time order, crossing rescales
        grid.add(xy[k : k + 1], t_ns=t[k : k + 1])
    now = int(t[-1])
    w = np.exp2(-(now - t) / hl)
    q = np.array([[0.0, 0.0], [1.0, -1.0]])
    d2 = ((q[:, None, :] - xy[None, :, :]) ** 2).sum(-1)
    expected = (np.exp(-d2 / (2 * 0.8**2)) * w).sum(1)
    got = grid.density(q)
    assert np.all(np.abs(got.values - expected) <= got.bound + 1e-12)


def test_decay_forgets_old_cells_and_bounds_what_it_forgot():
    hl = 10**9
    grid = GridDensity(0.5, half_life_ns=hl, prune_weight=1e-6)
    grid.add(np.array([[0.0, 0.0]]), t_ns=np.array([0]))
    grid.add(np.array([[50.0, 50.0]]), t_ns=np.array([70 * hl]))  # the first now weighs 2^-70
    assert grid.n_cells == 1  # its cell was pruned
    res = grid.density(np.array([[0.0, 0.0]]))
    assert res.values[0] == 0.0
    assert res.bound[0] >= 0.999 * 2.0**-70  # the forgotten weight is part of the bound


def test_save_and_load_round_trip(tmp_path, rng):
    xy = office_like(rng, 1000)
    grid = GridDensity(0.5, half_life_ns=10**12)
    grid.add(xy, t_ns=np.arange(len(xy), dtype=np.int64) * 10**9)
    path = tmp_path / "state.npz"
    grid.save(path)
    back = GridDensity.load(path)
    assert (back.sigma, back.order, back.half_life_ns, back.count) == (
        0.5,
        grid.order,
        10**12,
        1000,
    )
    q = xy[:100]
    assert np.array_equal(back.density(q).values, grid.density(q).values)
    back.add(xy[:10], t_ns=np.full(10, 2000 * 10**9))  # and it keeps working


def test_load_rejects_other_files(tmp_path):
    bad = tmp_path / "bad.npz"
    np.savez(bad, meta=np.array('{"format": "something else"}'))
    with pytest.raises(DensityError, match="format"):
        GridDensity.load(bad)
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip")
    with pytest.raises(DensityError):
        GridDensity.load(junk)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"sigma": 0},
        {"sigma": -1.0},
        {"sigma": float("nan")},
        {"sigma": 0.5, "tol": 0},
        {"sigma": 0.5, "half_life_ns": 0},
    ],
)
def test_bad_parameters(kwargs):
    with pytest.raises(ParameterError):
        GridDensity(**kwargs)


def test_non_finite_positions_are_refused():
    with pytest.raises(ParameterError, match="finite"):
        GridDensity(0.5).add(np.array([[0.0, np.nan]]))


def test_empty_state_and_empty_query():
    grid = GridDensity(0.5)
    assert grid.density(np.array([[1.0, 2.0]])).values.tolist() == [0.0]
    grid.add(np.empty((0, 2)))
    grid.add(np.array([[0.0, 0.0]]))
    assert len(grid.density(np.empty((0, 2))).values) == 0
