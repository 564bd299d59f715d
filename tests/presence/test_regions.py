"""The rate field, the cells that pass, and outlines (contours of cells, not hulls of points)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from harstream.geometry.polygon import area, contains
from harstream.presence.regions import components, outline, regions, smooth
from harstream.presence.tiles import TileGrid

CELL = 0.2


def _grids(
    observed: dict[tuple[float, float, float, float], float],
    dwell: list[tuple[float, float, float]],
):
    cov, dw = TileGrid(CELL), TileGrid(CELL)
    for (x0, y0, x1, y1), seconds in observed.items():
        i0, j0 = round(x0 / CELL), round(y0 / CELL)
        i1, j1 = round(x1 / CELL), round(y1 / CELL)
        cov.add_raster(i0, j0, np.full((i1 - i0, j1 - j0), seconds))
    for x, y, s in dwell:
        dw.add_points(np.array([[x, y]]), np.array([s]))
    return cov, dw


def _at(f, x, y):
    ij = np.floor(np.array([x, y]) / CELL).astype(int)
    return int(np.flatnonzero((f.ij == ij).all(axis=1))[0])


def test_contour_of_a_known_blob():
    """A 10 x 6-cell rectangle, and an L whose notch the outline leaves out (a hull would not)."""
    rect = np.array([(i, j) for i in range(10) for j in range(6)])
    poly = outline(rect, CELL)
    assert area(poly) > 0  # counter-clockwise
    assert area(poly) == pytest.approx(10 * 6 * CELL**2) and len(poly) == 4
    assert contains(poly, (rect + 0.5) * CELL).all()
    ell = np.array([(i, j) for i in range(10) for j in range(10) if i < 4 or j < 4])
    poly = outline(ell, CELL)
    assert area(poly) == pytest.approx(len(ell) * CELL**2) and len(poly) == 6
    assert contains(poly, np.array([[0.4, 1.6]]))[0]  # inside the L's arm
    assert not contains(poly, np.array([[7.0 * CELL, 7.0 * CELL]]))[0]  # in the notch
    pinch = outline(np.array([[0, 0], [1, 1]]), CELL)  # two cells touching at a corner
    assert area(pinch) == pytest.approx(2 * CELL**2) and len(pinch) == 8
    ring = np.array([(i, j) for i in range(5) for j in range(5) if not (i == 2 and j == 2)])
    assert area(outline(ring, CELL)) == pytest.approx(25 * CELL**2)  # the hole is ignored


def test_components_are_eight_connected():
    cells = np.array([[0, 0], [1, 1], [5, 5], [5, 6], [9, 9]])
    labels = components(cells)
    assert labels[0] == labels[1] and labels[2] == labels[3]
    assert len({labels[0], labels[2], labels[4]}) == 3


def test_rate_is_dwell_per_observed_second_near_walls_too():
    """Someone at (5, 5) for 60 of the 100 s the area was watched: rate 0.6 there, falling
    with the kernel; beside a wall (nothing observed beyond x = 5) the rate is not inflated."""
    cov, dw = _grids({(0, 0, 10, 10): 100.0}, [(5.1, 5.1, 60.0)])
    f = smooth(cov, dw, 0.5, tau_s=10, credible=0.95)
    k = _at(f, 5.1, 5.1)
    assert f.observed[k] == pytest.approx(100.0)
    assert f.rate[k] == pytest.approx(0.6, rel=0.05)
    assert f.rate[_at(f, 6.1, 5.1)] == pytest.approx(0.6 * math.exp(-2.0), rel=0.1)
    cov, dw = _grids({(0, 0, 5, 10): 100.0}, [(4.9, 5.1, 60.0)])
    f = smooth(cov, dw, 0.5, tau_s=10, credible=0.95)
    assert f.rate[_at(f, 4.9, 5.1)] == pytest.approx(0.6, rel=0.1)
    assert f.observed[_at(f, 4.9, 5.1)] == pytest.approx(100.0)


def test_a_region_needs_evidence_and_its_outline_is_relative_to_itself():
    cov, dw = _grids(
        {(0, 0, 10, 10): 600.0, (10, 0, 20, 10): 60.0, (20, 0, 30, 10): 5.0},
        [(3.0, 5.0, 540.0), (7.0, 5.0, 18.0), (13.0, 5.0, 20.0), (25.0, 5.0, 5.0)],
    )
    f = smooth(cov, dw, 0.5, tau_s=10, credible=0.95)
    regs = regions(f, rate_min=0.08, min_observed_s=10, outline=0.25)
    centres = [f.centres(r).mean(axis=0) for r in regs]
    # busy desk (0.9 over 10 min) and a quiet one (0.33 over 1 min) both found, the same size;
    # 3 % of 10 min (a chat) is not a HAR, nor is a 5 s glimpse of someone
    assert [tuple(np.round(c)) for c in centres] == [(3.0, 5.0), (13.0, 5.0)]
    sizes = [len(r) for r in regs]
    assert max(sizes) / min(sizes) < 1.3
    assert 1.3 < sizes[0] * CELL**2 < 4.0


def test_a_quiet_place_beside_a_busy_one_keeps_its_own_outline():
    """2.6 m apart, one used 90 % and one 25 % of the 20 minutes watched: the quiet one's
    outline is cut at its own peak (a watershed shares the cells between them)."""
    cov, dw = _grids({(0, 0, 12, 10): 1200.0}, [(4.0, 5.0, 1080.0), (6.6, 5.0, 300.0)])
    f = smooth(cov, dw, 0.5, tau_s=10, credible=0.95)
    regs = regions(f, rate_min=0.08, min_observed_s=10, outline=0.25)
    assert len(regs) == 2
    sizes = sorted(len(r) for r in regs)
    assert sizes[1] / sizes[0] < 1.3
    assert not set(regs[0].tolist()) & set(regs[1].tolist())


def _field(cells: list[tuple[int, int]], rates: list[float]):
    from harstream.presence.regions import Field

    n = len(cells)
    r = np.asarray(rates, np.float64)
    return Field(0.2, np.asarray(cells, np.int64), np.ones(n), r, r, r)


def test_the_watershed_floods_from_each_peak_highest_rate_first():
    """Two peaks on a ridge of cells: each cell goes to the peak whose flood reaches it first,
    highest rate first, through the 8-neighbourhood (diagonals too); place 0 is a place."""
    from harstream.presence.regions import _watershed

    # a row 0..6 with peaks at 1 and 5; cell 3 is reached from peak 5's side first (rate 4
    # beside it, against 2 on peak 1's side), and cell (7, 1) only diagonally
    cells = [(0, 0), (1, 0), (2, 0), (3, 0), (4, 0), (5, 0), (6, 0), (7, 1)]
    rates = [1.0, 9.0, 2.0, 3.0, 4.0, 8.0, 5.0, 0.5]
    f = _field(cells, rates)
    comp = np.arange(len(cells))
    seed = np.isin(comp, [1, 5])
    owner = _watershed(f, comp, seed, np.array([0, 1]))
    assert owner.tolist() == [0, 0, 0, 1, 1, 1, 1, 1]
    # cell 2 is reached by both floods before it is taken (both push it at its own rate): it
    # goes to the lower place number, here peak 5's
    assert _watershed(f, comp, seed, np.array([1, 0])).tolist() == [1, 1, 0, 0, 0, 0, 0, 0]
    # a cell no flood reaches stays -1 (-1 is "nobody", whatever the place numbers)
    g = _field([*cells, (20, 20)], [*rates, 7.0])
    assert _watershed(g, np.arange(9), np.isin(np.arange(9), [1, 5]), np.array([0, 1]))[-1] == -1


def test_the_watershed_reaches_neighbours_in_every_direction():
    """A line of five cells in four orientations: the peak at the far end (place 0) must push
    cell 3 too, so that the tie there goes to it — whichever way the line runs."""
    from harstream.presence.regions import _watershed

    rates = [9.0, 6.0, 3.0, 1.0, 8.0]
    for cells in (
        [(0, 0), (0, 1), (0, 2), (0, 3), (0, 4)],
        [(0, 4), (0, 3), (0, 2), (0, 1), (0, 0)],
        [(0, 0), (1, 0), (2, 0), (3, 0), (4, 0)],
        [(4, 0), (3, 0), (2, 0), (1, 0), (0, 0)],
        [(0, 0), (1, 1), (2, 2), (3, 3), (4, 4)],
        [(4, 4), (3, 3), (2, 2), (1, 1), (0, 0)],
        [(0, 4), (1, 3), (2, 2), (3, 1), (4, 0)],
        [(4, 0), (3, 1), (2, 2), (1, 3), (0, 4)],
    ):
        owner = _watershed(
            _field(cells, rates), np.arange(5), np.isin(np.arange(5), [0, 4]), np.array([1, 0])
        )
        assert owner.tolist() == [1, 1, 1, 0, 0], cells


def test_the_rate_field_is_the_dense_smoothing_across_tiles():
    """smooth() against a dense reference (one array, no tiles): observed = smoothed coverage
    over smoothed support, dwell = smoothed dwell x the kernel's lattice sum, the cells with
    support >= MIN_SUPPORT; the data crosses a tile boundary (cells 25..44, tiles of 32)."""
    import math

    from scipy.ndimage import gaussian_filter

    from harstream.presence.regions import MIN_SUPPORT, smooth
    from harstream.presence.tiles import TileGrid

    c, sigma = 0.2, 0.5
    cov, dwell = TileGrid(c), TileGrid(c)
    cov.add_raster(25, 3, np.full((20, 10), 10.0))
    cov.add_raster(30, 20, np.full((3, 3), 4.0))  # a second patch, separate
    cov.add_raster(-12, 28, np.full((6, 9), 0.5))  # below 1 s, across tiles in j, i < 0
    dwell.add_points(np.array([[6.3, 1.0], [6.5, 1.1], [8.7, 2.5]]), np.array([3.0, 4.0, 1.0]))
    dwell.add_points(np.array([[-1.9, 6.4]]), np.array([0.2]))
    f = smooth(cov, dwell, sigma, tau_s=7.0, credible=0.9)
    s = sigma / c
    i0, j0, w, h = -40, -20, 120, 90
    dc, dd = cov.window(i0, j0, w, h), dwell.window(i0, j0, w, h)
    k_cov = gaussian_filter(dc, s, mode="constant", truncate=3.0)
    k_seen = gaussian_filter((dc > 0).astype(float), s, mode="constant", truncate=3.0)
    k_dw = gaussian_filter(dd, s, mode="constant", truncate=3.0) * 2 * math.pi * s * s
    ok = k_seen >= MIN_SUPPORT
    want = {(int(a) + i0, int(b) + j0) for a, b in zip(*np.nonzero(ok), strict=True)}
    assert {tuple(x) for x in f.ij.tolist()} == want
    a, b = f.ij[:, 0] - i0, f.ij[:, 1] - j0
    assert np.allclose(f.observed, k_cov[a, b] / k_seen[a, b], rtol=1e-9)
    assert np.allclose(f.dwell, np.maximum(k_dw[a, b], 0), rtol=1e-9, atol=1e-12)
    assert np.allclose(f.rate, f.dwell / f.observed)
    assert (f.observed < 0.6).any() and (f.ij[:, 1] >= 32).any() and (f.ij[:, 0] < 0).any()
    from harstream.presence.rate import lower_bound

    assert np.array_equal(f.low, lower_bound(f.dwell, f.observed, tau_s=7.0, credible=0.9))
    assert f.centres().shape == f.ij.shape
    assert np.allclose(f.centres(), (f.ij + 0.5) * c) and np.allclose(
        f.centres(np.array([0])), (f.ij[:1] + 0.5) * c
    )


def test_regions_come_in_order_of_their_first_cell_and_keep_their_outline():
    from harstream.presence.regions import Field, regions

    # two separate places on a row, listed east first; the outline keeps rate >= 0.5 x peak
    ij = np.array([(10, 0), (11, 0), (12, 0), (13, 0), (0, 0), (1, 0), (2, 0)])
    rate = np.array([0.5, 1.0, 0.5, 0.49, 0.4, 0.8, 0.4])
    f = Field(0.2, ij, np.full(7, 60.0), rate, rate, rate)
    got = regions(f, rate_min=0.2, min_observed_s=10.0, outline=0.5)
    assert [f.ij[idx].tolist() for idx in got] == [
        [[0, 0], [1, 0], [2, 0]],
        [[10, 0], [11, 0], [12, 0]],
    ]
    one = Field(0.2, ij[:3], np.full(3, 60.0), rate[:3], rate[:3], rate[:3])
    (only,) = regions(one, rate_min=0.2, min_observed_s=10.0, outline=0.5)
    assert only.tolist() == [0, 1, 2]  # a single place: the whole component is its own


def test_regions_are_ordered_by_their_first_cell_not_any_other():
    """Region A: (0, 3), down column 3 and along row 6 to (6, 30); region B: (0, 20), (0, 21).
    A's first cell comes first, though its second-listed cell is further on than B's."""
    from harstream.presence.regions import Field, regions

    a = [(0, 3), (6, 30)] + [(i, 3) for i in range(1, 7)] + [(6, j) for j in range(4, 30)]
    cells = [a[0], a[1], (0, 20), (0, 21), *a[2:]]
    ij = np.array(cells, np.int64)
    n = len(ij)
    f = Field(0.2, ij, np.full(n, 60.0), np.ones(n), np.ones(n), np.ones(n))
    got = regions(f, rate_min=0.2, min_observed_s=10.0, outline=0.5)
    assert [sorted(map(tuple, f.ij[idx].tolist())) for idx in got] == [
        sorted(a),
        [(0, 20), (0, 21)],
    ]


def _blob(rng, n: int) -> set[tuple[int, int]]:
    """A random 8-connected set of cells grown from one cell (touching corners included)."""
    cells = {(0, 0)}
    while len(cells) < n:
        i, j = list(cells)[rng.integers(len(cells))]
        di, dj = rng.integers(-1, 2, 2)
        cells.add((int(i + di), int(j + dj)))
    return cells


def _outside(cells: set[tuple[int, int]]) -> set[tuple[int, int]]:
    """Background cells 4-connected to the border of the bounding box (not holes)."""
    i0, j0 = min(i for i, _ in cells) - 1, min(j for _, j in cells) - 1
    i1, j1 = max(i for i, _ in cells) + 1, max(j for _, j in cells) + 1
    todo, seen = [(i0, j0)], {(i0, j0)}
    while todo:
        i, j = todo.pop()
        for n in ((i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)):
            if n not in seen and n not in cells and i0 <= n[0] <= i1 and j0 <= n[1] <= j1:
                seen.add(n)
                todo.append(n)
    return seen


def test_outlines_of_random_blobs_hold_their_cells_and_nothing_outside():
    """Random 8-connected blobs: the outline is counter-clockwise, its corners on the grid with
    no vertex inside a straight run, its area the cells' and their holes', every cell centre
    inside and every outside cell's centre outside."""
    from scipy.ndimage import label

    rng = np.random.default_rng(11)
    for k in range(60):
        cells = _blob(rng, int(rng.integers(1, 40)))
        ij = np.array(sorted(cells))
        poly = outline(ij, CELL)
        out = _outside(cells)
        i0, j0 = ij.min(axis=0) - 1
        i1, j1 = ij.max(axis=0) + 1
        box = {(i, j) for i in range(i0, i1 + 1) for j in range(j0, j1 + 1)}
        holes = box - cells - out
        assert area(poly) == pytest.approx((len(cells) + len(holes)) * CELL**2), k
        assert contains(poly, (ij + 0.5) * CELL).all(), k
        outside = np.array(sorted(out))
        assert not contains(poly, (outside + 0.5) * CELL).any(), k
        corners = poly / CELL
        assert np.allclose(corners, np.round(corners))
        a, b, c = np.roll(corners, 1, axis=0), corners, np.roll(corners, -1, axis=0)
        cross = (b - a)[:, 0] * (c - b)[:, 1] - (b - a)[:, 1] * (c - b)[:, 0]
        assert (cross != 0).all(), k  # a corner at every vertex
        grid = np.zeros((i1 - i0 + 1, j1 - j0 + 1), int)
        grid[ij[:, 0] - i0, ij[:, 1] - j0] = 1
        assert label(grid, structure=np.ones((3, 3)))[1] == 1  # one 8-connected set


