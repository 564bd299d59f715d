"""The density grid's decay, pruning and files, exactly (mutation survivors of grid.py)."""

from __future__ import annotations

import numpy as np
import pytest

from harstream.density.grid import _RESCALE_AT, GridDensity, merge
from harstream.density.state import load_state, save_state
from harstream.errors import DensityError

H = 10**9
A, B = np.array([[0.1, 0.1]]), np.array([[50.0, 50.0]])  # far apart: no kernel reaches across


def _pruned() -> GridDensity:
    """A at 5 s with weight 2^65; B 66 half-lives later with weight 1: the rebase at B's
    insertion scales A to 2^65 x 2^-66 = 0.5, below the prune weight 0.75: A is forgotten."""
    g = GridDensity(0.5, half_life_ns=H, prune_weight=0.75)
    g.add(A, t_ns=[5 * H], weights=[2.0**65])
    g.add(B, t_ns=[71 * H], weights=[1.0])
    return g


def test_a_rebase_scales_everything_and_forgets_cells_below_the_prune_weight():
    assert _RESCALE_AT < 66
    g = _pruned()
    assert g.n_cells == 1 and g._dropped == 0.5  # the forgotten weight, for the error bound
    cells, w = g.cells()
    assert cells.tolist() == [[100, 100]] and w.tolist() == [1.0]
    d = g.density(np.vstack([A, B])).values
    assert d[0] == 0.0 and d[1] == pytest.approx(1.0, abs=1e-9)
    g.add(B, t_ns=[71 * H], weights=[1.0])  # the surviving cell is still found, not duplicated
    assert g.n_cells == 1 and g.cells()[1].tolist() == [2.0]
    later = GridDensity(0.5, half_life_ns=H, prune_weight=0.75)
    later.add(A, t_ns=[0], weights=[0.75 * 2.0**66])
    later.add(B, t_ns=[66 * H], weights=[1.0])  # A is now exactly the prune weight: kept
    assert later.n_cells == 2 and later._dropped == 0.0
    assert sorted(later.cells()[1].tolist()) == [0.75, 1.0]


def test_decay_is_relative_to_the_first_time_not_to_zero():
    g = GridDensity(0.5, half_life_ns=H)
    g.add(A, t_ns=[1000 * H], weights=[2.0**70])
    g.add(A, t_ns=[1067 * H], weights=[1.0])  # a rebase 67 half-lives after the first time
    assert g.cells()[1].tolist() == [pytest.approx(2.0**3 + 1.0)]
    assert g.density(A).values[0] == pytest.approx(9.0, rel=1e-9)


def test_nbytes_is_the_state_arrays():
    g = GridDensity(0.5)
    g.add(np.random.default_rng(0).normal(0, 3, (500, 2)))
    assert g.nbytes() == g._moments.nbytes + g._cells.nbytes + g._weight.nbytes > 0


def test_every_setting_and_the_forgotten_weight_survive_a_file_copy_and_merge(tmp_path):
    g = GridDensity(0.4, tol=1e-3, order=7, half_life_ns=H, prune_weight=0.75)
    g.add(A, t_ns=[5 * H], weights=[2.0**65])
    g.add(B, t_ns=[71 * H], weights=[1.0])
    g.save(tmp_path / "g.npz")
    empty = GridDensity(0.4, tol=1e-3, order=7, half_life_ns=H, prune_weight=0.75)
    for h in (GridDensity.load(tmp_path / "g.npz"), g.copy(), merge(g, empty)):
        assert (h.sigma, h.tol, h.order, h.half_life_ns, h.prune_weight) == (0.4, 1e-3, 7, H, 0.75)
        assert h.n_cells == 1 and h._dropped == g._dropped == 0.5 and h.count == 2
        assert h.density(B).values.tolist() == pytest.approx(g.density(B).values.tolist())
        h.add(B, t_ns=[71 * H])  # its cell is found again
        assert h.n_cells == 1


def test_a_file_that_is_not_a_state_or_whose_arrays_disagree_is_refused(tmp_path):
    np.savez(tmp_path / "x.npz", a=np.zeros(3))
    with pytest.raises(DensityError, match=r"not a harstream density state"):
        GridDensity.load(tmp_path / "x.npz")
    g = GridDensity(0.5)
    g.add(np.array([[0.0, 0.0], [3.0, 3.0]]))
    g.save(tmp_path / "g.npz")
    meta, (cells, moments, weight) = load_state(
        tmp_path / "g.npz", "harstream.grid-density/1", "x", ("cells", "moments", "weight")
    )
    meta.pop("format")
    arrays = {"cells": cells, "moments": moments, "weight": weight[:1]}
    save_state(tmp_path / "bad.npz", "harstream.grid-density/1", meta, **arrays)
    with pytest.raises(DensityError, match="inconsistent density state arrays"):
        GridDensity.load(tmp_path / "bad.npz")


def test_forgotten_weight_decays_with_each_rebase_and_adds_up():
    g = _pruned()  # 0.5 forgotten at 71 s
    g.add(np.array([[-40.0, 10.0], [20.0, -20.0]]), t_ns=[71 * H] * 2, weights=[0.7, 4.0])
    g._rebase(72 * H)  # everything halves: B (1 -> 0.5) and the 0.7 cell are forgotten too
    assert g._dropped == pytest.approx(0.5 * 0.5 + 0.5 + 0.35, rel=1e-12)
    assert g.n_cells == 1 and g.cells()[1].tolist() == [pytest.approx(4.0)]  # as of 71 s


def test_cells_weigh_as_of_the_latest_time():
    g = GridDensity(0.5, half_life_ns=H)
    g.add(A, t_ns=[0])
    g.add(B, t_ns=[2 * H])
    assert sorted(g.cells()[1].tolist()) == [pytest.approx(0.25), pytest.approx(1.0)]


def test_a_partial_prune_keeps_the_moments_of_the_cells_it_keeps(rng):
    """A pile of 40 copies of 30 positions (cells of weight 40 or more) and lone positions
    far away: one rebase forgets the lone ones; the density at the pile is unchanged."""
    pile = np.repeat(rng.normal(0, 0.5, (30, 2)), 40, axis=0)
    lone = rng.uniform(60, 90, (50, 2))
    g = GridDensity(0.5, half_life_ns=H, prune_weight=0.6)
    g.add(np.vstack([pile, lone]), t_ns=np.zeros(len(pile) + 50, np.int64))
    before = g.density(pile[::40]).values
    g._rebase(H)
    assert g._dropped == pytest.approx(25.0)  # 50 lone positions of weight 0.5
    assert np.allclose(g.density(pile[::40], at_ns=H).values, before / 2, rtol=1e-9)


def test_merging_decaying_states_adds_forgotten_weight_and_keeps_the_latest_time():
    a, b = _pruned(), _pruned()  # 0.5 forgotten each, latest insertion at 71 s
    b.add(B, t_ns=[75 * H], weights=[1.0])
    m = merge(a, b)
    assert m.t_last_ns == 75 * H and merge(b, a).t_last_ns == 75 * H
    assert m._dropped * m._now_factor() == pytest.approx(0.5 * 2.0**-4 + 0.5 * 2.0**-4)
    assert GridDensity(0.5, half_life_ns=H).t_last_ns is None
    assert merge(GridDensity(0.5), GridDensity(0.5)).t_last_ns is None
    with pytest.raises(DensityError, match=r"^cannot merge density states with different sigma"):
        merge(a, GridDensity(0.5))
