"""The sparse tile grid: sums per cell, merge = the grid of both, decay, safe save/load."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from harstream.errors import DensityError, ParameterError
from harstream.presence.tiles import TILE, TileGrid

points = st.lists(
    st.tuples(st.floats(-30, 30), st.floats(-30, 30), st.floats(0.1, 5)), min_size=1, max_size=60
)


def _dense(g: TileGrid, lo: int = -200, size: int = 400) -> np.ndarray:
    return g.window(lo, lo, size, size)


def test_points_land_in_their_cells_and_tiles_follow_occupancy():
    g = TileGrid(0.5)
    g.add_points(
        np.array([[0.1, 0.1], [0.4, 0.2], [-0.1, 0.0], [100.0, 100.0]]), np.array([1, 2, 4, 8.0])
    )
    assert g.values_at(np.array([[0, 0], [-1, 0], [200, 200], [5, 5]])).tolist() == [3, 4, 8, 0]
    assert g.n_tiles == 3  # (0, 0), (-1, 0) and the far one: memory follows occupied tiles
    assert g.total() == 15.0


def test_raster_crossing_tile_borders():
    g = TileGrid(1.0)
    block = np.arange(1, 1 + 40 * 3, dtype=float).reshape(40, 3)
    g.add_raster(TILE - 20, -1, block)
    assert np.array_equal(g.window(TILE - 20, -1, 40, 3), block)
    assert g.n_tiles == 4 and g.total() == block.sum()


@settings(max_examples=40, deadline=None)
@given(points, points)
def test_merge_is_the_grid_of_both(a, b):
    def grid(rows):
        g = TileGrid(0.4)
        arr = np.array(rows)
        g.add_points(arr[:, :2], arr[:, 2])
        return g

    both = grid(a + b)
    merged = grid(a).merge(grid(b))
    assert np.allclose(_dense(merged), _dense(both))
    assert merged.n_tiles == both.n_tiles


def test_decay_halves_per_half_life_and_merge_respects_it():
    h = 10 * 10**9
    g = TileGrid(1.0, half_life_ns=h)
    g.add_points(np.array([[0.5, 0.5]]), np.array([8.0]), t_ns=[0])
    g.decay_to(2 * h)
    assert g.values_at(np.array([[0, 0]]))[0] == pytest.approx(2.0)
    g.add_points(np.array([[0.5, 0.5]]), np.array([1.0]), t_ns=[2 * h])
    assert g.values_at(np.array([[0, 0]]))[0] == pytest.approx(3.0)
    other = TileGrid(1.0, half_life_ns=h)
    other.add_points(np.array([[0.5, 0.5]]), np.array([4.0]), t_ns=[h])
    assert g.merge(other).values_at(np.array([[0, 0]]))[0] == pytest.approx(3.0 + 2.0)
    g.decay_to(200 * h)  # long forgotten: the tile is pruned
    assert g.n_tiles == 0


def test_min_max_grids_keep_first_and_last_times():
    first, last = TileGrid(1.0, reduce="min"), TileGrid(1.0, reduce="max")
    t = np.array([1_700_000_000_123_456_789, 1_700_000_000_000_000_001, 1_700_000_005_000_000_000])
    xy = np.array([[0.5, 0.5]] * 3)
    for g in (first, last):
        g.add_points(xy, t)
    assert first.values_at(np.array([[0, 0]]))[0] == t.min()  # exact int64 ns
    assert last.values_at(np.array([[0, 0]]))[0] == t.max()
    with pytest.raises(ParameterError, match="only a sum grid can decay"):
        TileGrid(1.0, reduce="max", half_life_ns=10)


def test_save_load_round_trip_and_refusals(tmp_path):
    g = TileGrid(0.25, half_life_ns=5 * 10**9)
    g.add_points(np.array([[1.0, 2.0], [-3.0, 7.5]]), np.array([1.5, 2.5]), t_ns=[0, 10**9])
    g.save(tmp_path / "g.npz")
    back = TileGrid.load(tmp_path / "g.npz")
    assert np.array_equal(_dense(back), _dense(g)) and back.half_life_ns == g.half_life_ns
    (tmp_path / "bad.npz").write_bytes(b"not a grid")
    with pytest.raises(DensityError, match="not a harstream grid"):
        TileGrid.load(tmp_path / "bad.npz")
    with pytest.raises(DensityError, match="cannot merge"):
        g.merge(TileGrid(0.5))
