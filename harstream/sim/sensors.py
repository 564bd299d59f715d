"""Simulated sensors: a 2-D laser and a registered RGB-D camera, by vectorised ray casting.

Laser: 270 degrees, 0.5 degree steps, 10 m, at 0.3 m height: it sees walls, furniture and each
person's two legs (circles of ~6 cm radius, swinging when walking); 1 cm noise, a few dropouts.

Camera: a pinhole looking straight ahead. Everything the scene holds is vertical (walls from floor
to ceiling, furniture boxes, people built from stacked cylinders: legs, torso, shoulders, neck,
head), so each image column is one horizontal ray cast against circles and segments, and each
pixel only checks the height at which its ray meets them. Depth is the optical-axis distance,
written as 16UC1 millimetres with zero holes (out of range, dropouts, shadows at depth edges).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from harstream.observation import FloatArray
from harstream.sim.office import WALL_HEIGHT, Office
from harstream.sim.world import ABSENT, SITTING, WALKING

LASER_OFFSET = (0.2, 0.0, 0.3)  # base_link -> laser
CAMERA_OFFSET = (0.1, 0.0, 1.25)  # base_link -> camera (optical axis forward, no pitch)
LASER_BEAMS, LASER_FOV, LASER_MAX, LASER_MIN = 541, math.radians(270), 10.0, 0.05
LEG_RADIUS = 0.06
DEPTH_MAX = 9.0
PEOPLE_RANGE, PEOPLE_FOUND, PEOPLE_FALSE = 6.0, 0.9, 0.03  # metres, probability, per message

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


def _ray_segments(o: FloatArray, d: FloatArray, segs: FloatArray) -> FloatArray:
    """(R, S) ray parameter t where rays o + t d (d (R, 2)) meet segments; inf where not."""
    if len(segs) == 0:
        return np.full((len(d), 0), np.inf)
    p0, e = segs[:, :2], segs[:, 2:] - segs[:, :2]
    w = p0 - o
    denom = d[:, 0, None] * e[None, :, 1] - d[:, 1, None] * e[None, :, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[None, :, 0] * e[None, :, 1] - w[None, :, 1] * e[None, :, 0]) / denom
        u = (w[None, :, 0] * d[:, 1, None] - w[None, :, 1] * d[:, 0, None]) / denom
    ok = np.isfinite(t) & (t > 1e-6) & (u >= 0) & (u <= 1)
    return np.where(ok, t, np.inf)


def _ray_circles(
    o: FloatArray, d: FloatArray, centres: FloatArray, radii: FloatArray
) -> FloatArray:
    """(R, C) first ray parameter where rays o + t d meet circles; inf where not."""
    if len(centres) == 0:
        return np.full((len(d), 0), np.inf)
    oc = o - centres  # (C, 2)
    a = (d * d).sum(axis=1)[:, None]
    b = 2 * (d[:, None, 0] * oc[None, :, 0] + d[:, None, 1] * oc[None, :, 1])
    c = (oc * oc).sum(axis=1)[None, :] - radii[None, :] ** 2
    disc = b * b - 4 * a * c
    with np.errstate(invalid="ignore"):
        t = (-b - np.sqrt(disc)) / (2 * a)
    return np.where((disc >= 0) & (t > 1e-6), t, np.inf)


def _ray_circle_span(
    o: FloatArray, d: FloatArray, centre: FloatArray, r: float
) -> tuple[FloatArray, FloatArray]:
    """(R,) entry and exit ray parameters of rays o + t d through one circle (NaN where a ray
    misses it or the circle is behind)."""
    oc = o - centre
    a = (d * d).sum(axis=1)
    b = 2 * (d @ oc)
    c = float(oc @ oc) - r * r
    disc = b * b - 4 * a * c
    with np.errstate(invalid="ignore"):
        root = np.sqrt(disc)
        t_in = (-b - root) / (2 * a)
        t_out = (-b + root) / (2 * a)
    miss = ~(disc >= 0) | (t_in <= 1e-6)
    t_in[miss] = np.nan
    t_out[miss] = np.nan
    return t_in, t_out


def legs(
    xy: FloatArray,
    heading: FloatArray,
    state: npt.NDArray[np.int8],
    t_s: float,
    half_gap: float = 0.1,
) -> FloatArray:
    """(2 P, 2) leg centres of present people (NaN for absent ones), ``half_gap`` metres either
    side of the person's centre."""
    n = np.column_stack([-np.sin(heading), np.cos(heading)])
    f = np.column_stack([np.cos(heading), np.sin(heading)])
    swing = np.where(
        state == WALKING, 0.18 * np.sin(2 * np.pi * 1.8 * t_s + np.arange(len(xy))), 0.0
    )
    left = xy + half_gap * n + swing[:, None] * f
    right = xy - half_gap * n - swing[:, None] * f
    out = np.concatenate([left, right])
    out[np.tile(state == ABSENT, 2)] = np.nan
    return out


