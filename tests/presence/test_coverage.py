"""Coverage: what one scan, camera frame or robot pose observed, against hand-built cases."""

from __future__ import annotations

import math

import numpy as np
import pytest

from harstream.geometry.occupancy import OccupancyMap
from harstream.presence.coverage import (
    DISC_RAYS,
    Coverage,
    beam_reach,
    column_depths,
    disc_reach,
    fan,
    footprints,
)
from harstream.presence.tiles import TileGrid


def _seen(cov: Coverage, *points: tuple[float, float]) -> list[float]:
    return cov.grid.values_at(cov.grid.cell_of(np.array(points))).tolist()


def test_a_scan_observes_up_to_its_hits_not_behind_them():
    """A laser at the origin looks along +x (beams -45..45 degrees). A wall stands at x = 4; a
    box at x = 1, 0.6 m wide, hides the wedge |y| < 0.3 x behind it."""
    angles = np.radians(np.linspace(-45, 45, 361))
    ranges = 4.0 / np.cos(angles)  # the wall
    box = np.abs(np.tan(angles)) * 1.0 < 0.3
    ranges[box] = 1.0 / np.cos(angles[box])
    no_return = np.zeros(len(angles), bool)
    reach = beam_reach(ranges, no_return, view_range=5.0)
    assert np.allclose(reach, np.minimum(ranges, 5.0))
    cov = Coverage(TileGrid(0.1))
    cov.add(
        [fan(np.zeros(2), reach[:, None] * np.column_stack([np.cos(angles), np.sin(angles)]))],
        np.array([0.1]),
        np.array([0]),
    )
    assert _seen(cov, (0.5, 0.0), (3.5, 1.5), (3.5, -1.5)) == [0.1, 0.1, 0.1]  # free space
    assert _seen(cov, (2.0, 0.0), (3.0, 0.05)) == [0.0, 0.0]  # behind the box
    assert _seen(cov, (4.5, 0.0), (2.0, 3.0)) == [0.0, 0.0]  # behind the wall, outside the fan


def test_beams_without_return_see_view_range_and_invalid_ones_nothing():
    r = np.array([2.0, np.nan, np.inf, 30.0, 0.0])
    no_return = np.array([False, False, True, True, False])
    assert beam_reach(r, no_return, 5.0).tolist() == [2.0, 0.0, 5.0, 5.0, 0.0]


def test_seconds_add_up_and_a_full_circle_has_no_apex():
    cov = Coverage(TileGrid(0.2))
    ang = np.linspace(0, 2 * math.pi, 100, endpoint=False)
    ring = np.column_stack([np.cos(ang), np.sin(ang)]) * 2.0
    cov.add([fan(np.zeros(2), ring, full_circle=True)] * 3, np.array([0.1, 0.2, 0.3]), np.arange(3))
    assert np.allclose(_seen(cov, (0.05, 0.05), (-1.5, 0.1), (0.1, -1.5)), 0.6)
    assert _seen(cov, (2.5, 0.0)) == [0.0]


