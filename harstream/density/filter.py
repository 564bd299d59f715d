"""The density filter of Algorithm 1: keep a position when its density exceeds theta * peak."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from harstream.errors import ParameterError
from harstream.observation import FloatArray


def check_theta(theta: float) -> float:
    """``theta`` as a float in [0, 1], or a ParameterError naming it."""
    if not (isinstance(theta, int | float) and 0.0 <= theta <= 1.0):
        raise ParameterError(f"theta must be in [0, 1], got {theta!r}")
    return float(theta)


def density_filter(
    density: FloatArray, theta: float, *, peak: float | None = None
) -> npt.NDArray[np.bool_]:
    """(N,) mask of positions with density > theta * peak (strict, as the thesis).

    ``peak`` defaults to max(density) (Algorithm 1); pass another reference (a quantile, or
    the peak of a longer history) to keep one busy spot from suppressing the rest.

    >>> density_filter(np.array([1.0, 4.0, 10.0]), 0.4).tolist()
    [False, False, True]
    """
    theta = check_theta(theta)
    d = np.asarray(density, dtype=np.float64)
    if len(d) == 0:
        return np.zeros(0, dtype=bool)
    ref = float(d.max()) if peak is None else float(peak)
    return np.asarray(d > theta * ref)
