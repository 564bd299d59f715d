"""Planar polygons in map-frame metres: hulls, area, centroid, point containment.

A polygon is an (K, 2) float64 array of vertices, counter-clockwise, not closed (the first
vertex is not repeated).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from harstream.observation import FloatArray

__all__ = ["area", "centroid", "contains", "convex_hull", "rectangle"]

DEGENERATE_PAD = 0.05  # metres: half-size of the square put around points that span no area


def convex_hull(xy: FloatArray) -> FloatArray:
    """Convex hull of (N, 2) points, counter-clockwise.

    Points that span no area (fewer than 3 distinct, or collinear) get the hull of a
    ``DEGENERATE_PAD`` square around each point, so every cluster has a proper polygon.
    """
    from scipy.spatial import ConvexHull, QhullError  # only when asked for: 0.25 s to import

    pts = np.unique(np.asarray(xy, dtype=np.float64).reshape(-1, 2), axis=0)
    if len(pts) >= 3:
        try:
            hull = ConvexHull(pts)
            return np.asarray(pts[hull.vertices], dtype=np.float64)
        except QhullError:
            pass
    pad = DEGENERATE_PAD * np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=np.float64)
    square = (pts[:, None, :] + pad[None, :, :]).reshape(-1, 2)
    return np.asarray(square[ConvexHull(square).vertices], dtype=np.float64)


def area(poly: FloatArray) -> float:
    """Area (m^2) by the shoelace formula; positive for counter-clockwise vertices."""
    x, y = poly[:, 0], poly[:, 1]
    return float(0.5 * (np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def centroid(poly: FloatArray) -> FloatArray:
    """Area centroid (2,) of a simple polygon; the vertex mean if it has no area."""
    x, y = poly[:, 0], poly[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    a = float(cross.sum()) / 2.0
    if abs(a) < 1e-12:
        return np.asarray(poly.mean(axis=0), dtype=np.float64)
    sums = np.array([((x + xn) * cross).sum(), ((y + yn) * cross).sum()], dtype=np.float64)
    return np.asarray(sums / (6.0 * a), dtype=np.float64)


def contains(poly: FloatArray, xy: FloatArray) -> npt.NDArray[np.bool_]:
    """(N,) mask of points inside a simple polygon (even-odd rule; works for concave ones).

    >>> square = np.array([[0.0, 0], [2, 0], [2, 2], [0, 2]])
    >>> contains(square, np.array([[1.0, 1], [3, 1]])).tolist()
    [True, False]
    """
    pts = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    x, y = pts[:, 0, None], pts[:, 1, None]
    x0, y0 = poly[:, 0], poly[:, 1]
    x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
    straddle = (y0 > y) != (y1 > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_cross = x0 + (y - y0) * (x1 - x0) / (y1 - y0)
    crossings = (straddle & (x < x_cross)).sum(axis=1)
    return np.asarray(crossings % 2 == 1)


def rectangle(cx: float, cy: float, width: float, height: float) -> FloatArray:
    """(4, 2) axis-aligned rectangle centred on (cx, cy), counter-clockwise."""
    return np.array(
        [
            [cx - width / 2, cy - height / 2],
            [cx + width / 2, cy - height / 2],
            [cx + width / 2, cy + height / 2],
            [cx - width / 2, cy + height / 2],
        ]
    )
