"""Who is where, when, on a random floor: workers, lunch, visitors, corridor traffic, a robot.

Each desk has a worker who is there a fraction of the time drawn per desk (busy desks most of
the day, some desks rarely), in sitting bouts broken by a coffee at the kitchen counter or time
off the floor. Some workers lunch at the kitchen table; visitors sit on the lounge's sofa. Seated
people face where the sensor looks from, turn their back to it or sit side-on to it (their legs
in a line with it: one shows), and some have a leg hidden by a desk or chair (the floor's
:class:`~harstream.sim.regimes.Crowd` draws the shares). The corridor people, the queue and the
street are :mod:`harstream.sim.crowd`; the robot (or a fixed observer) :mod:`harstream.sim.robot`.
Every part draws from a stream of its own, so a regime that pins one axis leaves the others as
they were. Deterministic by seed.
"""

from __future__ import annotations

import math

import numpy as np

from harstream.observation import FloatArray
from harstream.sim import crowd as C
from harstream.sim.layout import Layout
from harstream.sim.regimes import Scenario, draw_scenario
from harstream.sim.robot import queue_slots, robot_path, viewpoint
from harstream.sim.world import (
    DT,
    SITTING,
    STANDING,
    Itinerary,
    Person,
    World,
    make_person,
)

TRAFFIC = C.TRAFFIC


def simulate_activity(
    layout: Layout,
    duration_s: float,
    seed: int = 0,
    traffic: str | None = None,
    scenario: Scenario | None = None,
) -> World:
    """People and robot on ``layout`` for ``duration_s`` seconds, as ``scenario`` (default:
    the seed's ``default`` regime) draws them; ``traffic`` (light, medium, heavy) overrides its
    corridor traffic."""
    from dataclasses import replace

    sc = scenario or draw_scenario(seed)
    crowd = sc.crowd if traffic is None else replace(sc.crowd, traffic=traffic)
    rng = np.random.default_rng([seed, 7002])
    sit_rng = np.random.default_rng([seed, 7008])
    times = np.arange(0.0, duration_s, DT)
    people: list[Person] = []
    exits = [(0.3, layout.corridor_y), (layout.width - 0.3, layout.corridor_y)]
    fixed = sc.motion.fixed

    def add(kind: str, it: Itinerary, seat: tuple[float, float] | None = None) -> None:
        if seat is None:
            people.append(make_person(len(people) + 1, kind, it, times, rng))
            return
        u, hide = sit_rng.random(2)
        how = (
            "side-on"
            if u < crowd.side_on
            else (
                "away"
                if (u - crowd.side_on) / max(1 - crowd.side_on, 1e-9) < crowd.away
                else "facing"
            )
        )
        people.append(
            make_person(
                len(people) + 1,
                kind,
                it,
                times,
                rng,
                facing=_facing(layout, how, fixed),
                seated=how,
                hidden=bool(hide < crowd.hidden),
            )
        )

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
        add("worker", it, desk.seat)
    if layout.sofa is not None:
        t = rng.exponential(240.0)
        while t < duration_s:
            it = Itinerary(exits[int(rng.integers(2))], t, layout.route)
            it.walk(layout.sofa_seats[int(rng.integers(3))])
            it.stay(rng.uniform(60.0, 400.0), SITTING)
            it.walk(exits[int(rng.integers(2))])
            add("visitor", it, layout.sofa.seat)
            t = it.t + rng.exponential(300.0)
    corridor_rng = np.random.default_rng([seed, 7005])
    for it in C.passers(layout, duration_s, crowd, corridor_rng):
        add("passer", it)
    for it in C.groups(layout, duration_s, crowd, np.random.default_rng([seed, 7010])):
        add("group", it)
    if fixed:
        q_rng = np.random.default_rng([seed, 7011])
        for it in C.queue(duration_s, queue_slots(layout), exits[0], exits[1], q_rng):
            add("queue", it)
    for it in C.street(layout, duration_s, np.random.default_rng([seed, 7006])):
        add("outside", it)
    robot = robot_path(layout, times, np.random.default_rng([seed, 7007]), sc.motion)
    return World((times * 1e9).round().astype(np.int64), people, robot)


def _facing(layout: Layout, how: str, fixed: bool):  # type: ignore[no-untyped-def]
    """Seated headings (S,) for seated positions (S, 2): towards where the sensor looks from
    (``facing``), away from it, or side-on (the legs, either side of the heading, in a line
    with it)."""
    turn = {"facing": 0.0, "away": math.pi, "side-on": math.pi / 2}[how]

    def facing(xy: FloatArray) -> FloatArray:
        spots, back = np.unique(xy.round(3), axis=0, return_inverse=True)
        out = np.empty(len(spots))
        for k, (x, y) in enumerate(spots):
            vx, vy = viewpoint(layout, (float(x), float(y)), fixed)
            out[k] = math.atan2(vy - y, vx - x) + turn
        return np.asarray((out[back.ravel()] + math.pi) % (2 * math.pi) - math.pi)

    return facing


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
