"""Random office floors (``harstream simulate --layout random``): rooms, doors, desks, kitchens.

A floor is a corridor 2 m wide running west to east with a row of rooms on either side. Every
room has a 1.2 m door on the corridor and is an office (1-3 desks against its walls), a kitchen
(a table with four seats and a counter to stand at), a lounge (a sofa) or a store room (nobody
stays there). Some floors have a glass wall onto a street. Desks' seats are at least
``MIN_SEAT_GAP`` apart, so that no two marked places overlap. Everything is deterministic by seed.

The marked places (the truth a HAR is scored against) are 1.6 m squares around each seat or
standing spot; a kitchen table's place spans the seats people used (see :mod:`harstream.sim.truth`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import pairwise

import numpy as np

from harstream.geometry.occupancy import OccupancyMap
from harstream.observation import FloatArray
from harstream.sim.office import DOOR_HALF, Desk, Office

CORRIDOR_WIDTH = 2.0
MIN_SEAT_GAP = 2.6  # metres between any two seats / standing spots of different places
PLACE_SIZE = 1.6  # side of a marked place around a seat
SEAT_OFFSET = 0.95  # seat centre from the desk centre, towards the room
MIN_ROOM = 5.0  # narrowest room of the north row
SOFA_SPREAD = 0.8  # metres between the sofa's seats


@dataclass(frozen=True)
class Room:
    """A room: name, kind, (x0, y0, x1, y1) rectangle and door (centre x, corridor wall y,
    a point 1.5 m inside the room on the door's axis)."""

    name: str
    kind: str
    rect: tuple[float, float, float, float]
    door_x: float
    wall_y: float
    inner_y: float

    @property
    def south(self) -> bool:
        """True when the room lies south of the corridor."""
        return self.rect[1] < self.wall_y - 0.1


@dataclass(frozen=True)
class Layout:
    """A floor: walls and furniture (``office``), rooms, corridor, where people sit and stand.

    Attributes:
        office: sensor-visible walls and furniture boxes.
        width, depth: the floor's extent (metres, from the origin).
        corridor: (x0, y0, x1, y1).
        rooms: every room, west to east, south row first.
        desks: workers' desks (each with its seat).
        kitchen_seats: seats round the kitchen table (empty without a kitchen).
        counter: where people stand at the kitchen counter, or None.
        sofa: the lounge's sofa (its seat is where people sit), or None.
        window: a glass segment of the outer wall ((x0, y0), (x1, y1)), or None.
        street_y: the street's y beyond the window (None without a window).
    """

    office: Office
    width: float
    depth: float
    corridor: tuple[float, float, float, float]
    rooms: tuple[Room, ...]
    desks: tuple[Desk, ...]
    kitchen_seats: tuple[tuple[float, float], ...]
    counter: tuple[float, float] | None
    sofa: Desk | None
    window: tuple[tuple[float, float], tuple[float, float]] | None
    street_y: float | None

    @property
    def corridor_y(self) -> float:
        """The corridor's centre line."""
        return 0.5 * (self.corridor[1] + self.corridor[3])

    @property
    def sofa_seats(self) -> tuple[tuple[float, float], ...]:
        """Where people sit on the sofa: its left, middle and right (empty without one)."""
        if self.sofa is None:
            return ()
        x, y = self.sofa.seat
        return ((x - SOFA_SPREAD, y), (x, y), (x + SOFA_SPREAD, y))

    def room_of(self, p: tuple[float, float]) -> Room | None:
        """The room holding a point (None in the corridor or outside)."""
        x, y = p
        for r in self.rooms:
            x0, y0, x1, y1 = r.rect
            if x0 <= x <= x1 and y0 <= y <= y1:
                return r
        return None

    def route(self, a: tuple[float, float], b: tuple[float, float]) -> list[tuple[float, float]]:
        """Waypoints from a to b through the doors and along the corridor."""
        ra, rb = self.room_of(a), self.room_of(b)
        if ra is not None and ra == rb:
            return [a, b]
        cy = self.corridor_y
        pts = [a]
        if ra is not None:
            pts += [(ra.door_x, ra.inner_y), (ra.door_x, cy)]
        elif abs(a[1] - cy) > 1e-9:
            pts.append((a[0], cy))
        if rb is not None:
            pts += [(rb.door_x, cy), (rb.door_x, rb.inner_y)]
        elif abs(b[1] - cy) > 1e-9:
            pts.append((b[0], cy))
        return [*pts, b]

    def occupancy(self) -> OccupancyMap:
        """The OccupancyGrid a mapping run would produce (the window marked as a wall)."""
        return self.office.occupancy(width=self.width, depth=self.depth, window=self.window)


def random_layout(seed: int) -> Layout:
    """A random floor: 2-4 rooms south of the corridor, 2-4 north, one kitchen, maybe a lounge
    and a store room, the rest offices; a street window on about half the floors."""
    rng = np.random.default_rng([seed, 7001])
    n_south = int(rng.integers(2, 5))
    widths = rng.uniform(6.0, 10.0, n_south)
    width = float(widths.sum())
    n_north = int(rng.integers(2, min(4, int(width // MIN_ROOM)) + 1))
    north_widths = MIN_ROOM + rng.dirichlet(np.ones(n_north)) * (width - MIN_ROOM * n_north)
    south_depth, north_depth = float(rng.uniform(6.0, 9.0)), float(rng.uniform(6.0, 9.0))
    y_c0 = south_depth
    y_c1 = south_depth + CORRIDOR_WIDTH
    depth = y_c1 + north_depth
    south_edges = np.r_[0.0, np.cumsum(widths)]
    north_edges = np.r_[0.0, np.cumsum(north_widths)]
    north_edges[-1] = width
    spans = [("S", a, b) for a, b in pairwise(south_edges.tolist())]
    spans += [("N", a, b) for a, b in pairwise(north_edges.tolist())]
    kinds = ["office"] * len(spans)
    order = rng.permutation(len(spans))
    kinds[order[0]] = "kitchen"
    if len(spans) > 3 and rng.random() < 0.6:
        kinds[order[1]] = "lounge"
    if len(spans) > 4 and rng.random() < 0.5:
        kinds[order[2]] = "store"
    rooms: list[Room] = []
    for k, ((row, x0, x1), kind) in enumerate(zip(spans, kinds, strict=True)):
        door_x = float(rng.uniform(x0 + 1.3, x1 - 1.3))
        if row == "S":
            rect, wall_y, inner = (x0, 0.0, x1, y_c0), y_c0, y_c0 - 1.5
        else:
            rect, wall_y, inner = (x0, y_c1, x1, depth), y_c1, y_c1 + 1.5
        rooms.append(Room(f"{row}{k + 1}", kind, rect, door_x, wall_y, inner))

    furniture: list[Desk] = []
    desks: list[Desk] = []
    spots: list[tuple[float, float]] = []  # every seat / standing spot so far
    kitchen_seats: tuple[tuple[float, float], ...] = ()
    counter = None
    sofa = None
    for room in rooms:
        if room.kind == "office":
            for desk in _desks(room, rng, spots, int(rng.integers(1, 4))):
                furniture.append(desk)
                desks.append(desk)
                spots.append(desk.seat)
        elif room.kind == "kitchen":
            table, seats, bench = _kitchen(room, rng)
            furniture += [table, bench]
            kitchen_seats = seats
            counter = bench.seat
            spots += [*seats, bench.seat]
        elif room.kind == "lounge":
            sofa = _sofa(room)
            furniture.append(sofa)
            spots.append(sofa.seat)
        else:
            x0, y0, x1, y1 = room.rect
            far = y0 + 0.35 if room.south else y1 - 0.35
            furniture.append(
                Desk(
                    f"shelf {room.name}",
                    (0.5 * (x0 + x1), far),
                    (2.0, 0.5),
                    (0.5 * (x0 + x1), far),
                    room.name,
                    height=1.8,
                )
            )

    window = None
    street_y = None
    if rng.random() < 0.5:
        candidates = [r for r in rooms if r.south]
        r = candidates[int(rng.integers(len(candidates)))]
        window = ((r.rect[0] + 0.8, 0.0), (r.rect[2] - 0.8, 0.0))
        street_y = -2.0
    walls = _walls(width, depth, y_c0, y_c1, rooms, window)
    names = {d.name for d in desks}
    assert len(names) == len(desks)
    return Layout(
        Office(walls, furniture),
        width,
        depth,
        (0.0, y_c0, width, y_c1),
        tuple(rooms),
        tuple(desks),
        kitchen_seats,
        counter,
        sofa,
        window,
        street_y,
    )


def _free(room: Room, p: tuple[float, float], spots: list[tuple[float, float]]) -> bool:
    """A seat here keeps its distance from other seats and from the door's way in."""
    x0, y0, x1, y1 = room.rect
    x, y = p
    if not (x0 + 0.6 <= x <= x1 - 0.6 and y0 + 0.6 <= y <= y1 - 0.6):
        return False
    if abs(y - room.wall_y) < 1.2 or (abs(x - room.door_x) < 1.3 and abs(y - room.wall_y) < 3.2):
        return False  # the way in, where the robot stops
    return all(math.hypot(x - a, y - b) >= MIN_SEAT_GAP for a, b in spots)


def _desks(
    room: Room, rng: np.random.Generator, spots: list[tuple[float, float]], wanted: int
) -> list[Desk]:
    """Up to ``wanted`` desks against the room's far or side walls, seats facing the desk."""
    x0, y0, x1, y1 = room.rect
    out: list[Desk] = []
    taken = list(spots)
    boxes: list[tuple[float, float, float, float]] = []
    for _ in range(60):
        if len(out) == wanted:
            break
        wall = rng.choice(["far", "west", "east"], p=[0.6, 0.2, 0.2])
        if wall == "far":
            cx = float(rng.uniform(x0 + 1.0, x1 - 1.0))
            cy = y0 + 0.5 if room.south else y1 - 0.5
            size = (1.6, 0.8)
            seat = (cx, cy + SEAT_OFFSET if room.south else cy - SEAT_OFFSET)
        else:
            lo, hi = (y0 + 1.0, y1 - 2.2) if room.south else (y0 + 2.2, y1 - 1.0)
            if hi <= lo:
                continue
            cy = float(rng.uniform(lo, hi))
            cx = x0 + 0.5 if wall == "west" else x1 - 0.5
            size = (0.8, 1.6)
            seat = (cx + SEAT_OFFSET if wall == "west" else cx - SEAT_OFFSET, cy)
        box = (cx - size[0] / 2, cy - size[1] / 2, cx + size[0] / 2, cy + size[1] / 2)
        if not _free(room, seat, taken) or any(_overlap(box, b, 0.3) for b in boxes):
            continue
        k = len(out) + 1
        out.append(Desk(f"desk {room.name}.{k}", (cx, cy), size, seat, room.name))
        taken.append(seat)
        boxes.append(box)
    return out


def _overlap(a: tuple[float, ...], b: tuple[float, ...], margin: float) -> bool:
    return not (
        a[2] + margin <= b[0]
        or b[2] + margin <= a[0]
        or a[3] + margin <= b[1]
        or b[3] + margin <= a[1]
    )


def _kitchen(
    room: Room, rng: np.random.Generator
) -> tuple[Desk, tuple[tuple[float, float], ...], Desk]:
    """A 2 x 1 m table with four seats, and a counter against a side wall to stand at."""
    x0, y0, x1, y1 = room.rect
    west = bool(rng.random() < 0.5)
    lo_x, hi_x = (x0 + 3.6, x1 - 1.8) if west else (x0 + 1.8, x1 - 3.6)
    cx = float(rng.uniform(lo_x, max(lo_x, hi_x)))
    for _ in range(20):  # keep the table off the door's axis, where the robot comes in
        if abs(cx - room.door_x) >= 2.0:
            break
        cx = float(rng.uniform(lo_x, max(lo_x, hi_x)))
    lo_y, hi_y = (y0 + 1.8, y1 - 2.8) if room.south else (y0 + 2.8, y1 - 1.8)
    cy = float(rng.uniform(lo_y, max(lo_y, hi_y)))
    seats = (
        (cx - 0.6, cy - 0.95),
        (cx + 0.6, cy - 0.95),
        (cx - 0.6, cy + 0.95),
        (cx + 0.6, cy + 0.95),
    )
    table = Desk(f"kitchen table {room.name}", (cx, cy), (2.0, 1.0), (cx, cy), room.name)
    bx = x0 + 0.3 if west else x1 - 0.3
    by = 0.5 * (y0 + y1)
    stand = (bx + 0.75 if west else bx - 0.75, by)
    bench = Desk(f"counter {room.name}", (bx, by), (0.6, 1.6), stand, room.name, height=0.9)
    return table, seats, bench


def _sofa(room: Room) -> Desk:
    x0, y0, x1, y1 = room.rect
    cx = 0.5 * (x0 + x1)
    if abs(cx - room.door_x) < 2.0:
        cx = x0 + 1.6 if room.door_x > cx else x1 - 1.6
    cy = y0 + 0.5 if room.south else y1 - 0.5
    seat = (cx, cy + 0.8 if room.south else cy - 0.8)
    return Desk(f"sofa {room.name}", (cx, cy), (2.4, 0.8), seat, room.name, height=0.45)


def _walls(
    width: float,
    depth: float,
    y_c0: float,
    y_c1: float,
    rooms: list[Room],
    window: tuple[tuple[float, float], tuple[float, float]] | None,
) -> FloatArray:
    """Outer walls (the window left out: sensors see through glass), corridor walls with a door
    gap per room, and the walls between neighbouring rooms."""
    walls: list[list[float]] = []
    if window is None:
        walls.append([0.0, 0.0, width, 0.0])
    else:
        walls += [[0.0, 0.0, window[0][0], 0.0], [window[1][0], 0.0, width, 0.0]]
    walls += [[width, 0.0, width, depth], [width, depth, 0.0, depth], [0.0, depth, 0.0, 0.0]]
    for y in (y_c0, y_c1):
        doors = sorted(r.door_x for r in rooms if abs(r.wall_y - y) < 1e-9)
        start = 0.0
        for x in doors:
            walls.append([start, y, x - DOOR_HALF, y])
            start = x + DOOR_HALF
        walls.append([start, y, width, y])
    for r in rooms:
        x0, y0, _, y1 = r.rect
        if x0 > 0.0:
            walls.append([x0, y0, x0, y1])
    return np.array(walls, dtype=np.float64)
