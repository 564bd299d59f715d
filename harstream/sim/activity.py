"""Who is where, when, on a random floor: workers, lunch, visitors, corridor traffic, a patrol.

Each desk has a worker who is there a fraction of the time drawn per desk (busy desks most of
the day, some desks rarely), in sitting bouts broken by a coffee at the kitchen counter or time
off the floor. Some workers lunch at the kitchen table; visitors sit on the lounge's sofa. The
corridor carries light, medium or heavy traffic, and some passers-by stop for a chat there
(standing still for a while in a place nobody stays: transit, not a HAR). People walk past the
street window. The robot patrols: each loop visits the rooms in a random order, each room with
its own probability (some rooms are watched for minutes, some for hours), sweeping its view at
a stop inside the door. Deterministic by seed.
"""

from __future__ import annotations

import math

import numpy as np

from harstream.sim.layout import Layout, Room
from harstream.sim.world import (
    DT,
    SITTING,
    STANDING,
    WALKING,
    Itinerary,
    Person,
    Stop,
    World,
    make_person,
    patrol,
)

TRAFFIC = {"light": 40.0, "medium": 15.0, "heavy": 5.0}  # mean seconds between passers-by
CHAT_PROBABILITY = 0.25  # a passer-by who stops in the corridor for a while


def simulate_activity(
    layout: Layout, duration_s: float, seed: int = 0, traffic: str | None = None
) -> World:
    """People and robot on ``layout`` for ``duration_s`` seconds (traffic: light, medium,
    heavy; None draws one)."""
    rng = np.random.default_rng([seed, 7002])
    level = traffic or str(rng.choice(list(TRAFFIC)))
    times = np.arange(0.0, duration_s, DT)
    people: list[Person] = []
    exits = [(0.3, layout.corridor_y), (layout.width - 0.3, layout.corridor_y)]

    def add(kind: str, it: Itinerary, facing: float | None = None) -> None:
        people.append(make_person(len(people) + 1, kind, it, times, rng, facing))

    lunch_seats = list(layout.kitchen_seats)
    lunch_at = rng.uniform(0.3, 0.6) * duration_s
    lunch_for = rng.uniform(0.08, 0.18) * duration_s
    for desk in layout.desks:
        share = float(
            rng.choice(
                [rng.uniform(0.6, 0.95), rng.uniform(0.3, 0.6), rng.uniform(0.03, 0.25)],
                p=[0.45, 0.35, 0.2],
            )
        )
        lunch = bool(lunch_seats) and share > 0.3 and rng.random() < 0.6
        seat = lunch_seats.pop(int(rng.integers(len(lunch_seats)))) if lunch else None
        it = _worker(layout, desk.seat, share, duration_s, rng, exits, seat, lunch_at, lunch_for)
        cx, cy = desk.centre
        add("worker", it, facing=math.atan2(cy - desk.seat[1], cx - desk.seat[0]))
    if layout.sofa is not None:
        t = rng.exponential(240.0)
        while t < duration_s:
            it = Itinerary(exits[int(rng.integers(2))], t, layout.route)
            it.walk(layout.sofa_seats[int(rng.integers(3))])
            it.stay(rng.uniform(60.0, 400.0), SITTING)
            it.walk(exits[int(rng.integers(2))])
            add(
                "visitor",
                it,
                facing=-math.pi / 2 if layout.sofa.centre[1] > layout.corridor_y else math.pi / 2,
            )
            t = it.t + rng.exponential(300.0)
    t = rng.exponential(TRAFFIC[level])
    while t < duration_s:
        add("passer", _passer(layout, t, rng))
        t += rng.exponential(TRAFFIC[level])
    if layout.street_y is not None:
        t = rng.exponential(40.0)
        while t < duration_s:
            y = layout.street_y + rng.uniform(-0.5, 0.5)
            it = Itinerary((-6.0, y), t)
            path = np.array([(-6.0, y), (layout.width + 6.0, y)])
            speed = rng.uniform(1.0, 1.5)
            it.parts.append((t, t + float(path[1, 0] - path[0, 0]) / speed, path, WALKING))
            add("outside", it)
            t += rng.exponential(40.0)
    return World((times * 1e9).round().astype(np.int64), people, _patrol(layout, times, rng))


