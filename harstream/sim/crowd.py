"""The people of a random floor who are not at a desk: corridor passers-by (some slow, some
stopping 10-30 s), standing groups in the corridor, a queue at the stop at the corridor's east
end (fixed-observer floors), and people on the street beyond a window. Each is an
:class:`~harstream.sim.world.Itinerary`; :mod:`harstream.sim.activity` turns them into people.
"""

from __future__ import annotations

import numpy as np

from harstream.sim.layout import Layout
from harstream.sim.regimes import SLOW_SPEED, STOP_S, Crowd
from harstream.sim.world import STANDING, WALKING, Itinerary

TRAFFIC = {"light": 40.0, "medium": 15.0, "heavy": 5.0}  # mean seconds between passers-by
GROUP_RING = 0.45  # metres from a group's centre to each member


def _line(a: tuple[float, float], b: tuple[float, float]) -> list[tuple[float, float]]:
    return [a, b]


def passers(
    layout: Layout, duration_s: float, crowd: Crowd, rng: np.random.Generator
) -> list[Itinerary]:
    """Along the corridor end to end; a share walk slowly, a share stop on the way."""
    out = []
    t = rng.exponential(TRAFFIC[crowd.traffic])
    while t < duration_s:
        y = layout.corridor_y + rng.uniform(-0.5, 0.5)
        ends = [(0.3, y), (layout.width - 0.3, y)]
        if rng.random() < 0.5:
            ends.reverse()
        it = Itinerary(ends[0], t, _line)
        slow, stops = rng.random() < crowd.slow, rng.random() < crowd.stop
        speed = rng.uniform(*SLOW_SPEED) if slow else rng.uniform(0.9, 1.5)
        at, hold = rng.uniform(1.0, layout.width - 1.0), rng.uniform(*STOP_S)
        if stops:
            it.walk((at, y), speed=speed)
            it.stay(hold, STANDING)
        it.walk(ends[1], speed=speed)
        out.append(it)
        t += rng.exponential(TRAFFIC[crowd.traffic])
    return out


def groups(
    layout: Layout, duration_s: float, crowd: Crowd, rng: np.random.Generator
) -> list[Itinerary]:
    """Groups of 2-4 who meet somewhere in the corridor, stand in a ring for 20-120 s and go."""
    out: list[Itinerary] = []
    if crowd.group_every_s <= 0:
        return out
    t = rng.exponential(crowd.group_every_s)
    while t < duration_s:
        cx = rng.uniform(2.0, layout.width - 2.0)
        size = int(rng.integers(2, 5))
        until = t + rng.uniform(20.0, 120.0)
        angles = rng.uniform(0, 2 * np.pi) + np.arange(size) * 2 * np.pi / size
        for a in angles:
            spot = (cx + GROUP_RING * np.cos(a), layout.corridor_y + 0.6 * np.sin(a))
            start, end = [(0.3, layout.corridor_y), (layout.width - 0.3, layout.corridor_y)][
                :: 1 if rng.random() < 0.5 else -1
            ]
            it = Itinerary(start, t - rng.uniform(0.0, 10.0), _line)
            it.walk(spot, speed=rng.uniform(0.9, 1.4))
            if it.t < until:
                it.stay(until - it.t, STANDING)
            it.walk(end)
            out.append(it)
        t = until + rng.exponential(crowd.group_every_s)
    return out


def queue(
    duration_s: float,
    slots: list[tuple[float, float]],
    start: tuple[float, float],
    exit_xy: tuple[float, float],
    rng: np.random.Generator,
) -> list[Itinerary]:
    """People who walk to the stop, take the next free slot of the queue and wait there for
    what they queue for (it comes every 40-120 s and takes everyone waiting)."""
    comes = [rng.uniform(20.0, 120.0)]
    while comes[-1] < duration_s + 200.0:
        comes.append(comes[-1] + rng.uniform(40.0, 120.0))
    gap = rng.uniform(15.0, 40.0)  # mean seconds between people joining
    out: list[Itinerary] = []
    waiting: list[float] = []  # arrival times of those in the queue now
    t = rng.exponential(gap)
    while t < duration_s:
        it = Itinerary(start, t, _line)
        probe = Itinerary(start, t, _line)
        probe.walk(slots[0], speed=1.1)
        arrive = probe.t
        leave = next(c for c in comes if c >= arrive)
        waiting = [a for a in waiting if next(c for c in comes if c >= a) == leave]
        slot = slots[min(len(waiting), len(slots) - 1)]
        it.walk(slot, speed=1.1)
        it.stay(max(leave - it.t, 0.5), STANDING)
        it.walk(exit_xy, speed=1.1)
        out.append(it)
        waiting.append(arrive)
        t += rng.exponential(gap)
    return out


def street(layout: Layout, duration_s: float, rng: np.random.Generator) -> list[Itinerary]:
    """People walking past the street window (floors with one)."""
    out: list[Itinerary] = []
    if layout.street_y is None:
        return out
    t = rng.exponential(40.0)
    while t < duration_s:
        y = layout.street_y + rng.uniform(-0.5, 0.5)
        it = Itinerary((-6.0, y), t)
        path = np.array([(-6.0, y), (layout.width + 6.0, y)])
        speed = rng.uniform(1.0, 1.5)
        it.parts.append((t, t + float(path[1, 0] - path[0, 0]) / speed, path, WALKING))
        out.append(it)
        t += rng.exponential(40.0)
    return out