def laser_scan(
    office: Office,
    pose: FloatArray,
    people_xy: FloatArray,
    heading: FloatArray,
    state: npt.NDArray[np.int8],
    t_s: float,
    rng: np.random.Generator,
    leg_radius: float = LEG_RADIUS,
    half_gap: float = 0.1,
) -> FloatArray:
    """(LASER_BEAMS,) float32 ranges (inf = no return) from the base pose (x, y, yaw)."""
    x, y, yaw = pose
    lx = x + LASER_OFFSET[0] * math.cos(yaw)
    ly = y + LASER_OFFSET[0] * math.sin(yaw)
    o = np.array([lx, ly])
    ang = yaw - LASER_FOV / 2 + np.arange(LASER_BEAMS) * (LASER_FOV / (LASER_BEAMS - 1))
    d = np.column_stack([np.cos(ang), np.sin(ang)])
    segs = np.vstack([office.walls, office.furniture_segments])
    t = _ray_segments(o, d, segs).min(axis=1)
    centres = legs(people_xy, heading, state, t_s, half_gap)
    ok = np.isfinite(centres).all(axis=1) & (np.hypot(*(centres - o).T) < LASER_MAX + 1)
    if ok.any():
        tc = _ray_circles(o, d, centres[ok], np.full(int(ok.sum()), leg_radius))
        t = np.minimum(t, tc.min(axis=1))
    r = t + rng.normal(0, 0.01, len(t))
    r[(t > LASER_MAX) | (rng.random(len(t)) < 0.005)] = np.inf
    return np.asarray(r, dtype=np.float32)


def to_laser(pose: FloatArray, xy: FloatArray) -> FloatArray:
    """(N, 2) world points in the laser frame of the base pose (x, y, yaw)."""
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    rel = xy - np.array([x + LASER_OFFSET[0] * c, y + LASER_OFFSET[0] * s])
    return np.column_stack([c * rel[:, 0] + s * rel[:, 1], -s * rel[:, 0] + c * rel[:, 1]])


def in_view(
    pose: FloatArray, people_xy: FloatArray, state: npt.NDArray[np.int8]
) -> npt.NDArray[np.bool_]:
    """(P,) present people within the laser's range and field of view (seen or hidden)."""
    local = to_laser(pose, np.nan_to_num(people_xy, nan=1e9))
    dist = np.hypot(local[:, 0], local[:, 1])
    bearing = np.abs(np.arctan2(local[:, 1], local[:, 0]))
    return np.asarray((state != ABSENT) & (dist <= LASER_MAX) & (bearing <= LASER_FOV / 2))


def beams_on_people(
    pose: FloatArray,
    ranges: FloatArray,
    people_xy: FloatArray,
    heading: FloatArray,
    state: npt.NDArray[np.int8],
    t_s: float,
    leg_radius: float = LEG_RADIUS,
    half_gap: float = 0.1,
) -> npt.NDArray[np.int64]:
    """(P,) how many returns of a scan from ``laser_scan`` fell on each person's better-seen
    leg (within the leg radius + 3 cm of its centre): the truth of who the laser saw."""
    n_people = len(people_xy)
    centres = legs(people_xy, heading, state, t_s, half_gap)
    ok = np.isfinite(centres).all(axis=1)
    out = np.zeros(n_people, np.int64)
    r = np.asarray(ranges, np.float64)
    hit = np.isfinite(r)
    if not ok.any() or not hit.any():
        return out
    ang = -LASER_FOV / 2 + np.arange(LASER_BEAMS) * (LASER_FOV / (LASER_BEAMS - 1))
    pts = np.column_stack([r[hit] * np.cos(ang[hit]), r[hit] * np.sin(ang[hit])])
    local = to_laser(pose, centres[ok])
    d = np.hypot(*(pts[None, :, :] - local[:, None, :]).transpose(2, 0, 1))
    on = (d <= leg_radius + 0.03).sum(axis=1)
    np.maximum.at(out, np.flatnonzero(ok) % n_people, on)
    return out


def people_seen(
    office: Office,
    pose: FloatArray,
    people_xy: FloatArray,
    state: npt.NDArray[np.int8],
    rng: np.random.Generator,
    reach: float = PEOPLE_RANGE,
) -> FloatArray:
    """(N, 2) people a leg_tracker-like detector reports, in base_link: present people within
    ``reach`` of the laser, inside its field of view and in line of sight, each found with
    probability PEOPLE_FOUND, 5 cm noise; now and then a false detection somewhere in view."""
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    o = np.array([x + LASER_OFFSET[0] * c, y + LASER_OFFSET[0] * s])
    present = (state != ABSENT) & np.isfinite(people_xy).all(axis=1)
    rel = people_xy[present] - o
    dist = np.hypot(rel[:, 0], rel[:, 1])
    bearing = (np.arctan2(rel[:, 1], rel[:, 0]) - yaw + math.pi) % (2 * math.pi) - math.pi
    cand = (dist > 0.2) & (dist <= reach) & (np.abs(bearing) <= LASER_FOV / 2)
    found = people_xy[present][cand]
    if len(found):
        segs = np.vstack([office.walls, office.furniture_segments])
        d = found - o
        t = _ray_segments(o, d, segs).min(axis=1) if len(segs) else np.full(len(d), np.inf)
        found = found[(t >= 1.0) & (rng.random(len(found)) < PEOPLE_FOUND)]
    found = found + rng.normal(0, 0.05, found.shape)
    if rng.random() < PEOPLE_FALSE:  # clutter somewhere in front of the first wall
        a = yaw + rng.uniform(-LASER_FOV / 2, LASER_FOV / 2)
        u = np.array([[math.cos(a), math.sin(a)]])
        segs = np.vstack([office.walls, office.furniture_segments])
        wall = float(_ray_segments(o, u, segs).min()) if len(segs) else np.inf
        r = min(rng.uniform(0.5, reach), wall - 0.1)
        if r > 0.3:
            found = np.vstack([found, o + r * u[0]])
    rel = found - np.array([x, y])
    return np.column_stack([c * rel[:, 0] + s * rel[:, 1], -s * rel[:, 0] + c * rel[:, 1]])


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
