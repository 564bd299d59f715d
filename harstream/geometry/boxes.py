"""Axis-aligned image boxes (x0, y0, x1, y1, ...) in pixels."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from harstream.observation import FloatArray


def as_boxes(boxes: npt.ArrayLike) -> FloatArray:
    """(N, 4) float64 corners of boxes given as (N, >= 4) (extra columns such as a score
    are dropped); an empty input gives (0, 4)."""
    arr = np.asarray(boxes, dtype=np.float64)
    if arr.size == 0:
        return np.empty((0, 4))
    return np.asarray(arr.reshape(-1, arr.shape[-1])[:, :4])


def iou_matrix(a: npt.ArrayLike, b: npt.ArrayLike) -> FloatArray:
    """(len(a), len(b)) intersection over union."""
    p, q = as_boxes(a), as_boxes(b)
    x0 = np.maximum(p[:, None, 0], q[None, :, 0])
    y0 = np.maximum(p[:, None, 1], q[None, :, 1])
    x1 = np.minimum(p[:, None, 2], q[None, :, 2])
    y1 = np.minimum(p[:, None, 3], q[None, :, 3])
    inter = (x1 - x0).clip(0) * (y1 - y0).clip(0)
    area_p = (p[:, 2] - p[:, 0]) * (p[:, 3] - p[:, 1])
    area_q = (q[:, 2] - q[:, 0]) * (q[:, 3] - q[:, 1])
    return np.asarray(inter / (area_p[:, None] + area_q[None, :] - inter + 1e-12))
