"""Detections against truth boxes: greedy matching by IoU."""

from __future__ import annotations

import numpy as np

from harstream.evaluation.metrics import Confusion
from harstream.geometry.boxes import as_boxes, iou_matrix
from harstream.observation import FloatArray


def match(
    pred: FloatArray, truth: FloatArray, ignore: FloatArray | None = None, iou: float = 0.5
) -> Confusion:
    """TP / FP / FN of predictions against truth (greedy, best IoU first). A prediction that
    matches none of ``truth`` but one of ``ignore`` (people a detector cannot be asked to find:
    cut by the image border, too small) counts as neither."""
    m = iou_matrix(pred, truth)
    used_p: set[int] = set()
    used_t: set[int] = set()
    if m.size:
        for flat in np.argsort(-m, axis=None).tolist():
            i, j = divmod(flat, m.shape[1])
            if m[i, j] < iou:
                break
            if i in used_p or j in used_t:
                continue
            used_p.add(i)
            used_t.add(j)
    p = as_boxes(pred)
    rest = [i for i in range(len(p)) if i not in used_p]
    if ignore is not None and len(as_boxes(ignore)) and rest:
        hit = iou_matrix(p[rest], ignore).max(axis=1) >= iou
        rest = [r for r, h in zip(rest, hit, strict=True) if not h]
    return Confusion(tp=len(used_t), fp=len(rest), tn=0, fn=len(as_boxes(truth)) - len(used_t))
