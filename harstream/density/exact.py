"""Algorithm 1 of the thesis, computed exactly: the reference the grid estimate is tested against.

density(p_i) = sum_{j != i} w_j * exp(-|p_i - p_j|^2 / (2 sigma^2)).
O(n^2) time, O(chunk * n) memory.
"""

from __future__ import annotations

import numpy as np

from harstream.errors import ParameterError
from harstream.observation import FloatArray


def exact_density(
    xy: FloatArray,
    sigma: float,
    weights: FloatArray | None = None,
    *,
    chunk: int = 2048,
) -> FloatArray:
    """Exact leave-one-out Gaussian density at every point.

    Args:
        xy: (N, 2) float64, metres.
        sigma: kernel width in metres (> 0).
        weights: (N,) weight of each point; 1 when omitted.
        chunk: rows computed at once (memory is ``chunk * N`` floats).

    Returns:
        (N,) float64, sum over all other points of their weighted kernel value.

    >>> exact_density(np.array([[0.0, 0.0], [1.0, 0.0]]), 1.0).round(4).tolist()
    [0.6065, 0.6065]
    """
    if not sigma > 0:
        raise ParameterError(f"sigma must be > 0, got {sigma}")
    pts = np.asarray(xy, dtype=np.float64)
    n = len(pts)
    w = np.ones(n) if weights is None else np.asarray(weights, dtype=np.float64)
    out = np.empty(n)
    scale = -0.5 / (sigma * sigma)
    for start in range(0, n, chunk):
        block = pts[start : start + chunk]
        d2 = (block[:, None, 0] - pts[None, :, 0]) ** 2 + (block[:, None, 1] - pts[None, :, 1]) ** 2
        out[start : start + chunk] = np.exp(d2 * scale) @ w - w[start : start + chunk]
    return out
