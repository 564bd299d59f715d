"""Who is where, when: people's itineraries and the robot's patrol, on a fixed time grid.

People walk at constant speed along routes through the doors and the corridor. Workers sit at
their desks, take breaks in the kitchen and some lunch at the kitchen table; passers-by walk
the corridor end to end; people walk along the street outside office A's window. The robot
patrols the corridor and looks into every room, sweeping its camera across the desks.
Everything is deterministic by seed.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from harstream.observation import FloatArray
from harstream.sim.office import (
    CORRIDOR,
    DESKS,
    DOORS,
    KITCHEN_SEATS,
    STREET_Y,
    WIDTH,
)

DT = 0.05  # seconds: the world's time step (20 Hz)
WALK, ROBOT_SPEED, ROBOT_TURN = 1.1, 0.5, 0.6  # m/s, m/s, rad/s
ABSENT, STANDING, WALKING, SITTING = 0, 1, 2, 3
KITCHEN_COUNTER = (22.8, 6.8)


@dataclass(frozen=True)
class Person:
    """One person's track: id, kind (worker, passer, outside), position (T, 2) metres, heading
    (T,) rad and state (T,) (absent, standing, walking, sitting) on the world's time grid."""

    id: int
    kind: str
    xy: FloatArray
    heading: FloatArray
    state: npt.NDArray[np.int8]
    seated: str = ""  # how they sit: facing, away, side-on (random floors; "" elsewhere)
    hidden: bool = False  # seated with one leg hidden from the laser by a desk or chair


@dataclass(frozen=True)
class World:
    """The simulated world: time grid (T,) ns from t0, people, robot true pose (T, 3)."""

    t_ns: npt.NDArray[np.int64]
    people: list[Person]
    robot: FloatArray  # x, y, yaw in the map frame


