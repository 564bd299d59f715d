"""People from a registered depth image, without weights; and boxes to 3-D positions.

:class:`DepthDetector` looks for heads over shoulders (in the spirit of the RWTH/STRANDS
upper-body detector): it removes the floor and ceiling (the camera height is taken from the floor
seen in the lowest rows, the camera assumed level), splits the rest into regions at depth
discontinuities, and keeps regions whose top, in metres, is a head-wide band (0.12-0.36 m) over a
shoulder-wide band (at least 1.35 times wider, 0.3-0.8 m), standing at a person's height.
Limits: a level camera that sees some floor; people closer than ~0.5 m or cut by the top of the
image are missed; two people touching at the same depth are one region (their shoulders then
look too wide and the region is dropped).

:func:`box_positions` is thesis 4.1.2: Z = mean of the valid depth in a window around the box
centre, X = Z (u - cx) / fx, Y = Z (v - cy) / fy, in the camera's optical frame.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from harstream.observation import FloatArray

HEAD_WIDTH = (0.12, 0.36)
SHOULDER_WIDTH = (0.30, 0.80)
TOP_HEIGHT = (1.0, 2.15)  # metres above the floor: seated to tall


class DepthDetector:
    """Head-and-shoulders people in (H, W) float32 depth (metres, NaN = no value).

    Args:
        K: (3, 3) intrinsics of the depth image.
        camera_height: metres above the floor; None = estimate from the floor in view.
        min_pixels: smallest region considered.
    """

    def __init__(
        self, K: FloatArray, camera_height: float | None = None, min_pixels: int = 150
    ) -> None:
        self.K = np.asarray(K, dtype=np.float64)
        self.camera_height = camera_height
        self.min_pixels = min_pixels

    def detect_depth(self, depth: npt.NDArray[np.float32]) -> FloatArray:
        """(N, 5) boxes (x0, y0, x1, y1, score) of people, pixels."""
        import cv2

        z = np.asarray(depth, dtype=np.float32)
        hh, ww = z.shape
        valid = np.isfinite(z) & (z > 0.3)
        mm = np.where(valid, z * 1000, 0).astype(np.uint16)
        zf = cv2.medianBlur(mm, 3).astype(np.float32) / 1000.0  # fills dropouts
        zf[zf <= 0.3] = np.nan
        fx, fy, cx, cy = self.K[0, 0], self.K[1, 1], self.K[0, 2], self.K[1, 2]
        v = np.arange(hh, dtype=np.float32)[:, None]
        u = np.arange(ww, dtype=np.float32)[None, :]
        y_down = zf * (v - cy) / fy
        x_right = zf * (u - cx) / fx
        cam_h = self.camera_height if self.camera_height is not None else _floor_height(y_down)
        if cam_h is None:
            return np.empty((0, 5))
        height = cam_h - y_down
        fg = np.isfinite(zf) & (height > 0.08) & (height < 2.3)
        edge = _depth_edges(np.asarray(zf, dtype=np.float64))
        regions = np.ascontiguousarray(fg & ~edge, dtype=np.uint8)
        n, labels, stats, _ = cv2.connectedComponentsWithStats(regions, connectivity=4)
        boxes = []
        for k in range(1, n):
            if stats[k, cv2.CC_STAT_AREA] < self.min_pixels:
                continue
            x0, y0 = stats[k, cv2.CC_STAT_LEFT], stats[k, cv2.CC_STAT_TOP]
            w, h = stats[k, cv2.CC_STAT_WIDTH], stats[k, cv2.CC_STAT_HEIGHT]
            sub = labels[y0 : y0 + h, x0 : x0 + w] == k
            hgt = height[y0 : y0 + h, x0 : x0 + w][sub]
            xs = x_right[y0 : y0 + h, x0 : x0 + w][sub]
            pixel = float(np.nanmedian(zf[y0 : y0 + h, x0 : x0 + w][sub])) / fx
            score = _head_and_shoulders(hgt, xs, pixel)
            if score > 0:
                zs = zf[y0 : y0 + h, x0 : x0 + w][sub]
                boxes.append((*_person_box(sub, hgt, zs, x0, y0), score))
        return np.array(boxes, dtype=np.float64).reshape(-1, 5)


def _person_box(
    sub: npt.NDArray[np.bool_], hgt: FloatArray, z: FloatArray, x0: int, y0: int
) -> tuple[int, int, int, int]:
    """The box of a region that passed the head-and-shoulders test, cut to the person: the
    columns of its shoulder band (+15 % each side) and, within them, the rows from its top down
    to the last one at the shoulders' depth (within 20 cm + 3 %). A region can reach sideways or
    down into the desk or chair a person touches."""
    top = float(np.quantile(hgt, 0.995))
    band = np.zeros(sub.shape, dtype=bool)
    in_band = (hgt >= top - 0.45) & (hgt <= top - 0.25)
    band[sub] = in_band
    cols = np.flatnonzero(band.any(axis=0))
    if len(cols) == 0:
        rows, cols = np.flatnonzero(sub.any(axis=1)), np.flatnonzero(sub.any(axis=0))
        return x0 + int(cols[0]), y0 + int(rows[0]), x0 + int(cols[-1]) + 1, y0 + int(rows[-1]) + 1
    margin = max(1, int(0.15 * (cols[-1] - cols[0] + 1)))
    c0, c1 = max(0, int(cols[0]) - margin), min(sub.shape[1], int(cols[-1]) + 1 + margin)
    zmap = np.full(sub.shape, np.nan)
    zmap[sub] = z
    z_sh = float(np.nanmedian(z[in_band]))
    near = sub & (np.abs(zmap - z_sh) <= 0.2 + 0.03 * z_sh)
    rows = np.flatnonzero(sub[:, c0:c1].any(axis=1))
    body = np.flatnonzero(near[:, c0:c1].any(axis=1))
    bottom = int(body[-1]) if len(body) else int(rows[-1])
    return x0 + c0, y0 + int(rows[0]), x0 + c1, y0 + bottom + 1


def _depth_edges(z: FloatArray) -> npt.NDArray[np.bool_]:
    """Pixels whose depth differs from a 4-neighbour's by more than 8 cm + 3 % sideways, or
    25 cm + 3 % up/down (a chin or neck sits that far behind the shoulders). Both sides of every
    jump are marked, so 4-connected regions never leak across one."""
    zz = np.nan_to_num(z, nan=50.0)
    rel = 0.03 * np.minimum(zz, 12.0)
    edge = np.zeros(z.shape, dtype=bool)
    dx = np.abs(np.diff(zz, axis=1)) > 0.08 + np.minimum(rel[:, 1:], rel[:, :-1])
    dy = np.abs(np.diff(zz, axis=0)) > 0.25 + np.minimum(rel[1:], rel[:-1])
    edge[:, 1:] |= dx
    edge[:, :-1] |= dx
    edge[1:] |= dy
    edge[:-1] |= dy
    return edge


def _floor_height(y_down: FloatArray) -> float | None:
    """Camera height from the floor in the lowest rows (the most common Y there)."""
    rows = y_down[-max(4, y_down.shape[0] // 8) :]
    vals = rows[np.isfinite(rows) & (rows > 0.2)]
    if len(vals) < 50:
        return None
    hist, edges = np.histogram(vals, bins=np.arange(0.2, 3.0, 0.02))
    k = int(np.argmax(hist))
    return float(0.5 * (edges[k] + edges[k + 1]))


def _width(x: FloatArray, pixel: float) -> float:
    """Extent of a band in metres: its points' spread plus the two boundary pixels that the
    depth-edge mask takes off."""
    if len(x) < 4:
        return 0.0
    return float(np.quantile(x, 0.995) - np.quantile(x, 0.005)) + 2 * pixel


def _head_and_shoulders(height: FloatArray, x: FloatArray, pixel: float) -> float:
    """A score in (0, 1] when a region's top looks like a head over shoulders, else 0.
    ``pixel``: metres per pixel at the region's depth."""
    top = float(np.quantile(height, 0.995))
    if not TOP_HEIGHT[0] <= top <= TOP_HEIGHT[1]:
        return 0.0
    head = _width(x[height >= top - 0.18], pixel)
    shoulders = _width(x[(height >= top - 0.42) & (height <= top - 0.28)], pixel)
    if not (
        HEAD_WIDTH[0] <= head <= HEAD_WIDTH[1]
        and SHOULDER_WIDTH[0] <= shoulders <= SHOULDER_WIDTH[1]
    ):
        return 0.0
    if shoulders < 1.35 * head:
        return 0.0
    # closeness to a typical head (0.2 m) and shoulders (0.46 m)
    return float(np.exp(-(((head - 0.2) / 0.1) ** 2) - ((shoulders - 0.46) / 0.2) ** 2))


