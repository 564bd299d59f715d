"""The field of view of a detector that only gives positions, learnt from where it saw people.

A people_msgs topic says where people were, not what the detector looked at: a 270-degree laser
tracker and a 60-degree camera detector publish the same messages. The bearings of the valid
detections in the robot's frame tell: the view is the smallest arc of ``SECTORS`` sectors that
holds ``SHARE`` of them, one sector wider on each side. Until ``MIN_SEEN`` detections have been
seen it is not known (the views wait); with fewer by the end, the whole disc is assumed.

>>> fov = FieldOfView()
>>> fov.add(np.radians(np.linspace(-100.0, 100.0, 500)))
>>> int(fov.sectors().sum())   # 200 degrees of detections: 22 sectors of 10 degrees
22
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from harstream.observation import FloatArray

SECTORS = 36
SHARE = 0.99
MIN_SEEN = 200


class FieldOfView:
    """Bearing histogram of a detector's valid detections (robot frame, radians)."""

    def __init__(self) -> None:
        self.counts = np.zeros(SECTORS)

    @property
    def seen(self) -> int:
        """Detections counted so far."""
        return int(self.counts.sum())

    def add(self, bearing: FloatArray) -> None:
        """Bearings (N,) of detections, radians from the robot's heading (counter-clockwise)."""
        b = np.asarray(bearing, np.float64)
        b = b[np.isfinite(b)]
        k = np.floor((b % (2 * math.pi)) / (2 * math.pi) * SECTORS).astype(np.int64) % SECTORS
        self.counts += np.bincount(k, minlength=SECTORS)

    def sectors(self) -> npt.NDArray[np.bool_]:
        """(SECTORS,) the sectors in view (all of them before anything was seen)."""
        total = self.counts.sum()
        if total <= 0:
            return np.ones(SECTORS, bool)
        doubled = np.r_[self.counts, self.counts]
        best = (SECTORS, 0)
        for start in range(SECTORS):
            run = np.cumsum(doubled[start : start + SECTORS])
            length = int(np.searchsorted(run, SHARE * total - 1e-9)) + 1
            best = min(best, (length, start))
        length, start = best
        if length + 2 >= SECTORS:
            return np.ones(SECTORS, bool)
        out = np.zeros(SECTORS, bool)
        out[(np.arange(start - 1, start + length + 1)) % SECTORS] = True
        return out

    def rays(self, yaw: float, n_rays: int) -> npt.NDArray[np.bool_]:
        """(n_rays,) which map-frame rays at 0, 360/n_rays, ... degrees a robot heading ``yaw``
        sees."""
        return rays_in_view(self.sectors(), yaw, n_rays)


def rays_in_view(sectors: npt.NDArray[np.bool_], yaw: float, n_rays: int) -> npt.NDArray[np.bool_]:
    """(n_rays,) which map-frame rays at 0, 360/n_rays, ... degrees fall in the ``sectors``
    (robot frame) of a robot heading ``yaw``."""
    ang = np.linspace(0.0, 2 * math.pi, n_rays, endpoint=False) - yaw
    k = np.floor((ang % (2 * math.pi)) / (2 * math.pi) * SECTORS).astype(np.int64) % SECTORS
    return np.asarray(sectors[k])
