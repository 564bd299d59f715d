"""Simulated sensors: a 2-D laser and a leg-tracker-like people detector, by ray casting.

The laser (a :class:`~harstream.sim.regimes.Scanner`; the office's: 270 degrees, 0.5 degree
steps, 10 m, at 0.3 m height) sees walls, furniture and each person's two legs (circles of the
scanner's leg radius, swinging when walking), with range noise and dropouts; a seated person
marked ``hidden`` shows only the leg nearer the laser (the other behind a desk or chair). The
people detector (a :class:`~harstream.sim.regimes.Given`) reports people in its range, field of
view and line of sight, with noise and now and then a false detection. The camera is
:mod:`harstream.sim.camera` (re-exported here).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from harstream.observation import FloatArray
from harstream.sim.camera import CAMERA_OFFSET as CAMERA_OFFSET  # re-exported
from harstream.sim.camera import COLOURS as COLOURS
from harstream.sim.camera import DEPTH_MAX as DEPTH_MAX
from harstream.sim.camera import SITTING_PARTS as SITTING_PARTS
from harstream.sim.camera import STANDING_PARTS as STANDING_PARTS
from harstream.sim.camera import Frame as Frame
from harstream.sim.camera import Pinhole as Pinhole
from harstream.sim.camera import render as render
from harstream.sim.office import Office
from harstream.sim.raycast import _ray_circle_span as _ray_circle_span  # re-exported
from harstream.sim.raycast import _ray_circles, _ray_segments
from harstream.sim.raycast import legs as legs
from harstream.sim.regimes import LEGACY, Given, Scanner
from harstream.sim.world import ABSENT, SITTING

LASER_OFFSET = (0.2, 0.0, 0.3)  # base_link -> laser
LASER_BEAMS, LASER_FOV, LASER_MAX, LASER_MIN = 541, math.radians(270), 10.0, 0.05
LEG_RADIUS = 0.06
PEOPLE_RANGE, PEOPLE_FOUND, PEOPLE_FALSE = 6.0, 0.9, 0.03  # metres, probability, per message
OFFICE_SCANNER, OFFICE_GIVEN = LEGACY.scanner, LEGACY.given


def laser_scan(
    office: Office,
    pose: FloatArray,
    people_xy: FloatArray,
    heading: FloatArray,
    state: npt.NDArray[np.int8],
    t_s: float,
    rng: np.random.Generator,
    leg_radius: float | None = None,
    half_gap: float = 0.1,
    scanner: Scanner = OFFICE_SCANNER,
    hidden: npt.NDArray[np.bool_] | None = None,
) -> FloatArray:
    """(beams,) float32 ranges (inf = no return) from the base pose (x, y, yaw); ``hidden``
    (P,): seated people who show only the leg nearer the laser."""
    x, y, yaw = pose
    lx = x + LASER_OFFSET[0] * math.cos(yaw)
    ly = y + LASER_OFFSET[0] * math.sin(yaw)
    o = np.array([lx, ly])
    ang = yaw + scanner.angle_min + np.arange(scanner.beams) * scanner.increment
    d = np.column_stack([np.cos(ang), np.sin(ang)])
    segs = np.vstack([office.walls, office.furniture_segments])
    t = _ray_segments(o, d, segs).min(axis=1)
    centres = visible_legs(people_xy, heading, state, t_s, o, half_gap, hidden)
    ok = np.isfinite(centres).all(axis=1) & (np.hypot(*(centres - o).T) < scanner.range_max + 1)
    if ok.any():
        r_leg = scanner.leg_radius if leg_radius is None else leg_radius
        tc = _ray_circles(o, d, centres[ok], np.full(int(ok.sum()), r_leg))
        t = np.minimum(t, tc.min(axis=1))
    r = t + rng.normal(0, scanner.noise, len(t))
    r[(t > scanner.range_max) | (rng.random(len(t)) < scanner.dropout)] = np.inf
    return np.asarray(r, dtype=np.float32)


def visible_legs(
    people_xy: FloatArray,
    heading: FloatArray,
    state: npt.NDArray[np.int8],
    t_s: float,
    origin: FloatArray,
    half_gap: float = 0.1,
    hidden: npt.NDArray[np.bool_] | None = None,
) -> FloatArray:
    """(2 P, 2) leg centres as :func:`legs`, the far leg of a hidden seated person NaN."""
    centres = legs(people_xy, heading, state, t_s, half_gap)
    if hidden is not None and hidden.any():
        n = len(people_xy)
        far = np.hypot(*(centres[:n] - origin).T) > np.hypot(*(centres[n:] - origin).T)
        drop = np.flatnonzero(hidden & (state == SITTING))
        centres[np.where(far[drop], drop, drop + n)] = np.nan
    return centres


def to_laser(pose: FloatArray, xy: FloatArray) -> FloatArray:
    """(N, 2) world points in the laser frame of the base pose (x, y, yaw)."""
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    rel = xy - np.array([x + LASER_OFFSET[0] * c, y + LASER_OFFSET[0] * s])
    return np.column_stack([c * rel[:, 0] + s * rel[:, 1], -s * rel[:, 0] + c * rel[:, 1]])


def in_view(
    pose: FloatArray,
    people_xy: FloatArray,
    state: npt.NDArray[np.int8],
    scanner: Scanner = OFFICE_SCANNER,
) -> npt.NDArray[np.bool_]:
    """(P,) present people within the laser's range and field of view (seen or hidden)."""
    local = to_laser(pose, np.nan_to_num(people_xy, nan=1e9))
    dist = np.hypot(local[:, 0], local[:, 1])
    bearing = np.abs(np.arctan2(local[:, 1], local[:, 0]))
    near = (dist <= scanner.range_max) & (bearing <= scanner.fov / 2)
    return np.asarray((state != ABSENT) & near)


