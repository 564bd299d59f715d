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


def test_decaying_grids_of_different_times_merge_at_the_later_one():
    h = 10**9
    a, b = TileGrid(1.0, half_life_ns=h), TileGrid(1.0, half_life_ns=h)
    a.add_points(np.array([[0.5, 0.5]]), np.array([4.0]), t_ns=[0])
    b.add_points(np.array([[0.5, 0.5], [9.5, 0.5]]), np.array([1.0, 2.0]), t_ns=[3 * h, 3 * h])
    for m in (a.merge(b), b.merge(a)):
        assert m.values_at(np.array([[0, 0], [9, 0]])).tolist() == [
            pytest.approx(0.5 + 1.0),
            pytest.approx(2.0),
        ]


def test_a_loaded_grid_saves_the_same_arrays_of_the_same_kinds(tmp_path):
    from harstream.density.state import load_state
    from harstream.presence.tiles import _FORMAT

    for g in (TileGrid(0.25), TileGrid(0.25, reduce="min")):
        g.add_points(np.array([[1.0, 2.0], [-3.0, 70.5]]), np.array([3, 9]))
        g.save(tmp_path / "a.npz")
        TileGrid.load(tmp_path / "a.npz").save(tmp_path / "b.npz")
        _, (ij_a, data_a) = load_state(tmp_path / "a.npz", _FORMAT, "grid", ("ij", "data"))
        _, (ij_b, data_b) = load_state(tmp_path / "b.npz", _FORMAT, "grid", ("ij", "data"))
        assert ij_b.dtype == ij_a.dtype == np.int64 and data_b.dtype == data_a.dtype
        assert np.array_equal(ij_a, ij_b) and np.array_equal(data_a, data_b)


def test_rasters_and_windows_at_tile_edges_equal_a_dense_array():
    """add_raster / window / values_at against one dense array: rasters and windows that end
    exactly on, one before and one after a tile edge, overlapping (they add up), 1 x 1."""
    rng = np.random.default_rng(8)
    g = TileGrid(0.5)
    lo, size = -3 * TILE, 6 * TILE
    dense = np.zeros((size, size))
    edges = [-TILE - 1, -TILE, -1, 0, 1, TILE - 1, TILE, TILE + 1, 2 * TILE - 1]
    shapes = [(1, 1), (TILE, 1), (1, TILE + 1), (TILE + 2, 3), (5, 2 * TILE), (33, 31)]
    for k in range(40):
        i0, j0 = (int(x) for x in rng.choice(edges, 2))
        w, h = shapes[k % len(shapes)]
        if k % 3 == 0:  # end on the edge instead
            i0 -= w
        v = rng.uniform(0.1, 2.0, (w, h))
        g.add_raster(i0, j0, v)
        dense[i0 - lo : i0 - lo + w, j0 - lo : j0 - lo + h] += v
    for i0, j0, w, h in [(lo, lo, size, size), (-TILE, 0, TILE, TILE), (-1, -1, 2, TILE + 2)]:
        got = g.window(i0, j0, w, h)
        assert got.dtype == np.float64
        assert np.allclose(got, dense[i0 - lo : i0 - lo + w, j0 - lo : j0 - lo + h])
    for i0 in edges:
        for j0 in edges:
            for w, h in ((1, 1), (TILE, 2), (2, TILE + 1)):
                want = dense[i0 - lo : i0 - lo + w, j0 - lo : j0 - lo + h]
                assert np.allclose(g.window(i0, j0, w, h), want), (i0, j0, w, h)
    ij = np.column_stack([rng.integers(lo, lo + size, 300), rng.integers(lo, lo + size, 300)])
    assert np.allclose(g.values_at(ij), dense[ij[:, 0] - lo, ij[:, 1] - lo])
    assert g.total() == pytest.approx(dense.sum())
    far = np.array([[10 * TILE, 10 * TILE]])
    assert g.values_at(far).tolist() == [0.0] and g.values_at(far).dtype == np.float64
    first = TileGrid(0.5, reduce="min")
    first.add_points(np.array([[0.2, 0.2]]), np.array([7]))
    assert first.values_at(far).dtype == np.int64 and first.window(0, 0, 2, 2).dtype == np.int64


