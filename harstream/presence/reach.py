"""How far a sensor observes people, from the sensor itself (unless ``--max-range`` or
``--view-range`` says): the coverage a place gets, and where positions are rejected as too far.

* **Laser**: as far as a leg still takes ``MIN_POINTS`` beams. A leg shows the laser at least
  ``LEG_SEEN_M`` of its width; beams ``Δθ`` apart are ``r·Δθ`` apart at range ``r``, so legs are
  found out to ``LEG_SEEN_M / ((MIN_POINTS - 1)·Δθ)`` — 2.9 m for a 1° scanner, 8.7 m for a
  0.33° one — never beyond the scan's ``range_max``, and never beyond ``LASER_CAP_M`` (a cap
  chosen, not measured: farther, a heading error of 1° already moves a person 14 cm).
* **Given positions** (a detector harstream does not run): as far as it reports people: the
  ``QUANTILE`` of the detections' distances from the robot so far, plus ``MARGIN_M``
  (``DEFAULT_MAX_RANGE`` until ``MIN_SEEN`` detections have been seen); its positions are not
  range-rejected. The detections show how far it saw people, a lower bound of how far it sees:
  without the margin, a place straddling the farthest detections is observed on its far side
  only where someone was seen, and its rate there is inflated towards 1.
* **Camera**: ``DEFAULT_MAX_RANGE``.

>>> import numpy as np
>>> round(laser_reach(np.radians(np.arange(0, 360, 1.0)), 30.0), 2)
2.86
>>> round(laser_reach(np.radians(np.arange(0, 270, 0.33)), 30.0), 2)
8.0
>>> r = DetectorReach(); r.add(np.linspace(0.5, 6.0, 200)); round(r.value, 1)
6.4
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from harstream.observation import FloatArray
from harstream.perception.legs import MIN_POINTS
from harstream.preprocess.reject import DEFAULT_MAX_RANGE

LEG_SEEN_M = 0.10  # metres: the least width of a leg the laser sees
LASER_CAP_M = 8.0
QUANTILE = 0.98
MIN_SEEN = 50
BIN_M = 0.1
MARGIN_M = 0.5  # metres beyond the farthest detections (a kernel's width, sigma's default)
MAX_M = 50.0


def laser_reach(angles: FloatArray, range_max: float) -> float:
    """Metres a laser with these beam angles finds legs (see the module docstring)."""
    a = np.asarray(angles, np.float64)
    step = float(np.median(np.abs(np.diff(a)))) if len(a) > 1 else 0.0
    legs = LEG_SEEN_M / ((MIN_POINTS - 1) * step) if step > 0 else LASER_CAP_M
    top = range_max if math.isfinite(range_max) and range_max > 0 else LASER_CAP_M
    return float(min(legs, top, LASER_CAP_M))


class DetectorReach:
    """A given detector's reach, learnt from the distances of its detections to the robot (a
    histogram of ``BIN_M`` bins: bounded memory, the same whatever the order)."""

    def __init__(self) -> None:
        self.counts = np.zeros(round(MAX_M / BIN_M) + 1, np.int64)

    def add(self, distances: npt.ArrayLike) -> None:
        d = np.asarray(distances, np.float64)
        d = d[np.isfinite(d)]
        if len(d):
            bins = np.minimum((d / BIN_M).astype(np.int64), len(self.counts) - 1)
            self.counts += np.bincount(bins, minlength=len(self.counts))

    @property
    def seen(self) -> int:
        return int(self.counts.sum())

    @property
    def value(self) -> float:
        """Metres: the QUANTILE of the distances (to the top of its bin) plus MARGIN_M, or the
        default."""
        n = self.seen
        if n < MIN_SEEN:
            return DEFAULT_MAX_RANGE
        k = int(np.searchsorted(np.cumsum(self.counts), QUANTILE * n))
        return max(float((k + 1) * BIN_M) + MARGIN_M, 1.0)