def test_components_are_the_eight_connected_labels_of_random_cells():
    from scipy.ndimage import label

    rng = np.random.default_rng(4)
    for _ in range(20):
        ij = np.unique(rng.integers(-15, 15, (120, 2)), axis=0)
        got = components(ij)
        grid = np.zeros((30, 30), int)
        grid[ij[:, 0] + 15, ij[:, 1] + 15] = 1
        lab, n = label(grid, structure=np.ones((3, 3)))
        want = lab[ij[:, 0] + 15, ij[:, 1] + 15]
        assert len(set(got.tolist())) == n
        pairs = {(int(a), int(b)) for a, b in zip(got, want, strict=True)}
        assert len(pairs) == n  # the same partition
        assert got.dtype == np.int64


def test_region_thresholds_at_their_exact_values():
    """A seed needs a lower bound above rate_min (equal is not enough) and at least
    min_observed_s observed (equal is enough); cells join an outline at exactly
    outline x rate_min, and at exactly outline x their place's peak."""
    from harstream.presence.regions import Field

    ij = np.array([(0, 0), (1, 0), (2, 0), (3, 0), (10, 0), (11, 0)])
    observed = np.array([10.0, 10.0, 10.0, 10.0, 9.999, 10.0])
    rate = np.array([0.1, 0.4, 0.2, 0.1, 0.9, 0.9])
    low = np.array([0.0, 0.3, 0.0, 0.0, 0.9, 0.2])  # (11, 0): low exactly rate_min
    f = Field(CELL, ij, observed, rate, rate, low)
    got = regions(f, rate_min=0.2, min_observed_s=10.0, outline=0.5)
    assert [f.ij[idx].tolist() for idx in got] == [[[1, 0], [2, 0]]]  # 0.2 = 0.5 x 0.4: in
    wide = regions(f, rate_min=0.2, min_observed_s=10.0, outline=0.25)  # 0.1 = 0.25 x 0.4
    assert [f.ij[idx].tolist() for idx in wide] == [[[0, 0], [1, 0], [2, 0], [3, 0]]]


