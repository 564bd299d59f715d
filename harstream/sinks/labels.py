"""Where each HAR's label goes so that no two labels cover each other: beside its outline,
the first free place of a fixed list, in map metres (the viewer and the plan picture share it).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

Box = tuple[float, float, float, float]  # x0, y0, x1, y1
ROWS = 3  # rows of places tried above and below an outline


def place_labels(
    outlines: list[npt.NDArray[np.float64]],
    sizes: list[tuple[float, float]],
    bounds: Box | None = None,
) -> list[tuple[float, float] | None]:
    """The centre of each label (width, height in metres) beside its outline (N, 2): above it,
    below it, right, left, then a row further above or below, and so on — the first place
    that is clear of the labels placed before it (and inside ``bounds``); None when none is."""
    placed: list[Box] = []
    out: list[tuple[float, float] | None] = []
    for ring, (w, h) in zip(outlines, sizes, strict=True):
        x0, y0 = ring.min(axis=0)
        x1, y1 = ring.max(axis=0)
        cx, cy, gap = (x0 + x1) / 2, (y0 + y1) / 2, 0.25 * h
        places = [(cx, y1 + gap + h / 2), (cx, y0 - gap - h / 2)]
        places += [(x1 + gap + w / 2, cy), (x0 - gap - w / 2, cy)]
        for k in range(1, ROWS):
            places += [(cx, y1 + gap + h / 2 + k * h), (cx, y0 - gap - h / 2 - k * h)]
        chosen = None
        for px, py in places:
            box = (px - w / 2, py - h / 2, px + w / 2, py + h / 2)
            if bounds is not None and not _inside(box, bounds):
                continue
            if not any(_overlap(box, b) for b in placed):
                chosen = (float(px), float(py))
                placed.append(box)
                break
        out.append(chosen)
    return out


def _inside(a: Box, b: Box) -> bool:
    return a[0] >= b[0] and a[1] >= b[1] and a[2] <= b[2] and a[3] <= b[3]


def _overlap(a: Box, b: Box) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]
