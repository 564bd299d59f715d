"""The series' order, the error bound and the choice of radius and order, each against its
definition (density/expansion.py's docstrings)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from harstream.density.expansion import Queries, cell_keys, order_for, powers, taylor_error
from harstream.density.grid import GridDensity
from harstream.errors import ParameterError


def _grid(rng, n=600, sigma=0.5, **kw) -> tuple[GridDensity, np.ndarray]:
    xy = np.concatenate([rng.normal(0, 1.5, (n // 2, 2)), rng.uniform(-8, 8, (n // 2, 2))])
    g = GridDensity(sigma, **kw)
    g.add(xy)
    return g, xy


def _chebyshev_weight(g: GridDensity, target: np.ndarray, m: int) -> np.ndarray:
    cells, weight = g._cells[: g._size], g._weight[: g._size]  # stored units
    far = np.abs(cells[None, :, :] - target[:, None, :]).max(axis=2)
    return np.where(far <= m, weight[None, :], 0.0).sum(axis=1)


def test_order_for_is_the_smallest_order_within_the_target():
    for tol, cells in ((1e-3, 169), (1e-6, 169), (1e-9, 169), (1e-6, 1), (5.0, 1)):
        target = tol / (3.0 * math.e * cells)
        want = next(p for p in range(2, 40) if taylor_error(p) <= target)
        assert order_for(tol, cells) == want
    assert order_for(5.0, 1) == 2  # a loose tolerance: the lowest order, 2
    assert order_for(1e-6) == order_for(1e-6, 13 * 13)
    exact = taylor_error(7) * (3.0 * math.e * 1)  # a target met exactly by order 7
    assert exact / (3.0 * math.e * 1) == taylor_error(7)
    assert order_for(exact, 1) == 7
    with pytest.raises(ParameterError, match="order < 40"):
        order_for(taylor_error(40) * 3.0 * math.e * 1.000001, 1)


def test_powers_are_the_first_p_powers():
    a = np.array([0.5, -2.0, 3.0])
    assert np.array_equal(powers(a, 4), np.stack([a**0, a, a**2, a**3], axis=1))


def test_cell_keys_are_distinct_across_the_int32_range():
    big = 1 << 30
    cells = np.array([[x, y] for x in (-big, -1, 0, 1, big) for y in (-big, -1, 0, 1, big)])
    assert len(set(cell_keys(cells).tolist())) == len(cells)
    assert cell_keys(cells.astype(np.int32)).tolist() == cell_keys(cells).tolist()


def test_the_bound_is_its_formula_over_chebyshev_neighbourhoods(rng):
    hl = 10**9
    g = GridDensity(0.5, half_life_ns=hl, prune_weight=0.6)
    g.add(rng.uniform(-8, 8, (300, 2)), t_ns=np.zeros(300, np.int64))
    g.add(rng.normal(0, 1.5, (300, 2)), t_ns=np.full(300, 40 * hl))  # rebased: old cells ~0
    g.add(rng.uniform(-8, 8, (300, 2)), t_ns=np.full(300, 40 * hl))
    g._rebase(41 * hl)  # half of every weight: lone positions' cells (0.5) are forgotten
    assert g._dropped > 0  # light old cells were pruned: their weight stays in the bound
    q = Queries(rng.uniform(-9, 9, (80, 2)), g)
    total = float(g._weight[: g._size].sum()) + g._dropped
    for m, p in ((3, 2), (4, g.order), (6, 5)):
        w_m, w_m1 = _chebyshev_weight(g, q.cells, m), _chebyshev_weight(g, q.cells, m + 1)
        want = (
            w_m * taylor_error(p)
            + (w_m1 - w_m) * math.exp(-0.5 * m * m)
            + (total - w_m1) * math.exp(-0.5 * (m + 1) ** 2)
        )
        assert np.allclose(q.bound(m, p), want, rtol=1e-12)


def test_radius_then_order_are_the_smallest_within_the_budget(rng):
    g, xy = _grid(rng)
    q = Queries(xy, g)
    full = g.order
    for budget in np.geomspace(1e-9, 10.0, 25) * len(xy):
        m = next((m for m in range(3, 12) if q.bound(m, full).max() <= budget), 11)
        p = next((p for p in range(2, full + 1) if q.bound(m, p).max() <= budget), full)
        assert q.radius_and_order(budget) == (m, p), budget
        exact = float(q.bound(m, p).max())  # a budget met exactly takes the same choice
        assert q.radius_and_order(exact) == (m, p)
    for m0 in (4, 5, 6):  # a budget met exactly at the full order by radius m0
        exact = float(q.bound(m0, full).max())
        assert float(q.bound(m0 - 1, full).max()) > exact  # (so m0 is the smallest radius)
        assert q.radius_and_order(exact)[0] == m0
    assert q.radius_and_order(0.0) == (6, full)  # no peak known: 6 cells, the full order
    assert q.radius_and_order(1e-300) == (11, full)  # unreachable: the widest radius


def test_heaviest_are_the_queries_in_the_heaviest_cells_first_in_order(rng):
    g, _ = _grid(rng)
    cells, weight = g.cells()
    last = cells[np.argmax(cell_keys(cells))]  # the cell with the largest key
    pts = np.vstack(
        [
            (rng.integers(-4, 4, (300, 2)) + rng.uniform(0, 1, (300, 2))) * g.sigma,
            (last + 0.5) * g.sigma,
            [[500.0, 500.0]] * 3,  # no cell there: weight 0
        ]
    )
    q = Queries(pts, g)
    lookup = dict(zip(map(tuple, cells.tolist()), weight.tolist(), strict=True))
    w = np.array([lookup.get(tuple(c), 0.0) for c in np.floor(pts / g.sigma).astype(int).tolist()])
    for k in (1, 64, len(pts)):
        got = q.heaviest(k)
        assert got.dtype == np.int64
        assert got.tolist() == np.argsort(-w, kind="stable")[:k].tolist()


def test_no_order_beyond_the_grid_is_chosen(rng):
    g, xy = _grid(rng)
    q = Queries(xy, g)
    full = g.order
    between = float(q.bound(11, full + 1).max())  # reachable only by an order the grid lacks
    assert between < float(q.bound(11, full).max())
    assert q.radius_and_order(between) == (11, full)
