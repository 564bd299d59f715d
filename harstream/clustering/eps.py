"""Eps = auto: the knee of the sorted k-distance curve (thesis 5.2.4, Ester et al.)."""

from __future__ import annotations

import numpy as np

from harstream.errors import ParameterError
from harstream.observation import FloatArray


def k_distances(xy: FloatArray, min_pts: int) -> FloatArray:
    """Sorted distance of every point to its ``min_pts``-th nearest point, itself counted first
    (the distance at which it would become a core point)."""
    pts = np.asarray(xy, dtype=np.float64)
    if len(pts) < min_pts + 1:
        raise ParameterError(f"eps=auto needs more than min_pts={min_pts} positions")
    from scipy.spatial import cKDTree  # only when asked for: 0.25 s of scipy to import

    dist, _ = cKDTree(pts).query(pts, k=min_pts)
    return np.sort(np.asarray(dist).reshape(len(pts), -1)[:, -1])


def knee_eps(xy: FloatArray, min_pts: int) -> float:
    """Eps at the knee of the k-distance curve: the point farthest below the chord joining the
    curve's ends, both axes scaled to [0, 1] (the "kneedle" rule)."""
    d = k_distances(xy, min_pts)
    if d[-1] <= d[0]:
        raise ParameterError("eps=auto: every point has the same k-distance; give eps explicitly")
    x = np.linspace(0.0, 1.0, len(d))
    y = (d - d[0]) / (d[-1] - d[0])
    knee = int(np.argmax(x - y))
    return float(d[knee]) if d[knee] > 0 else float(d[d > 0][0])
