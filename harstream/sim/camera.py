"""Simulated RGB-D camera: a pinhole looking straight ahead, by vectorised ray casting.

Everything the scene holds is vertical (walls from floor to ceiling, furniture boxes, people built
from stacked cylinders: legs, torso, shoulders, neck, head), so each image column is one
horizontal ray cast against circles and segments, and each pixel only checks the height at which
its ray meets them. Depth is the optical-axis distance, written as 16UC1 millimetres with zero
holes (out of range, dropouts, shadows at depth edges).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from harstream.observation import FloatArray
from harstream.sim.office import WALL_HEIGHT, Office
from harstream.sim.raycast import _ray_circle_span, _ray_segments, legs
from harstream.sim.world import ABSENT, SITTING

CAMERA_OFFSET = (0.1, 0.0, 1.25)  # base_link -> camera (optical axis forward, no pitch)
DEPTH_MAX = 9.0

# body parts: (radius, z0, z1) standing; sitting people are lower and keep their legs short
STANDING_PARTS = ((0.17, 0.85, 1.35), (0.23, 1.35, 1.47), (0.06, 1.47, 1.55), (0.10, 1.55, 1.78))
SITTING_PARTS = ((0.17, 0.50, 0.95), (0.23, 0.95, 1.07), (0.06, 1.07, 1.13), (0.10, 1.13, 1.35))
LEG_Z = {False: 0.85, True: 0.50}
COLOURS = {
    "wall": (205, 203, 196),
    "floor": (122, 112, 100),
    "ceiling": (236, 236, 232),
    "furniture": (140, 96, 58),
    "skin": (222, 178, 148),
    "trousers": (48, 52, 70),
    "outside": (170, 200, 230),
}


@dataclass(frozen=True)
class Pinhole:
    """Camera intrinsics (pixels)."""

    width: int = 320
    height: int = 240
    fx: float = 285.0
    fy: float = 285.0
    cx: float = 159.5
    cy: float = 119.5

    @property
    def K(self) -> FloatArray:
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1.0]])


@dataclass(frozen=True)
class Frame:
    """A rendered frame: RGB (H, W, 3) uint8, depth (H, W) uint16 mm (0 = no value), and per
    visible person id its (x0, y0, x1, y1) box and number of visible pixels."""

    rgb: npt.NDArray[np.uint8]
    depth_mm: npt.NDArray[np.uint16]
    boxes: dict[int, tuple[tuple[int, int, int, int], int]]


def render(
    office: Office,
    cam: Pinhole,
    pose: FloatArray,
    people_xy: FloatArray,
    heading: FloatArray,
    state: npt.NDArray[np.int8],
    ids: npt.NDArray[np.int64],
    shirts: FloatArray,
    t_s: float,
    rng: np.random.Generator,
) -> Frame:
    """Render the camera view from the base pose (x, y, yaw)."""
    x, y, yaw = pose
    fwd = np.array([math.cos(yaw), math.sin(yaw)])
    right = np.array([math.sin(yaw), -math.cos(yaw)])
    o = np.array([x, y]) + CAMERA_OFFSET[0] * fwd
    zc = CAMERA_OFFSET[2]
    u = np.arange(cam.width)
    d = fwd[None, :] + ((u - cam.cx) / cam.fx)[:, None] * right[None, :]  # t along d = depth Z
    slope = (np.arange(cam.height) - cam.cy) / cam.fy  # height drop per metre of depth
    hh, ww = cam.height, cam.width
    # background: floor / ceiling planes, walls (full height)
    with np.errstate(divide="ignore"):
        z_plane = np.where(
            slope > 0, zc / slope, np.where(slope < 0, (zc - WALL_HEIGHT) / slope, np.inf)
        )
    z_wall = (
        _ray_segments(o, d, office.walls).min(axis=1) if len(office.walls) else np.full(ww, np.inf)
    )
    depth = np.minimum(z_plane[:, None], z_wall[None, :])
    label = np.where(z_wall[None, :] < z_plane[:, None], -1, np.where(slope[:, None] > 0, -2, -3))
    label = np.broadcast_to(label, (hh, ww)).copy()
    label[~np.isfinite(depth)] = -5
    # furniture boxes: vertical faces of height h
    fsegs, fh = office.furniture_segments, office.furniture_heights
    near = np.hypot(*(fsegs[:, :2] - o).T) < DEPTH_MAX + 2
    if near.any():
        tf = _ray_segments(o, d, fsegs[near])  # (W, F)
        for k, h in enumerate(fh[near]):
            col = np.isfinite(tf[:, k])
            if not col.any():
                continue
            zt = tf[col, k]
            height = zc - zt[None, :] * slope[:, None]
            hit = (height >= 0) & (height <= h) & (zt[None, :] < depth[:, col])
            sub = depth[:, col]
            sub[hit] = np.broadcast_to(zt[None, :], sub.shape)[hit]
            depth[:, col] = sub
            lab = label[:, col]
            lab[hit] = -4
            label[:, col] = lab
    # people: cylinders
    present = state != ABSENT
    rel = people_xy - o
    ahead = present & (rel @ fwd > 0.2) & (np.hypot(*rel.T) < DEPTH_MAX + 1)
    for p in np.flatnonzero(ahead):
        sitting = state[p] == SITTING
        parts = [
            (c, r, z0, z1)
            for c, (r, z0, z1) in (
                (people_xy[p], part) for part in (SITTING_PARTS if sitting else STANDING_PARTS)
            )
        ]
        lg = legs(people_xy[p : p + 1], heading[p : p + 1], state[p : p + 1], t_s)
        parts += [(lg[k], 0.075, 0.0, LEG_Z[bool(sitting)]) for k in range(2)]
        for c, r, z0, z1 in parts:
            t_in, t_out = _ray_circle_span(o, d, np.asarray(c, dtype=np.float64), r)
            col = np.isfinite(t_in)
            if not col.any():
                continue
            zt = t_in[col]
            height = zc - zt[None, :] * slope[:, None]
            hit = (height >= z0) & (height <= z1)
            # the caps: the top disc seen from above, the bottom disc from below
            with np.errstate(divide="ignore", invalid="ignore"):
                cap_z = np.where(slope > 0, z1, np.where(slope < 0, z0, np.nan))
                t_cap = (zc - cap_z) / slope  # depth where the row's ray crosses that plane
            ok_rows = np.isfinite(t_cap) & (((slope > 0) & (zc > z1)) | ((slope < 0) & (zc < z0)))
            cap = (
                ok_rows[:, None]
                & (t_cap[:, None] >= t_in[None, col])
                & (t_cap[:, None] <= t_out[None, col])
                & ~hit
            )
            z_hit = np.where(hit, zt[None, :], np.where(cap, t_cap[:, None], np.inf))
            hit = (hit | cap) & (z_hit < depth[:, col])
            sub = depth[:, col]
            sub[hit] = z_hit[hit]
            depth[:, col] = sub
            lab = label[:, col]
            lab[hit] = p * 4 + (
                0
                if z0 >= (1.1 if sitting else 1.5)
                else 1
                if z1 > LEG_Z[bool(sitting)] + 0.01
                else 2
            )
            label[:, col] = lab
    rgb = _colour(label, np.asarray(depth, dtype=np.float64), shirts, rng)
    mm = np.where(np.isfinite(depth) & (depth <= DEPTH_MAX), depth * 1000.0, 0.0)
    mm[rng.random(mm.shape) < 0.01] = 0.0  # dropouts
    jump = np.zeros(mm.shape, dtype=bool)
    jump[:, 1:] = np.abs(np.diff(np.nan_to_num(depth, posinf=50.0), axis=1)) > 0.3
    mm[jump] = 0.0  # shadows at depth edges
    boxes = {}
    for p in np.flatnonzero(ahead):
        mask = (label >= p * 4) & (label < p * 4 + 4)
        n = int(mask.sum())
        if n >= 30:
            rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
            boxes[int(ids[p])] = (
                (int(cols[0]), int(rows[0]), int(cols[-1]) + 1, int(rows[-1]) + 1),
                n,
            )
    return Frame(rgb, np.clip(mm, 0, 65535).astype(np.uint16), boxes)


def _colour(
    label: npt.NDArray[np.int64],
    depth: FloatArray,
    shirts: FloatArray,
    rng: np.random.Generator,
) -> npt.NDArray[np.uint8]:
    hh, ww = label.shape
    rgb = np.zeros((hh, ww, 3))
    fixed = {-1: "wall", -2: "floor", -3: "ceiling", -4: "furniture", -5: "outside"}
    for code, name in fixed.items():
        rgb[label == code] = COLOURS[name]
    person = label >= 0
    pid, part = label[person] // 4, label[person] % 4
    colours = np.where(
        (part == 0)[:, None],
        COLOURS["skin"],
        np.where((part == 1)[:, None], shirts[pid], COLOURS["trousers"]),
    )
    rgb[person] = colours
    shade = np.clip(1.0 - 0.04 * np.nan_to_num(depth, posinf=12.0), 0.5, 1.0)
    rgb *= shade[..., None]
    rgb += rng.normal(0, 4.0, rgb.shape)
    return np.clip(rgb, 0, 255).astype(np.uint8)