def test_nothing_observed_is_an_empty_field_of_the_grids_cell():
    f = smooth(TileGrid(CELL), TileGrid(CELL), 0.5, tau_s=10.0, credible=0.95)
    assert f.cell == CELL and f.ij.shape == (0, 2) and f.ij.dtype == np.int64
    for a in (f.observed, f.dwell, f.rate, f.low):
        assert a.shape == (0,) and a.dtype == np.float64
    assert regions(f, rate_min=0.2, min_observed_s=10.0, outline=0.5) == []


def test_smoothing_the_block_of_tiles_is_smoothing_each_tile_to_the_bit(monkeypatch):
    """smooth() filters the block round all tiles at once when it is compact: every cell's
    values and their order are those of filtering tile by tile (the kernel never reaches past
    a tile's halo); tiles far apart are filtered one by one."""
    import harstream.presence.regions as reg
    from harstream.presence.tiles import TILE

    rng = np.random.default_rng(5)
    cov, dwell = TileGrid(0.2), TileGrid(0.2)
    for _ in range(40):
        i, j = rng.integers(-50, 90, 2)
        cov.add_raster(int(i), int(j), rng.uniform(0, 30, (int(rng.integers(1, 40)), 25)))
    dwell.add_points(rng.uniform(-10, 18, (300, 2)), rng.uniform(0, 5, 300))
    assert len(reg._blocks(cov.tile_keys(), 8)) == 1  # compact: one block
    got = reg.smooth(cov, dwell, 0.5, tau_s=10.0, credible=0.95)

    def per_tile(keys: list[tuple[int, int]], halo: int) -> list[tuple[int, int, int, int, list]]:
        size = TILE + 2 * halo
        return [(i * TILE - halo, j * TILE - halo, size, size, [(i, j)]) for i, j in keys]

    monkeypatch.setattr(reg, "_blocks", per_tile)
    want = reg.smooth(cov, dwell, 0.5, tau_s=10.0, credible=0.95)
    assert len(got.ij) > 5000
    for name in ("ij", "observed", "dwell", "rate", "low"):
        assert np.array_equal(getattr(got, name), getattr(want, name)), name
    monkeypatch.undo()
    far = [(0, 0), (0, 1), (500, 3)]  # a second building far away: no block across the gap
    assert [b[4] for b in reg._blocks(far, 8)] == [[k] for k in far]


