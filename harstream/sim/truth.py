"""Marked places and what the robot could know about them: the truth a HAR is scored against.

A place is where people stay (a desk's seat, the seats round a kitchen table, a counter, a
sofa) marked by a polygon, or a passing area (the corridor). From the simulated world we count,
every half second, whether a sensor could see a place (within its reach and field of view, no
wall or furniture in between) and whether someone was staying there (seated, or standing at a
counter or in a queue). A place is **must-find** when someone was there at least ``MUST_RATE``
of the time it was seen and for at least ``MUST_SEEN_S`` seconds of it: a place the robot could
not have known about (never looked, or nobody there when it looked) is not held against a
method. On a random floor the sensors are the ones drawn (:mod:`harstream.sim.regimes`): the
laser's reach is its range_max or the distance at which a leg still gets ``MIN_LEG_BEAMS``
returns, whichever is shorter, the given detector's its range; each has its own field of view,
and the truth holds a must-find per source. The fixed office keeps its rule: one reach of
``VIEW_RANGE`` (the pre-processing default) and 270 degrees, and ``OFFICE_MUST_SEEN_S``.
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

VIEW_RANGE = 5.0  # metres: the office's reach (the pre-processing default)
MUST_RATE = 0.3  # share of the seen time someone was there
MUST_SEEN_S = 30.0  # seconds someone was seen there (random floors)
OFFICE_MUST_SEEN_S = 60.0  # ... on the fixed office (as it always was)
NEAR = 0.5  # metres: a staying person this close to a seat is there
STRIDE = 10  # world steps between checks (0.5 s)


@dataclass(frozen=True)
class Reach:
    """What a sensor can see: how far (m) and its field of view (rad), from the laser's origin,
    in line of sight."""

    range_m: float
    fov: float


OFFICE_REACH = {"laser": Reach(VIEW_RANGE, LASER_FOV)}


@dataclass(frozen=True)
class Place:
    """A marked place: name, kind (``har`` or ``passing``), polygon (K, 2) and anchors (A, 2),
    the seats or spots people stay at (none for passing areas). ``fit``: the polygon becomes
    the box round the seats the robot saw taken for half the must-find time or more (a table
    where only some seats were used)."""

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


def layout_places(
    layout: Layout,
    queue: list[tuple[float, float]] | None = None,
    world: World | None = None,
) -> list[Place]:
    """A random floor's places: desks, the kitchen table, the counter, the sofa, the queue at
    the stop (``queue``: its slots, fixed-observer floors), where the corridor's standing groups
    of ``world`` gathered, the corridor (last: a HAR in the queue's or a group's place, which lie
    in the corridor, is theirs)."""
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
    if queue:
        slots = np.array(queue)
        out.append(Place("queue", "har", _box(slots), slots, fit=True))
    if world is not None:
        out += gatherings(world)
    out.append(_passing(*layout.corridor))
    return out


def gatherings(world: World) -> list[Place]:
    """Where the corridor's standing groups stood (kind ``gathering``: people stayed there for
    20-120 s, once; a HAR there is neither a place to find nor a transit HAR). One place per
    group: the box round its members' standing spots, PLACE_SIZE / 2 beyond them."""
    spots: list[tuple[int, float, float]] = []  # (first standing step, x, y) per member
    for p in world.people:
        if p.kind != "group":
            continue
        k = np.flatnonzero(p.state == STANDING)
        if len(k):
            spots.append((int(k[0]), float(p.xy[k[0], 0]), float(p.xy[k[0], 1])))
    out: list[Place] = []
    members: list[list[tuple[int, float, float]]] = []
    for spot in sorted(spots):  # a group: members standing within 2 m of its first one
        for g in members:
            if math.hypot(spot[1] - g[0][1], spot[2] - g[0][2]) < 2.0:
                g.append(spot)
                break
        else:
            members.append([spot])
    for n, g in enumerate(members, 1):
        at = np.array([(x, y) for _, x, y in g])
        out.append(Place(f"group {n}", "gathering", _box(at), at))
    return out


def _passing(x0: float, y0: float, x1: float, y1: float) -> Place:
    poly = rectangle((x0 + x1) / 2, (y0 + y1) / 2, x1 - x0, y1 - y0)
    return Place("corridor", "passing", poly, np.empty((0, 2)))


def _box(seats: FloatArray) -> FloatArray:
    """The rectangle round these seats, PLACE_SIZE / 2 beyond each."""
    lo, hi = seats.min(axis=0) - PLACE_SIZE / 2, seats.max(axis=0) + PLACE_SIZE / 2
    return rectangle(*((lo + hi) / 2), *(hi - lo))


