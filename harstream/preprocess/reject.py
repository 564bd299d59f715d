"""Pre-processing (thesis 3.1): reject positions that cannot be people, keeping the reason.

Reasons, checked in this order: ``non_finite``, ``out_of_range`` (farther than ``max_range``
from the robot, where the robot position is known), ``outside_map`` (beyond the grid or in an
unknown cell), ``occupied`` (in an occupied cell). Kept positions have status ``kept``.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from harstream.errors import ParameterError
from harstream.geometry.occupancy import OUTSIDE, UNKNOWN, OccupancyMap
from harstream.observation import Observations

KEPT = "kept"
REASONS = ("non_finite", "out_of_range", "outside_map", "occupied")
DEFAULT_MAX_RANGE = 5.0  # metres: the width of the smallest room (thesis 3.1)


def preprocess(
    obs: Observations,
    *,
    max_range: float | npt.ArrayLike | None = DEFAULT_MAX_RANGE,
    occupancy: OccupancyMap | None = None,
) -> npt.NDArray[np.str_]:
    """(N,) status of each observation: ``kept`` or the reason it was rejected.

    Args:
        obs: the observations (map frame).
        max_range: metres (one, or one per observation); None switches the range limit off.
        occupancy: the map; None switches the map limit off.
    """
    if max_range is not None:
        limit = np.asarray(max_range, np.float64)
        if not (np.isfinite(limit).all() and (limit > 0).all()):
            raise ParameterError(f"max_range must be a finite number > 0, got {max_range!r}")
    status = np.full(len(obs), KEPT, dtype="<U12")
    finite = np.isfinite(obs.xy).all(axis=1)
    status[~finite] = "non_finite"
    open_ = finite.copy()
    if max_range is not None:
        known = np.isfinite(obs.robot_xy).all(axis=1)
        dist = np.hypot(*(obs.xy - obs.robot_xy).T)
        far = open_ & known & (dist > limit)
        status[far] = "out_of_range"
        open_ &= ~far
    if occupancy is not None and open_.any():
        idx = np.flatnonzero(open_)
        cell = occupancy.lookup(obs.xy[idx])
        status[idx[(cell == OUTSIDE) | (cell == UNKNOWN)]] = "outside_map"
        status[idx[cell >= occupancy.occupied_threshold]] = "occupied"
    return status
