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
    (mc, mw), (bc, bw) = merged.cells(), both.cells()
    om, ob = np.lexsort(mc.T), np.lexsort(bc.T)
    assert np.array_equal(mc[om], bc[ob]) and np.allclose(mw[om], bw[ob])  # weights add up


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
    assert grid.density(np.array([[50.0, 50.0]])).values[0] == pytest.approx(1.0)  # the kept one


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
    ("kwargs", "why"),
    [
        ({"sigma": 0}, r"^sigma must be a finite number > 0, got 0$"),
        ({"sigma": -1.0}, r"^sigma must be a finite number > 0, got -1.0$"),
        ({"sigma": float("nan")}, r"^sigma must be a finite number > 0, got nan$"),
        ({"sigma": 0.5, "tol": 0}, r"^tol must be in \(0, 1\), got 0$"),
        ({"sigma": 0.5, "tol": 1}, r"^tol must be in \(0, 1\), got 1$"),
        ({"sigma": 0.5, "tol": 1.5}, r"^tol must be in \(0, 1\), got 1.5$"),
        ({"sigma": 0.5, "half_life_ns": 0}, r"^half_life_ns must be > 0, got 0$"),
    ],
)
def test_bad_parameters(kwargs, why):
    with pytest.raises(ParameterError, match=why):
        GridDensity(**kwargs)


def test_the_smallest_settings_are_accepted():
    g = GridDensity(0.5, half_life_ns=1)  # one nanosecond is a half-life
    g.add(np.array([[0.0, 0.0]]), t_ns=[0])
    assert g.density(np.array([[0.0, 0.0]])).values[0] == pytest.approx(1.0)
    assert GridDensity(0.5).prune_weight == 1e-9


def test_non_finite_positions_are_refused():
    with pytest.raises(
        ParameterError, match=r"^positions must be finite \(pre-processing rejects the others\)$"
    ):
        GridDensity(0.5).add(np.array([[0.0, np.nan]]))


def test_positions_up_to_the_last_cell_index_and_not_beyond():
    from harstream.density.grid import _MAX_CELL

    g = GridDensity(1.0)
    g.add(np.array([[_MAX_CELL - 1.5, 0.0]]))  # cell _MAX_CELL - 2
    g.add(np.array([[-(_MAX_CELL - 1.0), 0.0]]))  # cell -(_MAX_CELL - 1): still fine
    assert g.n_cells == 2
    with pytest.raises(
        ParameterError, match=r"^positions are too far from the origin for this sigma$"
    ):
        g.add(np.array([[float(_MAX_CELL), 0.0]]))


def test_empty_state_and_empty_query():
    grid = GridDensity(0.5)
    empty = grid.density(np.array([[1.0, 2.0]]))
    assert empty.values.tolist() == [0.0] and empty.bound.tolist() == [0.0]
    assert empty.radius_cells == 0
    grid.add(np.empty((0, 2)))
    grid.add(np.array([[0.0, 0.0]]))
    assert len(grid.density(np.empty((0, 2))).values) == 0


@pytest.mark.parametrize("sigma", [0.05, 0.3, 1.1])
def test_queries_anywhere_match_the_exact_sum_within_the_bound(rng, sigma):
    """Queries scattered over and between far-apart clusters (not at the data points), a
    sparse state whose peak is below 1, a decaying state queried later with exclude_self."""
    xy = np.concatenate(
        [rng.normal(0, 0.4, (400, 2)), rng.normal(30, 2.0, (300, 2)), rng.uniform(-60, 60, (50, 2))]
    )
    g = GridDensity(sigma, tol=1e-6)
    g.add(xy)
    q = np.concatenate([rng.uniform(-5, 35, (300, 2)), rng.normal(0, 0.5, (100, 2))])
    d2 = ((q[:, None, :] - xy[None, :, :]) ** 2).sum(-1)
    exact = np.exp(-d2 / (2 * sigma**2)).sum(1)
    got = g.density(q)
    assert (np.abs(got.values - exact) <= got.bound + 1e-12).all()
    assert got.bound.max() <= 1e-6 * exact.max() * (1 + 1e-9)
    assert 3 <= got.radius_cells <= 12
    far = rng.uniform(-40, 40, (60, 2)) * sigma  # kernels barely overlap: peak far below 1
    sparse = GridDensity(sigma, tol=1e-6)
    sparse.add(far)
    s = sparse.density(far, exclude_self=True)
    d2s = ((far[:, None, :] - far[None, :, :]) ** 2).sum(-1)
    want = np.exp(-d2s / (2 * sigma**2)).sum(1) - 1.0
    assert 0 < want.max() < 1.0
    assert (np.abs(s.values - want) <= s.bound + 1e-15).all()
    assert s.bound.max() <= 1e-6 * want.max() * (1 + 1e-9)


def test_a_decaying_state_queried_later_without_each_query_itself(rng):
    h = 10**9
    xy = rng.normal(0, 0.5, (200, 2))
    t = np.sort(rng.integers(0, 20 * h, 200))
    g = GridDensity(0.4, half_life_ns=5 * h)
    g.add(xy, t_ns=t)
    at = 30 * h
    got = g.density(xy, exclude_self=True, t_ns=t, at_ns=at)
    w = np.exp2((t - at) / (5 * h))
    d2 = ((xy[:, None, :] - xy[None, :, :]) ** 2).sum(-1)
    want = np.exp(-d2 / (2 * 0.4**2)) @ w - w
    assert np.allclose(got.values, want, rtol=1e-6, atol=1e-9)
    assert (np.abs(got.values - want) <= got.bound + 1e-9 * want.max()).all()
    assert got.bound.max() <= g.tol * got.values.max()  # the bound, decayed alike, is tight
    latest = g.density(xy, exclude_self=True, t_ns=t)  # at the latest insertion by default
    w_last = np.exp2((t - t.max()) / (5 * h))
    assert np.allclose(latest.values, np.exp(-d2 / (2 * 0.4**2)) @ w_last - w_last, rtol=1e-6)


def test_big_cells_added_twice_and_more_queries_than_a_batch(rng):
    """A cell of 100 positions added twice holds both (the matrix-product path adds up), and
    70,000 queries (more than one evaluation batch) each get their own value."""
    pile = rng.normal(0, 0.05, (100, 2)) + 0.3
    twice, once = GridDensity(0.5), GridDensity(0.5)
    twice.add(pile)
    twice.add(pile)
    once.add(np.vstack([pile, pile]))
    q = rng.uniform(-1, 2, (50, 2))
    assert np.allclose(twice.density(q).values, once.density(q).values, rtol=1e-12)
    xy = rng.uniform(-3, 3, (300, 2))
    g = GridDensity(0.4, tol=1e-6)
    g.add(xy)
    many = rng.uniform(-4, 4, (70_000, 2))
    got = g.density(many)
    d2 = ((many[:, None, :] - xy[None, :, :]) ** 2).sum(-1)
    exact = np.exp(-d2 / (2 * 0.4**2)).sum(1)
    assert (np.abs(got.values - exact) <= got.bound + 1e-12).all()


def test_the_latest_time_never_moves_back():
    for g in (GridDensity(0.5), GridDensity(0.5, half_life_ns=10**9)):
        g.add(np.array([[0.0, 0.0]]), t_ns=[10 * 10**9])
        g.add(np.array([[1.0, 0.0]]), t_ns=[5 * 10**9])  # late-arriving
        assert g.t_last_ns == 10 * 10**9