def place_truth(
    world: World,
    office: Office,
    places: list[Place],
    reaches: dict[str, Reach] | None = None,
    must_seen_s: float | None = None,
) -> list[dict[str, Any]]:
    """Per place: seconds the sensor could see it, seconds someone staying there was seen, the
    true rate, must-find, and (for several anchors) the polygon round the seats used (seen
    taken for half ``must_seen_s`` by any sensor). ``reaches``: per source (the first one's
    figures are the place's own; with several, ``by_source`` holds each); default the office's
    rule."""
    if reaches is None:
        reaches = OFFICE_REACH
        must_seen_s = OFFICE_MUST_SEEN_S if must_seen_s is None else must_seen_s
    must_seen_s = MUST_SEEN_S if must_seen_s is None else must_seen_s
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
        there = np.zeros((len(k), len(place.anchors)), bool)
        for a, anchor in enumerate(place.anchors):
            with np.errstate(invalid="ignore"):
                near = np.hypot(*(xy - anchor).transpose(2, 0, 1)) <= NEAR
            there[:, a] = (near & staying).any(axis=1)
        figures = {}
        used = np.zeros(len(place.anchors), bool)
        for source, reach in reaches.items():
            seen = np.zeros_like(there)
            for a, anchor in enumerate(place.anchors):
                seen[:, a] = _visible(origin, pose[:, 2], anchor, segs, reach)
            observed = float(seen.any(axis=1).sum() * step)
            occupied = float((seen & there).any(axis=1).sum() * step)
            rate = occupied / observed if observed > 0 else 0.0
            used |= (seen & there).sum(axis=0) * step >= must_seen_s / 2
            figures[source] = {
                "observed_s": round(observed, 1),
                "occupied_s": round(occupied, 1),
                "true_rate": round(rate, 4),
                "must_find": bool(rate >= MUST_RATE and occupied >= must_seen_s),
            }
        if place.fit and used.any():
            entry["polygon"] = _box(place.anchors[used]).round(3).tolist()
        entry.update(next(iter(figures.values())))
        if len(figures) > 1:
            entry["by_source"] = figures
        out.append(entry)
    return out


def _visible(
    origin: FloatArray, yaw: FloatArray, target: FloatArray, segs: FloatArray, reach: Reach
) -> Any:
    """(T,) a sensor at ``origin`` (T, 2) with heading ``yaw`` sees ``target``: within its
    reach, in its field of view, and no segment crosses the line of sight."""
    d = target - origin
    dist = np.hypot(d[:, 0], d[:, 1])
    bearing = (np.arctan2(d[:, 1], d[:, 0]) - yaw + math.pi) % (2 * math.pi) - math.pi
    ok = (dist <= reach.range_m) & (np.abs(bearing) <= reach.fov / 2)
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


def places_note(reaches: dict[str, Reach] | None) -> str:
    """What must_find means in this truth file."""
    if reaches is None:
        return (
            f"must_find: someone staying there at least {MUST_RATE:g} of the time the laser "
            f"could see it ({VIEW_RANGE:g} m, 270 degrees, line of sight) and for at least "
            f"{OFFICE_MUST_SEEN_S:g} s of it"
        )
    laser, given = reaches["laser"], reaches["positions"]
    return (
        f"must_find: someone staying there (seated, or standing at a counter or in a queue) at "
        f"least {MUST_RATE:g} of the time the sensor could see it and for at least "
        f"{MUST_SEEN_S:g} s of it; the place's own figures are the laser's (reach "
        f"{laser.range_m:.2f} m: its range_max or where a leg still gets 3 returns, "
        f"{math.degrees(laser.fov):.0f} degrees, line of sight), by_source holds the given "
        f"positions' too ({given.range_m:g} m, {math.degrees(given.fov):.0f} degrees)"
    )


def tracks(world: World, start_ns: int, stride: int) -> dict[str, Any]:
    """The truth file's ``people`` (id, kind, how they sit, track every ``stride`` steps:
    t_ns, x, y, state while present) and ``robot`` (t_ns, x, y, yaw)."""
    n = len(world.t_ns)
    return {
        "people": [
            {
                "id": p.id,
                "kind": p.kind,
                **({"seated": p.seated, "hidden": p.hidden} if p.seated else {}),
                "track": [
                    [
                        start_ns + int(world.t_ns[k]),
                        round(float(p.xy[k, 0]), 3),
                        round(float(p.xy[k, 1]), 3),
                        int(p.state[k]),
                    ]
                    for k in range(0, n, stride)
                    if p.state[k] != 0
                ],
            }
            for p in world.people
        ],
        "robot": [
            [start_ns + int(world.t_ns[k]), *(round(float(v), 4) for v in world.robot[k])]
            for k in range(0, n, stride)
        ],
    }
