"""Marked places and what the robot could know about them: the truth a HAR is scored against.

A place is where people stay (a desk's seat, the seats round a kitchen table, a counter, a
sofa) marked by a polygon, or a passing area (the corridor). From the simulated world we count,
every half second, whether the robot's laser could see a place (within ``VIEW_RANGE``, inside
its 270-degree field of view, no wall or furniture in between) and whether someone was staying
there. A place is **must-find** when someone was there at least ``MUST_RATE`` of the time it
was seen and for at least ``MUST_SEEN_S`` seconds of it: a place the robot could not have known
about (never looked, or nobody there when it looked) is not held against a method.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from harstream.geometry.polygon import rectangle
from harstream.observation import FloatArray
from harstream.sim.layout import PLACE_SIZE, Layout
from harstream.sim.office import CORRIDOR, DESKS, KITCHEN_SEATS, Office
from harstream.sim.sensors import LASER_FOV, LASER_OFFSET
from harstream.sim.world import DT, SITTING, STANDING, World

VIEW_RANGE = 5.0  # metres: the range positions are kept at (the pre-processing default)
MUST_RATE = 0.3  # share of the seen time someone was there
MUST_SEEN_S = 60.0  # seconds someone was seen there
NEAR = 0.5  # metres: a staying person this close to a seat is there
STRIDE = 10  # world steps between checks (0.5 s)
USED_S = MUST_SEEN_S / 2  # a table's seat counts as used once seen taken this long


@dataclass(frozen=True)
class Place:
    """A marked place: name, kind (``har`` or ``passing``), polygon (K, 2) and anchors (A, 2),
    the seats or spots people stay at (none for passing areas). ``fit``: the polygon becomes
    the box round the seats the robot saw taken for USED_S or more (a table where only some
    seats were used)."""

    name: str
    kind: str
    polygon: FloatArray
    anchors: FloatArray
    fit: bool = False


def office_places() -> list[Place]:
    """The fixed office's places: its desks, the kitchen table, the corridor."""
    out = [
        Place(d.name, "har", rectangle(*d.seat, PLACE_SIZE, PLACE_SIZE), np.array([d.seat]))
        for d in DESKS
    ]
    out.append(Place("kitchen", "har", rectangle(25.0, 4.0, 3.2, 3.2), np.array(KITCHEN_SEATS)))
    x0, y0, x1, y1 = CORRIDOR
    out.append(_passing(x0, y0, x1, y1))
    return out


def layout_places(layout: Layout) -> list[Place]:
    """A random floor's places: desks, the kitchen table, the counter, the sofa, the corridor."""
    out = [
        Place(d.name, "har", rectangle(*d.seat, PLACE_SIZE, PLACE_SIZE), np.array([d.seat]))
        for d in layout.desks
    ]
    if layout.kitchen_seats:
        seats = np.array(layout.kitchen_seats)
        out.append(Place("kitchen table", "har", _box(seats), seats, fit=True))
    if layout.counter is not None:
        spot = layout.counter
        out.append(
            Place("counter", "har", rectangle(*spot, PLACE_SIZE, PLACE_SIZE), np.array([spot]))
        )
    if layout.sofa is not None:
        seats = np.array(layout.sofa_seats)
        out.append(Place("sofa", "har", _box(seats), seats, fit=True))
    out.append(_passing(*layout.corridor))
    return out


def _passing(x0: float, y0: float, x1: float, y1: float) -> Place:
    poly = rectangle((x0 + x1) / 2, (y0 + y1) / 2, x1 - x0, y1 - y0)
    return Place("corridor", "passing", poly, np.empty((0, 2)))


def _box(seats: FloatArray) -> FloatArray:
    """The rectangle round these seats, PLACE_SIZE / 2 beyond each."""
    lo, hi = seats.min(axis=0) - PLACE_SIZE / 2, seats.max(axis=0) + PLACE_SIZE / 2
    return rectangle(*((lo + hi) / 2), *(hi - lo))


def place_truth(world: World, office: Office, places: list[Place]) -> list[dict[str, Any]]:
    """Per place: seconds the laser could see it, seconds someone staying there was seen, the
    true rate, must-find, and (for several anchors) the polygon round the seats used."""
    k = np.arange(0, len(world.t_ns), STRIDE)
    pose = world.robot[k]
    origin = pose[:, :2] + LASER_OFFSET[0] * np.column_stack(
        [np.cos(pose[:, 2]), np.sin(pose[:, 2])]
    )
    segs = np.vstack([office.walls, office.furniture_segments])
    xy = (
        np.stack([p.xy[k] for p in world.people], axis=1)
        if world.people
        else np.zeros((len(k), 0, 2))
    )
    staying = (
        np.stack([np.isin(p.state[k], (SITTING, STANDING)) for p in world.people], axis=1)
        if world.people
        else np.zeros((len(k), 0), bool)
    )
    step = STRIDE * DT
    out: list[dict[str, Any]] = []
    for place in places:
        entry: dict[str, Any] = {
            "name": place.name,
            "kind": place.kind,
            "polygon": place.polygon.round(3).tolist(),
        }
        if place.kind != "har":
            out.append(entry)
            continue
        seen = np.zeros((len(k), len(place.anchors)), bool)
        there = np.zeros_like(seen)
        for a, anchor in enumerate(place.anchors):
            seen[:, a] = _visible(origin, pose[:, 2], anchor, segs)
            with np.errstate(invalid="ignore"):
                near = np.hypot(*(xy - anchor).transpose(2, 0, 1)) <= NEAR
            there[:, a] = (near & staying).any(axis=1)
        observed = float(seen.any(axis=1).sum() * step)
        occupied = float((seen & there).any(axis=1).sum() * step)
        rate = occupied / observed if observed > 0 else 0.0
        used = (seen & there).sum(axis=0) * step >= USED_S
        if place.fit and used.any():
            entry["polygon"] = _box(place.anchors[used]).round(3).tolist()
        entry.update(
            observed_s=round(observed, 1),
            occupied_s=round(occupied, 1),
            true_rate=round(rate, 4),
            must_find=bool(rate >= MUST_RATE and occupied >= MUST_SEEN_S),
        )
        out.append(entry)
    return out


def _visible(origin: FloatArray, yaw: FloatArray, target: FloatArray, segs: FloatArray) -> Any:
    """(T,) the laser at ``origin`` (T, 2) with heading ``yaw`` sees ``target``: in range, in
    its field of view, and no segment crosses the line of sight."""
    d = target - origin
    dist = np.hypot(d[:, 0], d[:, 1])
    bearing = (np.arctan2(d[:, 1], d[:, 0]) - yaw + math.pi) % (2 * math.pi) - math.pi
    ok = (dist <= VIEW_RANGE) & (np.abs(bearing) <= LASER_FOV / 2)
    if not ok.any() or len(segs) == 0:
        return ok
    p0, e = segs[:, :2], segs[:, 2:] - segs[:, :2]
    o = origin[ok]
    r = d[ok]
    w = p0[None, :, :] - o[:, None, :]
    denom = r[:, None, 0] * e[None, :, 1] - r[:, None, 1] * e[None, :, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[..., 0] * e[None, :, 1] - w[..., 1] * e[None, :, 0]) / denom
        u = (w[..., 0] * r[:, None, 1] - w[..., 1] * r[:, None, 0]) / denom
    blocked = (np.isfinite(t) & (t > 1e-6) & (t < 1 - 1e-6) & (u >= 0) & (u <= 1)).any(axis=1)
    out = ok.copy()
    out[np.flatnonzero(ok)[blocked]] = False
    return out