def room_of(p: tuple[float, float]) -> str:
    """The room a point lies in, or ``corridor`` / ``outside``."""
    x, y = p
    if not (0 <= x <= WIDTH and 0 <= y <= 20):
        return "outside"
    if CORRIDOR[1] <= y <= CORRIDOR[3]:
        return "corridor"
    col = min(int(x // 10), 2)
    return (("A", "B", "kitchen") if y < CORRIDOR[1] else ("C", "D", "lounge"))[col]


def route(a: tuple[float, float], b: tuple[float, float]) -> list[tuple[float, float]]:
    """Waypoints from a to b through the doors and the corridor."""
    ra, rb = room_of(a), room_of(b)
    if ra == rb:
        return [a, b]
    pts = [a]
    if ra in DOORS:
        x, _, inner = DOORS[ra]
        pts += [(x, inner), (x, 10.0)]
    if rb in DOORS:
        x, _, inner = DOORS[rb]
        pts += [(x, 10.0), (x, inner)]
    return [*pts, b]


Router = Callable[[tuple[float, float], tuple[float, float]], list[tuple[float, float]]]


class Itinerary:
    """Builds one person's piecewise track: stays, walks along ``router``'s waypoints, and
    absences (times no part covers: the person is off the floor)."""

    def __init__(self, start: tuple[float, float], t: float = 0.0, router: Router | None = None):
        self.t = t
        self.pos = start
        self.router: Router = router or route
        self.parts: list[tuple[float, float, FloatArray, int]] = []  # t0, t1, path, state

    def stay(self, seconds: float, state: int) -> None:
        self.parts.append((self.t, self.t + seconds, np.array([self.pos]), state))
        self.t += seconds

    def walk(self, to: tuple[float, float], speed: float = WALK) -> None:
        path = np.array(self.router(self.pos, to))
        length = float(np.hypot(*np.diff(path, axis=0).T).sum())
        self.parts.append((self.t, self.t + length / speed, path, WALKING))
        self.t += length / speed
        self.pos = to

    def leave(self, seconds: float, back_at: tuple[float, float]) -> None:
        """Off the floor for ``seconds``; the person comes back at ``back_at``."""
        self.t += seconds
        self.pos = back_at

    def sample(self, times: FloatArray) -> tuple[FloatArray, FloatArray, npt.NDArray[np.int8]]:
        xy = np.full((len(times), 2), np.nan)
        heading = np.zeros(len(times))
        state = np.zeros(len(times), dtype=np.int8)
        for t0, t1, path, st in self.parts:
            sel = (times >= t0) & (times < t1)
            if not sel.any():
                continue
            if len(path) == 1:
                xy[sel] = path[0]
            else:
                seg = np.hypot(*np.diff(path, axis=0).T)
                cum = np.r_[0.0, np.cumsum(seg)]
                s = (times[sel] - t0) / max(t1 - t0, 1e-9) * cum[-1]
                xy[sel, 0] = np.interp(s, cum, path[:, 0])
                xy[sel, 1] = np.interp(s, cum, path[:, 1])
                k = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1)
                d = path[k + 1] - path[k]
                heading[sel] = np.arctan2(d[:, 1], d[:, 0])
            state[sel] = st
        # a still person keeps the heading they arrived with
        last = 0.0
        for i in range(len(times)):
            if state[i] == WALKING:
                last = heading[i]
            else:
                heading[i] = last
        return xy, heading, state


def make_person(
    pid: int,
    kind: str,
    it: Itinerary,
    times: FloatArray,
    rng: np.random.Generator,
    facing: float | Callable[[FloatArray], FloatArray] | None = None,
    seated: str = "",
    hidden: bool = False,
) -> Person:
    """A person from an itinerary sampled on the time grid (seated facing ``facing``: a
    heading, or a function of the seated positions (S, 2) giving theirs), with a little
    fidgeting whenever they are not walking."""
    xy, heading, state = it.sample(times)
    if callable(facing):
        sit = state == SITTING
        if sit.any():
            heading[sit] = facing(xy[sit])
    elif facing is not None:
        heading[state == SITTING] = facing
    xy += rng.normal(0, 0.015, xy.shape) * (state[:, None] != WALKING)
    return Person(pid, kind, xy, heading, state, seated, hidden)


def simulate_world(duration_s: float, seed: int = 0) -> World:
    """People and robot for ``duration_s`` seconds."""
    rng = np.random.default_rng(seed)
    times = np.arange(0.0, duration_s, DT)
    people: list[Person] = []

    def add(kind: str, it: Itinerary, facing: float | None = None) -> None:
        people.append(make_person(len(people) + 1, kind, it, times, rng, facing))

    # workers: at their desks, with breaks at the kitchen counter; some lunch at the table
    lunch_at = 0.45 * duration_s
    seats = list(KITCHEN_SEATS)
    for k, desk in enumerate(DESKS):
        seat = desk.seat
        it = Itinerary(seat)
        it.stay(rng.uniform(0.02, 0.1) * duration_s, SITTING)
        lunch = k % 2 == 0 and seats
        n_breaks = max(1, int(duration_s / 900))
        for b in range(n_breaks):
            it.stay(max(rng.uniform(0.15, 0.3) * duration_s / n_breaks, 5.0), SITTING)
            if lunch and b == n_breaks // 2 and it.t < lunch_at:
                it.stay(max(lunch_at - it.t, 1.0), SITTING)
                it.walk(seats.pop())
                it.stay(0.15 * duration_s, SITTING)
            else:
                it.walk(KITCHEN_COUNTER)
                it.stay(rng.uniform(0.02, 0.05) * duration_s, STANDING)
            it.walk(seat)
        it.stay(duration_s - it.t + 1.0, SITTING)
        cx, cy = desk.centre
        add("worker", it, facing=math.atan2(cy - seat[1], cx - seat[0]))
    # passers-by in the corridor, about every 25 s
    t = rng.exponential(25.0)
    while t < duration_s:
        y = rng.uniform(9.5, 10.5)
        ends = [(0.3, y), (WIDTH - 0.3, y)]
        if rng.random() < 0.5:
            ends.reverse()
        it = Itinerary(ends[0], t)
        it.walk(ends[1], speed=rng.uniform(1.0, 1.5))
        add("passer", it)
        t += rng.exponential(25.0)
    # people on the street outside the window, about every 40 s
    t = rng.exponential(40.0)
    while t < duration_s:
        y = STREET_Y + rng.uniform(-0.5, 0.5)
        it = Itinerary((-6.0, y), t)
        parts_path = np.array([(-6.0, y), (WIDTH + 6.0, y)])
        length = float(np.hypot(*(parts_path[1] - parts_path[0])))
        speed = rng.uniform(1.0, 1.5)
        it.parts.append((t, t + length / speed, parts_path, WALKING))
        add("outside", it)
        t += rng.exponential(40.0)
    return World((times * 1e9).round().astype(np.int64), people, _patrol(times))


# one patrol stop: where the robot stands, and the headings it holds there (rad, seconds)
Stop = tuple[tuple[float, float], list[tuple[float, float]]]


def _patrol(times: FloatArray) -> FloatArray:
    """The robot's true pose (T, 3): along the corridor, into each room, sweeping its view."""
    stops: list[Stop] = []
    for room in ("A", "B", "kitchen", "lounge", "D", "C"):
        x, wall_y, _inner = DOORS[room]
        south = wall_y < 10
        facing = -math.pi / 2 if south else math.pi / 2
        sweep = [(facing, 4.0), (facing - 0.9, 4.0), (facing + 0.9, 4.0), (facing, 4.0)]
        stops.append(((x, 6.0 if south else 14.0), sweep))
    return patrol(times, (1.5, 10.0), lambda _loop: stops, route)


def patrol(
    times: FloatArray,
    home: tuple[float, float],
    plan: Callable[[int], list[Stop]],
    router: Router,
    speed: float = ROBOT_SPEED,
) -> FloatArray:
    """The robot's true pose (T, 3) on the time grid: loop k drives through ``plan(k)``'s
    stops (turning to and holding each heading), then back ``home``, until the time is up."""
    poses: list[tuple[float, float, float, float]] = []  # t, x, y, yaw
    t, pos, yaw = 0.0, home, 0.0
    poses.append((t, *pos, yaw))

    def turn_to(target: float) -> None:
        nonlocal t, yaw
        d = (target - yaw + math.pi) % (2 * math.pi) - math.pi
        t += abs(d) / ROBOT_TURN + 0.1
        yaw += d
        poses.append((t, *pos, yaw))

    def drive(to: tuple[float, float]) -> None:
        nonlocal t, pos
        for wp in router(pos, to)[1:]:
            dx, dy = wp[0] - pos[0], wp[1] - pos[1]
            if math.hypot(dx, dy) < 1e-6:
                continue
            turn_to(math.atan2(dy, dx))
            t += math.hypot(dx, dy) / speed
            pos = wp
            poses.append((t, *pos, yaw))

    loop = 0
    while t < times[-1] + 1.0:
        for point, sweep in plan(loop):
            drive(point)
            for target, hold in sweep:
                turn_to(target)
                t += hold
                poses.append((t, *pos, yaw))
        drive(home)
        loop += 1
    arr = np.array(poses)
    out = np.empty((len(times), 3))
    out[:, 0] = np.interp(times, arr[:, 0], arr[:, 1])
    out[:, 1] = np.interp(times, arr[:, 0], arr[:, 2])
    out[:, 2] = np.interp(times, arr[:, 0], arr[:, 3])
    out[:, 2] = (out[:, 2] + math.pi) % (2 * math.pi) - math.pi
    return out
