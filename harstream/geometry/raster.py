"""A value per cell of a square raster in the map frame, for heatmaps.

``values[r, c]`` belongs to the cell whose lower-left corner is ``origin + (c, r) * cell``
(rows along y, columns along x, as an OccupancyGrid): what the Rerun sink draws as a GridMap.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from harstream.observation import FloatArray, IntArray


@dataclass(frozen=True)
class Heatmap:
    """Values (H, W) on a raster: lower-left corner (m), cell side (m), what they measure and
    the value that maps to the top of the colour scale."""

    values: npt.NDArray[np.float32]
    origin: tuple[float, float]
    cell: float
    unit: str = ""
    top: float = 1.0


def from_cells(
    ij: IntArray,
    values: FloatArray,
    cell: float,
    *,
    max_side: int = 240,
    unit: str = "",
    top: float | None = None,
) -> Heatmap | None:
    """A heatmap of sparse cells (M, 2) with their values, cells merged (by their maximum) so
    that the longer side has at most ``max_side`` pixels; None for no cells."""
    if len(ij) == 0:
        return None
    lo = ij.min(axis=0)
    span = ij.max(axis=0) - lo + 1
    k = max(1, math.ceil(float(span.max()) / max_side))
    pix = (ij - lo) // k
    w, h = (span + k - 1) // k
    out = np.zeros((int(h), int(w)), np.float32)
    np.maximum.at(out, (pix[:, 1], pix[:, 0]), np.asarray(values, np.float32))
    peak = float(np.max(values)) if top is None else top
    return Heatmap(out, (float(lo[0] * cell), float(lo[1] * cell)), cell * k, unit, peak or 1.0)