def beams_on_people(
    pose: FloatArray,
    ranges: FloatArray,
    people_xy: FloatArray,
    heading: FloatArray,
    state: npt.NDArray[np.int8],
    t_s: float,
    leg_radius: float | None = None,
    half_gap: float = 0.1,
    scanner: Scanner = OFFICE_SCANNER,
    hidden: npt.NDArray[np.bool_] | None = None,
) -> npt.NDArray[np.int64]:
    """(P,) how many returns of a scan from ``laser_scan`` fell on each person's better-seen
    leg (within the leg radius + 3 cm of its centre): the truth of who the laser saw."""
    n_people = len(people_xy)
    x, y, yaw = pose
    o = np.array([x + LASER_OFFSET[0] * math.cos(yaw), y + LASER_OFFSET[0] * math.sin(yaw)])
    centres = visible_legs(people_xy, heading, state, t_s, o, half_gap, hidden)
    r_leg = scanner.leg_radius if leg_radius is None else leg_radius
    # a leg beyond every return (ranges stop at range_max, noise is centimetres) has none on it
    reach = scanner.range_max + r_leg + 1.0
    ok = np.isfinite(centres).all(axis=1) & (np.hypot(*(centres - o).T) < reach)
    out = np.zeros(n_people, np.int64)
    r = np.asarray(ranges, np.float64)
    hit = np.isfinite(r)
    if not ok.any() or not hit.any():
        return out
    ang = scanner.angles()
    pts = np.column_stack([r[hit] * np.cos(ang[hit]), r[hit] * np.sin(ang[hit])])
    local = to_laser(pose, centres[ok])
    d = np.hypot(*(pts[None, :, :] - local[:, None, :]).transpose(2, 0, 1))
    on = (d <= r_leg + 0.03).sum(axis=1)
    np.maximum.at(out, np.flatnonzero(ok) % n_people, on)
    return out


def people_seen(
    office: Office,
    pose: FloatArray,
    people_xy: FloatArray,
    state: npt.NDArray[np.int8],
    rng: np.random.Generator,
    reach: float | None = None,
    given: Given = OFFICE_GIVEN,
) -> FloatArray:
    """(N, 2) people a leg_tracker-like detector reports, in base_link: present people within
    ``reach`` (default: the detector's range) of the laser, inside the detector's field of view
    and in line of sight, each found with its probability, with its noise; now and then (its
    false rate per message) a false detection somewhere in view."""
    reach = given.range_m if reach is None else reach
    half = given.fov / 2
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    o = np.array([x + LASER_OFFSET[0] * c, y + LASER_OFFSET[0] * s])
    present = (state != ABSENT) & np.isfinite(people_xy).all(axis=1)
    rel = people_xy[present] - o
    dist = np.hypot(rel[:, 0], rel[:, 1])
    bearing = (np.arctan2(rel[:, 1], rel[:, 0]) - yaw + math.pi) % (2 * math.pi) - math.pi
    cand = (dist > 0.2) & (dist <= reach) & (np.abs(bearing) <= half)
    found = people_xy[present][cand]
    if len(found):
        segs = np.vstack([office.walls, office.furniture_segments])
        d = found - o
        t = _ray_segments(o, d, segs).min(axis=1) if len(segs) else np.full(len(d), np.inf)
        found = found[(t >= 1.0) & (rng.random(len(found)) < given.found)]
    found = found + rng.normal(0, given.noise, found.shape)
    if rng.random() < given.false_rate:  # clutter somewhere in front of the first wall
        a = yaw + rng.uniform(-half, half)
        u = np.array([[math.cos(a), math.sin(a)]])
        segs = np.vstack([office.walls, office.furniture_segments])
        wall = float(_ray_segments(o, u, segs).min()) if len(segs) else np.inf
        r = min(rng.uniform(0.5, reach), wall - 0.1)
        if r > 0.3:
            found = np.vstack([found, o + r * u[0]])
    rel = found - np.array([x, y])
    return np.column_stack([c * rel[:, 0] + s * rel[:, 1], -s * rel[:, 0] + c * rel[:, 1]])
