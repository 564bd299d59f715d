"""The robot on a random floor: a patrol drawn by its :class:`~harstream.sim.regimes.Motion`,
or a fixed observer (no robot moving) in the corridor, looking at a queue at a stop.

A patrol visits the rooms, stopping inside each door. ``stop-and-look`` holds a sweep of four
headings there (3-8 s each); ``continuous`` turns and drives on without holding. ``loop`` visits
every room in the same order each loop (south row west to east, north row back); ``random-goals``
visits them in a random order, each room with its own probability (some rooms are watched for
minutes, some for hours), at a depth drawn per visit.
"""

from __future__ import annotations

import math

import numpy as np

from harstream.observation import FloatArray
from harstream.sim.layout import Layout, Room
from harstream.sim.regimes import Motion
from harstream.sim.world import Stop, patrol

QUEUE_SLOTS = 5  # people a queue at the stop holds
QUEUE_GAP = 0.7  # metres between people in the queue


def observer_pose(layout: Layout) -> tuple[float, float, float]:
    """Where a fixed observer stands: in the corridor 5 m from its east end, looking east at
    the queue (and along the corridor's flow)."""
    return (layout.width - 5.0, layout.corridor_y - 0.5, 0.0)


def queue_slots(layout: Layout) -> list[tuple[float, float]]:
    """Where people queue at the stop at the corridor's east end (first in line first)."""
    y = layout.corridor_y + 0.5
    return [(layout.width - 0.8 - QUEUE_GAP * k, y) for k in range(QUEUE_SLOTS)]


def viewpoint(layout: Layout, seat: tuple[float, float], fixed: bool) -> tuple[float, float]:
    """Where the sensor looks at a seat from: the observer, or inside the seat's room's door."""
    if fixed:
        x, y, _ = observer_pose(layout)
        return (x, y)
    room = layout.room_of(seat)
    if room is None:
        return (seat[0], layout.corridor_y)
    return (room.door_x, room.inner_y)


def robot_path(
    layout: Layout, times: FloatArray, rng: np.random.Generator, motion: Motion
) -> FloatArray:
    """The robot's true pose (T, 3) on the time grid."""
    if motion.fixed:
        return np.tile(np.array(observer_pose(layout), np.float64), (len(times), 1))
    visit = {
        r.name: (0.15 if r.kind == "store" else float(rng.uniform(0.25, 1.0))) for r in layout.rooms
    }
    depth_of = {r.name: float(rng.uniform(0.35, 0.55)) for r in layout.rooms}

    def stop(room: Room, depth_share: float) -> Stop:
        _, y0, _, y1 = room.rect
        into = -math.pi / 2 if room.south else math.pi / 2
        depth = depth_share * (y1 - y0)
        point = (room.door_x, room.wall_y - depth if room.south else room.wall_y + depth)
        holds = rng.uniform(3.0, 8.0, 4)
        if motion.mode == "continuous":
            return point, []
        sweep = [(into, holds[0]), (into - 0.9, holds[1]), (into + 0.9, holds[2]), (into, holds[3])]
        return point, [(float(a), float(h)) for a, h in sweep]

    south = sorted((r for r in layout.rooms if r.south), key=lambda r: r.door_x)
    north = sorted((r for r in layout.rooms if not r.south), key=lambda r: -r.door_x)
    loop_rooms = [*south, *north]

    def plan(_loop: int) -> list[Stop]:
        if motion.route == "loop":
            return [stop(r, depth_of[r.name]) for r in loop_rooms]
        rooms = [layout.rooms[k] for k in rng.permutation(len(layout.rooms))]
        chosen = [r for r in rooms if rng.random() < visit[r.name]] or rooms[:1]
        return [stop(r, float(rng.uniform(0.35, 0.55))) for r in chosen]

    return patrol(times, (1.5, layout.corridor_y), plan, layout.route, speed=motion.speed)