def box_positions(
    boxes: FloatArray,
    depth: npt.NDArray[np.float32],
    K: FloatArray,
    window: float = 0.2,
    vertical: float = 0.5,
) -> tuple[FloatArray, npt.NDArray[np.bool_]]:
    """(N, 3) optical-frame points of boxes, and which had valid depth (the rest: no_depth).

    The window spans ``window`` of the box's width and height (at least 3 x 3 pixels) around
    the point ``vertical`` of the way down the box: 0.5 is the thesis's box centre (its boxes
    were upper bodies); for full-body boxes 0.3 lands on the chest instead of between the legs."""
    b = np.asarray(boxes, dtype=np.float64).reshape(-1, 5)
    out = np.full((len(b), 3), np.nan)
    ok = np.zeros(len(b), dtype=bool)
    hh, ww = depth.shape
    for i, (x0, y0, x1, y1, _) in enumerate(b):
        u, v = 0.5 * (x0 + x1), y0 + vertical * (y1 - y0)
        hw = max(1, int(window * (x1 - x0) / 2))
        hv = max(1, int(window * (y1 - y0) / 2))
        r0, r1 = int(np.clip(v - hv, 0, hh - 1)), int(np.clip(v + hv + 1, 1, hh))
        c0, c1 = int(np.clip(u - hw, 0, ww - 1)), int(np.clip(u + hw + 1, 1, ww))
        patch = depth[r0:r1, c0:c1]
        good = patch[np.isfinite(patch) & (patch > 0)]
        if len(good) == 0:
            continue
        z = float(good.mean())
        out[i] = (z * (u - K[0, 2]) / K[0, 0], z * (v - K[1, 2]) / K[1, 1], z)
        ok[i] = True
    return out, ok
