"""The field of view learnt from detections' bearings, exactly: the sector of a bearing, the
smallest arc holding SHARE of them plus a sector each side, and the map rays it lets through.
Also the fixed observer of position files without a robot (its box, cell by cell)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from harstream.errors import SourceError
from harstream.presence.batch import MARGIN, MAX_FIXED_AREA_M2, _fixed_view
from harstream.presence.fov import SECTORS, SHARE, FieldOfView, rays_in_view
from harstream.presence.model import PresenceModel
from harstream.presence.params import PresenceParams

DEG = math.pi / 180


def test_a_bearing_falls_in_its_ten_degree_sector():
    fov = FieldOfView()
    fov.add(np.array([5, 15, 355, -5, 365, 725, np.nan, np.inf]) * DEG)
    expect = np.zeros(SECTORS)
    expect[[0, 1, 35]] = [3, 1, 2]  # -5 deg is 355; 365 and 725 wrap; NaN and inf skipped
    assert fov.counts.tolist() == expect.tolist() and fov.seen == 6
    fov.add([1, 2])  # a list of ints: radians, as floats
    assert fov.counts[5] == 1 and fov.counts[11] == 1  # 57.3 deg and 114.6 deg


def test_the_view_is_the_smallest_arc_with_share_plus_one_sector_each_side():
    fov = FieldOfView()
    assert fov.sectors().all()  # nothing seen: the whole disc
    fov.counts[[10, 11, 12]] = [30, 40, 30]
    assert np.flatnonzero(fov.sectors()).tolist() == [9, 10, 11, 12, 13]
    fov.counts[:] = 0
    fov.counts[[35, 0, 1]] = [1, 98, 1]  # 99 % is in sectors 35..0 or in 0..1, two each
    assert np.flatnonzero(fov.sectors()).tolist() == [0, 1, 2, 35]  # the lower start: 0..1
    fov.counts[:] = 0
    fov.counts[3] = 1.0  # one detection (a fraction of one would do as well)
    assert np.flatnonzero(fov.sectors()).tolist() == [2, 3, 4]
    assert SHARE == 0.99


@pytest.mark.parametrize(("arc", "whole"), [(33, False), (34, True), (35, True)])
def test_an_arc_within_two_sectors_of_the_disc_is_the_disc(arc, whole):
    fov = FieldOfView()
    fov.counts[:arc] = 10
    got = fov.sectors()
    assert got.all() == whole and got.dtype == np.bool_
    assert FieldOfView().sectors().dtype == np.bool_  # nothing seen yet: the whole disc
    if not whole:
        assert got.sum() == arc + 2 and not got[arc + 1]


def test_rays_follow_the_robot_heading():
    sectors = np.zeros(SECTORS, bool)
    sectors[0] = True  # 0..10 deg ahead of the robot; rays every 5 deg, none on a boundary
    assert np.flatnonzero(rays_in_view(sectors, -2 * DEG, 72)).tolist() == [0, 1]
    assert np.flatnonzero(rays_in_view(sectors, 88 * DEG, 72)).tolist() == [18, 19]
    assert np.flatnonzero(rays_in_view(sectors, -92 * DEG, 72)).tolist() == [54, 55]
    sectors[:] = False
    sectors[35] = True
    assert np.flatnonzero(rays_in_view(sectors, -2 * DEG, 72)).tolist() == [70, 71]
    assert len(rays_in_view(sectors, 0.0, 7)) == 7  # rays at 0, 360/7, ...: no ray at 360
    assert rays_in_view(np.arange(SECTORS) < 18, 0.0, 4).tolist() == [True, True, False, False]


def test_the_fixed_view_is_the_extent_with_a_margin_and_refuses_a_square_kilometre():
    xy = np.array([[2.0, 3.0], [5.0, 11.0]])
    lo, hi = _fixed_view(xy)
    assert lo.tolist() == [2 - MARGIN, 3 - MARGIN] and hi.tolist() == [5 + MARGIN, 11 + MARGIN]
    side = math.sqrt(MAX_FIXED_AREA_M2) - 2 * MARGIN
    _fixed_view(np.array([[0.0, 0.0], [side, side]]))  # exactly 1 km²: allowed
    with pytest.raises(SourceError, match=r"span 1e\+03 m x 1e\+03 m, more than 1 km² one fixed"):
        _fixed_view(np.array([[0.0, 0.0], [side + 1, side]]))
    with pytest.raises(SourceError):  # long and thin: 1,000 km x 2.5 m
        _fixed_view(np.array([[0.0, 0.0], [MAX_FIXED_AREA_M2, 0.5]]))


def test_a_fixed_observer_sees_every_cell_of_its_box_and_no_other():
    model = PresenceModel(PresenceParams())
    c = model.coverage.grid.cell
    model.observe_everything(np.array([1.0, 2.0]), np.array([1.9, 2.5]), 30.0, 7 * 10**9)
    grid = model.coverage.grid
    i0, j0 = int(np.floor(1.0 / c)), int(np.floor(2.0 / c))
    i1, j1 = int(np.floor(1.9 / c)), int(np.floor(2.5 / c))
    block = grid.window(i0 - 1, j0 - 1, i1 - i0 + 3, j1 - j0 + 3)
    assert (block[1:-1, 1:-1] == 30.0).all()
    assert block[0].sum() == block[-1].sum() == block[:, 0].sum() == block[:, -1].sum() == 0
    assert grid.total() == pytest.approx(30.0 * (i1 - i0 + 1) * (j1 - j0 + 1))
    assert grid.t_last_ns == 7 * 10**9 and model.observer == "fixed"
