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