def test_components_on_a_raster_number_them_as_the_graph_does():
    """Cells close together are labelled on a raster, cells far apart as a graph: the same
    labels (components numbered by their first cell), shuffled sets with cells at i < 0."""
    from harstream.presence.regions import _graph_components

    rng = np.random.default_rng(8)
    for _ in range(100):
        w = int(rng.integers(2, 50))
        ij = np.unique(rng.integers(-w, w, (int(rng.integers(1, 300)), 2)), axis=0)
        rng.shuffle(ij)
        assert np.array_equal(components(ij), _graph_components(ij))
    far = np.array([[0, 0], [1, 1], [5000, 5000], [5001, 5000], [3, 3]])
    assert components(far).tolist() == [0, 0, 1, 1, 2]


def test_a_cell_where_people_mostly_walk_does_not_pass():
    """The dwell share decides with the bound: 0.7 passes, just under it does not, and a field
    that knows no transit passes on its bound alone."""
    from harstream.presence.regions import DWELL_SHARE, Field, passes

    ij = np.array([[0, 0], [0, 1], [0, 2]], np.int64)
    one = np.ones(3)
    share = np.array([DWELL_SHARE, DWELL_SHARE - 1e-9, 1.0])
    f = Field(0.2, ij, np.full(3, 60.0), one, one, one, share)
    assert passes(f, 0.05, 10.0).tolist() == [True, False, True]
    assert passes(Field(0.2, ij, np.full(3, 60.0), one, one, one), 0.05, 10.0).all()


def test_a_region_where_people_mostly_walk_is_dropped_though_its_peak_passes():
    """A row of five cells whose middle one passes (share 0.9: a corridor spot where someone
    stopped) while the rest, at the same rate, were mostly walked through (share 0.2): over the
    region dwell is 0.24 of the person-seconds, under REGION_SHARE, so no region; with the
    neighbours at 0.6 it is 0.64, and the region stays (issue 27's heavy-traffic
    corridors: every transit HAR of the dev seeds went, no place was lost)."""
    from harstream.presence.regions import REGION_SHARE, Field, regions

    ij = np.array([[0, k] for k in range(5)], np.int64)
    one = np.ones(5)
    low = np.array([0.0, 0.0, 0.1, 0.0, 0.0])
    for side, kept in ((0.2, False), (0.6, True)):
        share = np.array([side, side, 0.9, side, side])
        got = regions(
            Field(0.2, ij, np.full(5, 60.0), one, one, low, share),
            rate_min=0.05,
            min_observed_s=10.0,
            outline=0.25,
        )
        total = 5.0 / (4 / side + 1 / 0.9)
        assert (total >= REGION_SHARE) == kept
        assert [r.tolist() for r in got] == ([[0, 1, 2, 3, 4]] if kept else [])
