"""Polygons and the occupancy map."""

from __future__ import annotations

import numpy as np
import pytest

from harstream.errors import SourceError
from harstream.geometry.occupancy import OUTSIDE, OccupancyMap
from harstream.geometry.polygon import area, centroid, contains, convex_hull


def test_convex_hull_is_counter_clockwise_with_positive_area(rng):
    pts = rng.uniform(0, 1, (200, 2))
    hull = convex_hull(pts)
    assert area(hull) > 0.9
    assert contains(hull, pts[np.abs(pts - 0.5).max(axis=1) < 0.45]).all()


def test_contains_concave_polygon():
    u = np.array([[0, 0], [3, 0], [3, 3], [2, 3], [2, 1], [1, 1], [1, 3], [0, 3.0]])
    assert contains(u, np.array([[0.5, 2.0], [1.5, 2.0], [2.5, 2.0], [1.5, 0.5]])).tolist() == [
        True,
        False,
        True,
        True,
    ]
    assert area(u) == pytest.approx(7.0)
    assert centroid(np.array([[0, 0], [2, 0], [2, 2], [0, 2.0]])).tolist() == [1.0, 1.0]


def test_occupancy_lookup_with_origin_and_rotation():
    data = np.zeros((4, 6), dtype=np.int8)  # 4 rows (y) x 6 columns (x)
    data[1, 2] = 100
    data[3, :] = -1
    m = OccupancyMap(data, resolution=0.5, origin=(10.0, 20.0, 0.0))
    got = m.lookup(np.array([[11.2, 20.7], [10.1, 20.1], [10.1, 21.6], [9.0, 20.0], [13.1, 20.1]]))
    assert got.tolist() == [100, 0, -1, OUTSIDE, OUTSIDE]
    rotated = OccupancyMap(data, resolution=0.5, origin=(0.0, 0.0, np.pi / 2))
    # rotated by 90 degrees, the grid's x axis points along the map's y axis
    assert rotated.lookup(np.array([[-0.7, 1.2]])).tolist() == [100]


def test_occupancy_from_map_server_yaml(tmp_path):
    import cv2

    img = np.full((10, 20), 254, dtype=np.uint8)  # free
    img[0, :] = 0  # top row occupied (black)
    img[5, 5] = 205  # unknown grey
    cv2.imwrite(str(tmp_path / "map.pgm"), img)
    (tmp_path / "map.yaml").write_text(
        "image: map.pgm\nresolution: 0.1\norigin: [-1.0, -2.0, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    m = OccupancyMap.from_yaml(tmp_path / "map.yaml")
    assert m.data.shape == (10, 20)
    # image row 0 (top) is the highest y: y = -2 + 9.5 * 0.1
    assert m.lookup(
        np.array([[-0.95, -2 + 0.95], [-0.95, -2 + 0.05], [-1 + 0.55, -2 + 0.45]])
    ).tolist() == [100, 0, -1]


def test_occupancy_yaml_errors(tmp_path):
    with pytest.raises(SourceError, match="no such file"):
        OccupancyMap.from_yaml(tmp_path / "missing.yaml")
    (tmp_path / "bad.yaml").write_text("resolution: 0.1\n")
    with pytest.raises(SourceError, match="image"):
        OccupancyMap.from_yaml(tmp_path / "bad.yaml")
    (tmp_path / "nomap.yaml").write_text("image: none.pgm\nresolution: 0.1\n")
    with pytest.raises(SourceError, match="cannot read map image"):
        OccupancyMap.from_yaml(tmp_path / "nomap.yaml")