def test_disc_stops_at_walls_of_the_map():
    data = np.zeros((100, 100), np.int8)  # 5 x 5 m at 5 cm
    data[:, 60] = 100  # a wall at x = 3.0 .. 3.05
    occ = OccupancyMap(data, 0.05)
    reach = disc_reach(np.array([1.0, 2.5]), 4.0, occ)
    assert len(reach) == DISC_RAYS
    assert abs(reach[0] - 2.0) < 0.1  # east: the wall
    assert reach[DISC_RAYS // 2] == 4.0  # west: all of view_range
    cov = Coverage(TileGrid(0.1))
    cov.add([cov.disc(np.array([1.0, 2.5]), 4.0, occ)], np.array([1.0]), np.array([0]))
    assert _seen(cov, (2.5, 2.5), (3.5, 2.5)) == [1.0, 0.0]


def test_a_view_with_footprints_is_their_union_counted_once():
    cov = Coverage(TileGrid(0.1))
    disc = cov.disc(np.array([0.0, 0.0]), 2.0, None)
    seen = np.array([[1.0, 0.0], [4.0, 0.0]])  # one inside the disc, one beyond it
    cov.add([[disc, *footprints(seen)]], np.array([0.5]), np.array([0]))
    assert _seen(cov, (1.0, 0.0), (4.0, 0.0), (3.0, 0.0)) == [0.5, 0.5, 0.0]


def test_camera_columns_see_the_depth_at_their_own_height():
    depth = np.zeros((240, 320), np.float32)
    depth[100:140, :160] = 2.0  # something at 2 m in front of the left half, at camera height
    depth[100:140, 160:] = 7.0
    depth[200:, :] = 1.0  # the floor near the bottom rows is not what hides a person
    d = column_depths(depth, cy=119.5, view_range=5.0)
    assert d[:160].tolist() == [2.0] * 160 and d[160:].tolist() == [5.0] * 160
    assert column_depths(np.zeros((240, 320), np.float32), 119.5, 5.0).max() == 0.0


def test_beam_reach_fan_and_column_depths_exactly():
    from harstream.presence.coverage import beam_reach, column_depths, fan

    reach = beam_reach([1, 7, float("nan"), 2], np.array([False, False, False, True]), 5.0)
    assert reach.tolist() == [1.0, 5.0, 0.0, 5.0] and reach.dtype == np.float64  # ints in
    far = np.array([[1.0, 0.0], [0.0, 1.0]])
    assert fan(np.array([0.5, 0.5]), far).tolist() == [[0.5, 0.5], [1.0, 0.0], [0.0, 1.0]]
    assert fan(np.array([0.5, 0.5]), far, full_circle=True).tolist() == far.tolist()
    assert fan(np.array([0, 0]), np.array([[1, 0]])).dtype == np.float64
    # a 20-row image, principal point at row 10: the band is rows 8..12 (0.1 x 20 = 2 rows)
    depth = np.zeros((20, 4), np.float32)
    depth[7, 0] = 9.0  # outside the band
    depth[8, 0] = 3.0
    depth[12, 1] = 4.0
    depth[13, 1] = 9.0  # outside
    depth[10, 2] = np.inf  # invalid, like NaN and 0
    depth[9, 3] = 7.0  # beyond the view range: cut
    depth[0, 3] = 0.5  # half a metre is a depth too
    got = column_depths(depth, 10.0, 6.0)
    assert got.tolist() == [3.0, 4.0, 0.0, 6.0] and got.dtype == np.float64
    assert column_depths(depth, 10.0, 6.0, band=0.2)[:2].tolist() == [6.0, 6.0]  # rows 6..14
    assert column_depths(depth, 0.4, 6.0).tolist() == [0.0, 0.0, 0.0, 0.5]  # rows 0..2
    assert column_depths(depth, 30.0, 6.0).tolist() == [0.0, 0.0, 0.0, 0.0]  # no row at all
    wide = np.zeros((10, 30))
    wide[4, 29] = 2.0
    assert column_depths(wide, 4.0, 6.0).shape == (30,)
    assert column_depths(wide, 40.0, 6.0).shape == (30,)


def test_footprints_discs_and_sectors_exactly():
    """footprints, disc_reach and sector_polygon vertex by vertex (mutation survivors)."""
    from harstream.geometry.occupancy import OccupancyMap
    from harstream.presence.coverage import (
        _DIRECTIONS,
        DISC_RAYS,
        FOOTPRINT,
        disc_reach,
        footprints,
        sector_polygon,
    )

    (sq,) = footprints([[1, 2]])  # ints in: float squares out
    f = FOOTPRINT
    assert sq.tolist() == [[1 - f, 2 - f], [1 + f, 2 - f], [1 + f, 2 + f], [1 - f, 2 + f]]
    assert sq.dtype == np.float64 and len(footprints(np.zeros((3, 2)))) == 3
    # a wall (value 65 = the threshold: occupied) 2 m east of the centre, at 0.1 m cells
    data = np.zeros((100, 100), np.int8)
    data[:, 70] = 65
    grid = OccupancyMap(data, 0.1)
    reach = disc_reach(np.array([5.0, 5.0]), 4.0, grid)
    assert reach[0] == pytest.approx(2.0)  # ray 0 (east) stops at the wall's first sample
    assert reach[DISC_RAYS // 2] == pytest.approx(4.0)  # west: the whole view range
    assert reach[DISC_RAYS // 4] == pytest.approx(4.0)  # north
    assert reach.max() == pytest.approx(4.0)  # the last sample is the view range itself
    data[:, 70] = 64  # below the threshold: free
    assert disc_reach(np.array([5.0, 5.0]), 4.0, OccupancyMap(data, 0.1))[0] == pytest.approx(4.0)
    assert (disc_reach(np.array([5.0, 5.0]), 3.05, None) == 3.05).all()
    # the rays 10..19 and 170..179 + 0..4 in view: two runs, each opened by the centre
    rays = np.zeros(DISC_RAYS, bool)
    rays[10:20] = True
    rays[170:] = True
    rays[:5] = True
    centre = np.array([1.0, 2.0])
    ones = np.ones(DISC_RAYS)
    poly = sector_polygon(centre, ones, rays)
    far = centre + _DIRECTIONS
    want = [centre, *far[10:20], centre, *far[170:], *far[:5]]
    assert np.allclose(poly, want)
    assert np.allclose(sector_polygon(centre, ones, np.ones(DISC_RAYS, bool)), far)
    single = np.zeros(DISC_RAYS, bool)
    single[90] = True
    assert np.allclose(
        sector_polygon(centre, 2 * ones, single), [centre, centre + 2 * _DIRECTIONS[90]]
    )


def test_coverage_fills_the_cells_whose_centres_a_view_covers():
    """Coverage.add against point-in-polygon on the cell centres: a rectangle's cells, a union
    counted once, views far apart drawn one by one, zero seconds adding nothing, the time."""
    from harstream.presence.coverage import Coverage
    from harstream.presence.tiles import TileGrid

    cov = Coverage(TileGrid(0.2))
    box = np.array([[1.05, 1.05], [1.95, 1.05], [1.95, 1.55], [1.05, 1.55]])  # centres 1.1..1.9
    overlap = box + np.array([0.4, 0.0])
    far = box + np.array([40.0, 40.0])
    cov.add([[box, overlap], far, box], np.array([2.0, 3.0, 0.0]), np.array([5, 9, 7]))
    g = cov.grid
    ij = np.array([(i, j) for i in range(0, 15) for j in range(0, 12)])
    got = g.values_at(ij).reshape(15, 12)
    centres = (ij + 0.5) * 0.2

    def inside(poly, p):
        (x0, y0), (x1, y1) = poly.min(axis=0), poly.max(axis=0)
        return (x0 < p[:, 0]) & (p[:, 0] < x1) & (y0 < p[:, 1]) & (p[:, 1] < y1)

    want = 2.0 * (inside(box, centres) | inside(overlap, centres))
    assert got.ravel().tolist() == want.tolist()
    assert g.values_at(g.cell_of(far.mean(axis=0, keepdims=True))).tolist() == [3.0]
    assert g.total() == pytest.approx(want.sum() + 3.0 * 15)  # the far box: 5 x 3 cells
    assert g.t_last_ns == 9
    d1 = cov.disc(np.array([3.01, 3.02]), 1.0, None)
    d2 = cov.disc(
        np.array([3.19, 3.18]), 1.0, None
    )  # the same cell: the same disc, from its centre
    assert np.allclose(d1, d2) and np.allclose(d1.mean(axis=0), [3.1, 3.1], atol=1e-9)
    half = np.zeros(180, bool)
    half[:90] = True
    d3 = cov.disc(np.array([3.01, 3.02]), 1.0, None, half)
    assert len(d3) == 91 and np.allclose(d3[0], [3.1, 3.1])


def test_a_new_map_is_ray_cast_afresh_at_a_cell_already_seen():
    data = np.zeros((100, 100), np.int8)
    walled = data.copy()
    walled[:, 60] = 100  # a wall at x = 3.0 m
    cov = Coverage(TileGrid(0.1))
    here = np.array([1.0, 2.5])
    open_disc = cov.disc(here, 4.0, OccupancyMap(data, 0.05))
    cut_disc = cov.disc(here, 4.0, OccupancyMap(walled, 0.05))
    assert open_disc[0, 0] > 4.5 and cut_disc[0, 0] < 3.1  # ray 0 looks east, at the wall


def test_every_view_after_one_of_no_time_counts_and_triangles_too():
    cov = Coverage(TileGrid(0.1))
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    triangle = np.array([[2.0, 0.0], [3.0, 0.0], [2.0, 1.0]])
    cov.add(
        [square, square + np.array([0.0, 2.0]), triangle],
        np.array([0.0, 2.0, 3.0]),
        np.array([0, 1, 2]),
    )
    assert _seen(cov, (0.5, 0.5), (0.5, 2.5), (2.2, 0.2)) == [0.0, 2.0, 3.0]


def test_the_cells_a_view_covers_do_not_depend_on_the_views_it_comes_with():
    """A view covers the same cells alone, with the views of its batch or in batches of three
    (random fans, some with beams that saw nothing, i.e. spikes back to the laser, unions of
    two, negative coordinates): OpenCV fills pixels up to half a pixel beyond a vertex, which
    counted only where the batch's raster reached; sums of dyadic seconds are exact, so the
    grids must be equal to the bit. No cell covered lies a cell beyond a view's extent."""
    rng = np.random.default_rng(11)
    views, secs = [], rng.integers(1, 8, 24) / 8.0
    for _ in range(24):
        o = rng.uniform(-6, 6, 2)
        ang = np.linspace(-2.0, 2.0, 60) + rng.uniform(0, 6)
        reach = rng.uniform(0.5, 5, (60, 1))
        reach[rng.random(60) < 0.2] = 0.0  # invalid beams: back to the laser
        poly = fan(o, o + reach * np.column_stack([np.cos(ang), np.sin(ang)]))
        views.append(poly if rng.random() < 0.7 else [poly, poly[::-1] + 0.3])

    def grid(size: int) -> TileGrid:
        cov = Coverage(TileGrid(0.2))
        for k in range(0, 24, size):
            cov.add(views[k : k + size], secs[k : k + size], np.arange(k, k + size))
        return cov.grid

    one, three, all_ = (dict(grid(n).tiles()) for n in (1, 3, 24))
    assert one and set(one) == set(three) == set(all_)
    for key, a in one.items():
        assert np.array_equal(a, three[key]) and np.array_equal(a, all_[key]), key
    for v in views[:8]:
        alone = Coverage(TileGrid(0.2))
        alone.add([v], np.array([1.0]), np.array([0]))
        pts = np.vstack(v if isinstance(v, list) else [v]) / 0.2
        lo, hi = np.floor(pts.min(axis=0)) - 1, np.floor(pts.max(axis=0)) + 1
        for (ti, tj), vals in alone.grid.tiles():
            a, b = np.nonzero(vals)
            ij = np.column_stack([a + 32 * ti, b + 32 * tj])
            assert ((ij >= lo) & (ij <= hi)).all()


def test_views_of_many_scans_are_each_scans_view():
    """scan_views() of scans of two lasers (one all round): each scan's polygon, the apex at
    its laser unless it sees all round, its far points the beams' reach placed by its TF."""
    from harstream.geometry.placement import apply2
    from harstream.geometry.tf import Transform
    from harstream.presence.coverage import scan_views
    from harstream.sources.convert import Scan, beam_angles

    rng = np.random.default_rng(2)
    front, ring = beam_angles(-2.0, 0.01, 401), beam_angles(0.0, 2 * math.pi / 360, 361)
    scans, trs = [], []
    for k in range(9):
        angles = front if k % 3 else ring
        r = rng.uniform(0.2, 12.0, len(angles))
        r[rng.integers(0, len(r), 20)] = np.nan
        scans.append(Scan(k, "laser", angles, r, r > 10.0))
        yaw = rng.uniform(-3, 3)
        rot = np.array(
            [[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0], [0, 0, 1]]
        )
        trs.append(Transform(rot, np.r_[rng.uniform(-5, 5, 2), 0.3]))
    got = scan_views(trs, scans, 8.0)
    for g, s, tr in zip(got, scans, trs, strict=True):
        reach = beam_reach(s.ranges, s.no_return, 8.0)
        far = apply2(tr, reach[:, None] * np.column_stack([np.cos(s.angles), np.sin(s.angles)]))
        want = far if s.angles is ring else np.vstack([tr.translation[:2], far])
        assert g.shape == want.shape and np.allclose(g, want, rtol=0, atol=1e-12)