def _worker(
    layout: Layout,
    seat: tuple[float, float],
    share: float,
    duration_s: float,
    rng: np.random.Generator,
    exits: list[tuple[float, float]],
    lunch_seat: tuple[float, float] | None,
    lunch_at: float,
    lunch_for: float,
) -> Itinerary:
    """Sitting bouts at ``seat`` for about ``share`` of the time, between coffees and absences."""
    cycle = rng.uniform(400.0, 1000.0)
    it = Itinerary(seat, 0.0, layout.route)
    if rng.random() > share:  # not there yet at the start
        it.pos = exits[int(rng.integers(2))]
        it.leave(rng.exponential((1 - share) * cycle), it.pos)
        it.walk(seat)
    lunched = lunch_seat is None
    while it.t < duration_s:
        it.stay(max(30.0, rng.exponential(share * cycle)), SITTING)
        if not lunched and it.t >= lunch_at:
            it.walk(lunch_seat)  # type: ignore[arg-type]
            it.stay(lunch_for, SITTING)
            it.walk(seat)
            lunched = True
            continue
        away = max(20.0, rng.exponential((1 - share) * cycle))
        if layout.counter is not None and rng.random() < 0.4:
            it.walk(layout.counter)
            it.stay(min(away, rng.uniform(40.0, 150.0)), STANDING)
        else:
            out = exits[int(np.argmin([abs(e[0] - seat[0]) for e in exits]))]
            it.walk(out)
            it.leave(away, out)
        it.walk(seat)
    return it


def _passer(layout: Layout, t: float, rng: np.random.Generator) -> Itinerary:
    """Along the corridor end to end (a few stop for a chat somewhere on the way)."""
    y = layout.corridor_y + rng.uniform(-0.5, 0.5)
    ends = [(0.3, y), (layout.width - 0.3, y)]
    if rng.random() < 0.5:
        ends.reverse()
    it = Itinerary(ends[0], t, lambda a, b: [a, b])
    speed = rng.uniform(0.9, 1.5)
    if rng.random() < CHAT_PROBABILITY:
        it.walk((rng.uniform(1.0, layout.width - 1.0), y), speed=speed)
        it.stay(rng.uniform(5.0, 40.0), STANDING)
    it.walk(ends[1], speed=speed)
    return it


def _patrol(layout: Layout, times: np.ndarray, rng: np.random.Generator):  # type: ignore[no-untyped-def]
    """Loops through the rooms in a random order, each room with its own visit probability."""
    visit = {
        r.name: (0.15 if r.kind == "store" else float(rng.uniform(0.25, 1.0))) for r in layout.rooms
    }

    def stop(room: Room) -> Stop:
        _, y0, _, y1 = room.rect
        into = -math.pi / 2 if room.south else math.pi / 2
        depth = float(rng.uniform(0.35, 0.55) * (y1 - y0))
        point = (room.door_x, room.wall_y - depth if room.south else room.wall_y + depth)
        holds = rng.uniform(3.0, 8.0, 4)
        sweep = [(into, holds[0]), (into - 0.9, holds[1]), (into + 0.9, holds[2]), (into, holds[3])]
        return point, [(float(a), float(h)) for a, h in sweep]

    def plan(_loop: int) -> list[Stop]:
        rooms = [layout.rooms[k] for k in rng.permutation(len(layout.rooms))]
        chosen = [r for r in rooms if rng.random() < visit[r.name]]
        return [stop(r) for r in chosen] or [stop(rooms[0])]

    return patrol(times, (1.5, layout.corridor_y), plan, layout.route)