def test_a_decaying_raster_and_total_as_of_the_latest_time():
    h = 10**9
    g = TileGrid(1.0, half_life_ns=h)
    g.add_raster(0, 0, np.full((2, 2), 4.0), t_ns=0)
    g.add_raster(0, 0, np.full((2, 2), 4.0), t_ns=2 * h)  # the first now weighs a quarter
    assert g.window(0, 0, 2, 2).tolist() == [[5.0, 5.0], [5.0, 5.0]]
    assert g.total() == pytest.approx(20.0)
    g.decay_to(3 * h)
    assert g.total() == pytest.approx(10.0) and g.t_last_ns == 3 * h
    g.decay_to(1 * h)  # an earlier time does not move the clock back
    assert g.t_last_ns == 3 * h
    fresh = TileGrid(1.0, half_life_ns=h)
    fresh.decay_to(5 * h)
    assert fresh.t_last_ns == 5 * h and fresh.total() == 0.0


def test_the_latest_time_never_moves_back_and_far_cells_are_refused():
    from harstream.presence.tiles import _MAX_TILE

    h = 10**9
    g = TileGrid(1.0, half_life_ns=h)
    g.add_points(np.array([[0.5, 0.5]]), np.array([1.0]), t_ns=[3 * h])
    g.add_points(np.array([[0.5, 0.5]]), np.array([1.0]), t_ns=[1 * h])  # late-arriving
    assert g.t_last_ns == 3 * h
    assert g.values_at(np.array([[0, 0]]))[0] == pytest.approx(1.25)
    limit = _MAX_TILE * TILE  # cells of index up to limit - 1 are fine
    assert g.cell_of(np.array([[limit - 1.0, 0.5]])).tolist() == [[limit - 1, 0]]
    with pytest.raises(ParameterError):
        g.cell_of(np.array([[float(limit), 0.5]]))


def test_tiles_are_held_only_where_something_was_added():
    g = TileGrid(0.5)
    g.add_raster(TILE - 3, -1, np.ones((3, 1)))  # tile (0, -1) only
    g.add_raster(-TILE, 2 * TILE - 1, np.ones((TILE, 1)))  # tile (-1, 1) only
    assert sorted(g.tile_keys()) == [(-1, 1), (0, -1)] and g.n_tiles == 2


@pytest.mark.parametrize(
    ("kwargs", "why"),
    [
        ({"cell": 0.0}, r"^cell must be a finite number > 0, got 0.0$"),
        ({"cell": float("inf")}, r"^cell must be a finite number > 0, got inf$"),
        ({"cell": "0.5"}, r"^cell must be a finite number > 0, got '0.5'$"),
        ({"cell": -1.0}, r"^cell must be a finite number > 0, got -1.0$"),
        ({"cell": 1.0, "half_life_ns": 0}, r"^half_life_ns must be > 0, got 0$"),
        ({"cell": 1.0, "half_life_ns": 5, "reduce": "min"}, r"^only a sum grid can decay$"),
    ],
)
def test_grid_settings_are_checked(kwargs, why):
    with pytest.raises(ParameterError, match=why):
        TileGrid(**kwargs)


def test_a_fresh_grid_is_empty_and_of_its_kind():
    h = TileGrid(1.0, half_life_ns=1)  # one nanosecond is a half-life
    assert h.n_tiles == 0 and h.total() == 0.0
    for reduce, dtype in (("sum", np.float64), ("min", np.int64), ("max", np.int64)):
        g = TileGrid(1.0, reduce=reduce)
        assert g.window(0, 0, 1, 1).dtype == dtype and g.n_tiles == 0
        assert list(g.tile_keys()) == []


def test_a_cell_too_far_away_says_so():
    from harstream.presence.tiles import _MAX_TILE

    with pytest.raises(
        ParameterError, match=r"^positions are too far from the origin for this grid$"
    ):
        TileGrid(1.0).cell_of(np.array([[float(_MAX_TILE * TILE) + 5.0, 0.0]]))


def test_a_grid_that_does_not_forget_keeps_its_latest_time_too():
    g = TileGrid(1.0)
    g.add_points(np.array([[0.5, 0.5]]), np.array([1.0]), t_ns=[3 * 10**9])
    g.add_points(np.array([[0.5, 0.5]]), np.array([1.0]), t_ns=[1 * 10**9])
    assert g.t_last_ns == 3 * 10**9
