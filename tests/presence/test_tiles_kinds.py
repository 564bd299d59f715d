"""Tile grids of every kind copied, merged, saved and pruned (the mutation survivors of
presence/tiles.py): min and max grids, prune and reduce kept through copy and file, decayed
grids merged at the later reference, tiles forgotten at exactly the prune threshold."""

from __future__ import annotations

import numpy as np
import pytest

from harstream.errors import DensityError
from harstream.presence.tiles import TILE, TileGrid

H = 10**9  # a half-life of one second
CELLS = np.array([[0.05, 0.05], [0.15, 0.05], [9.0, 9.0]])  # two cells of one tile, one far


def _kinds(reduce: str) -> tuple[TileGrid, TileGrid]:
    a, b = TileGrid(0.1, reduce=reduce), TileGrid(0.1, reduce=reduce)
    a.add_points(CELLS[:2], [5, 7])
    b.add_points(CELLS[1:], [3, 9])
    return a, b


@pytest.mark.parametrize(("reduce", "want"), [("min", [5, 3, 9]), ("max", [5, 7, 9])])
def test_min_and_max_grids_merge_cell_by_cell(reduce, want):
    a, b = _kinds(reduce)
    m = a.merge(b)
    cells = m.cell_of(CELLS)
    assert m.values_at(cells).tolist() == want and m.values_at(cells).dtype == np.int64
    assert m.reduce == reduce and m.n_tiles == 2
    assert a.values_at(cells)[2] == np.iinfo(np.int64).max * (reduce == "min") + np.iinfo(
        np.int64
    ).min * (reduce == "max")  # the inputs are unchanged (no tile at the far cell)


@pytest.mark.parametrize("reduce", ["sum", "min", "max"])
def test_copy_and_file_keep_kind_prune_and_values(tmp_path, reduce):
    g = TileGrid(0.1, prune=0.25, reduce=reduce)
    g.add_points(CELLS, [4, 2, 6])
    for h in (g.copy(), g.copy().copy()):
        assert (h.reduce, h.prune, h.cell) == (reduce, 0.25, 0.1)
        assert h.values_at(h.cell_of(CELLS)).tolist() == [4, 2, 6]
    c = g.copy()
    c.add_points(CELLS[:1], [1])
    assert g.values_at(g.cell_of(CELLS[:1])).tolist() == [4]  # the copy is independent
    g.save(tmp_path / "g.npz")
    back = TileGrid.load(tmp_path / "g.npz")
    assert (back.reduce, back.prune, back.half_life_ns) == (reduce, 0.25, None)
    got = back.values_at(back.cell_of(CELLS))
    assert got.tolist() == [4, 2, 6] and got.dtype == g.values_at(g.cell_of(CELLS)).dtype


def test_a_file_without_reduce_is_a_sum_grid_and_bad_arrays_are_refused(tmp_path):
    from harstream.density.state import load_state, save_state

    g = TileGrid(0.1)
    g.add_points(CELLS, [1.0, 2.0, 3.0])
    g.save(tmp_path / "g.npz")
    meta, (ij, data) = load_state(
        tmp_path / "g.npz", "harstream.tile-grid/1", "grid", ("ij", "data")
    )
    del meta["reduce"], meta["format"]
    save_state(tmp_path / "old.npz", "harstream.tile-grid/1", meta, ij=ij, data=data)
    old = TileGrid.load(tmp_path / "old.npz")
    assert old.reduce == "sum" and old.total() == 6.0
    save_state(tmp_path / "bad.npz", "harstream.tile-grid/1", meta, ij=ij[:1], data=data)
    with pytest.raises(DensityError, match="inconsistent grid arrays"):
        TileGrid.load(tmp_path / "bad.npz")  # ij of the wrong length, data of the right shape
    assert data.shape[1:] == (TILE, TILE)


def test_decayed_grids_merge_at_the_later_reference_time():
    a, b = TileGrid(0.1, half_life_ns=H), TileGrid(0.1, half_life_ns=H)
    a.add_points(CELLS[:1], [8.0], [0])
    b.add_points(CELLS[:1], [1.0], [2 * H])  # two half-lives later
    m = a.merge(b)
    assert m.values_at(m.cell_of(CELLS[:1])).tolist() == [8.0 / 4 + 1.0]
    assert m.merge(TileGrid(0.1, half_life_ns=H)).total() == pytest.approx(3.0)  # empty: as is
    e = TileGrid(0.1, half_life_ns=H).merge(b)  # no reference time yet: b's
    e.add_points(CELLS[:1], [1.0], [3 * H])
    assert e.values_at(e.cell_of(CELLS[:1])).tolist() == [pytest.approx(1.0 / 2 + 1.0)]


def test_tiles_below_prune_are_forgotten_at_a_rebase_and_the_rest_still_found():
    pts = np.array([[-9.0, -9.0], *CELLS[:2]])  # the faint tile is the first one held
    g = TileGrid(0.1, half_life_ns=H, prune=0.5)
    g.add_points(pts, [2.0**63, 2.0**64, 2.0**64], [0, 0, 0])
    assert g.n_tiles == 2
    g.decay_to(65 * H)  # past the rescale point: 2^64 -> 2^-1 = 0.5 (kept), 2^63 -> 0.25
    assert g.n_tiles == 1
    assert g.values_at(g.cell_of(pts)).tolist() == [0.0, 0.5, 0.5]
    g.add_points(pts[:1], [1.0], [65 * H])  # the faint tile comes back as a new one
    assert g.n_tiles == 2 and g.values_at(g.cell_of(pts)).tolist() == [1.0, 0.5, 0.5]
