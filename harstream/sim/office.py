"""The simulated office floor: walls, doors, desks, a kitchen, a corridor, a street window.

30 m x 20 m. A corridor (y 9..11) runs west to east; three rooms lie south of it (offices A and
B, the kitchen) and three north (offices C and D, a lounge). Each room has a 1.2 m door on the
corridor. Office A's south wall is a window onto a street (y ~ -2), outside the map.
Geometry is kept as wall segments (for ray casting) and rendered into an OccupancyGrid.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from harstream.geometry.occupancy import OccupancyMap
from harstream.observation import FloatArray

WIDTH, DEPTH, WALL_HEIGHT = 30.0, 20.0, 2.6
CORRIDOR = (0.0, 9.0, 30.0, 11.0)
WINDOW = ((1.0, 0.0), (9.0, 0.0))  # glass: sensors see through it, the map marks a wall
STREET_Y = -2.0
DOORS = {  # room -> (door centre x, corridor wall y, room-side y)
    "A": (4.5, 9.0, 7.5),
    "B": (14.5, 9.0, 7.5),
    "kitchen": (24.5, 9.0, 7.5),
    "C": (4.5, 11.0, 12.5),
    "D": (14.5, 11.0, 12.5),
    "lounge": (24.5, 11.0, 12.5),
}
DOOR_HALF = 0.6


@dataclass(frozen=True)
class Desk:
    """A piece of furniture (box) and the seat a person uses at it."""

    name: str
    centre: tuple[float, float]
    size: tuple[float, float]
    seat: tuple[float, float]
    room: str
    height: float = 0.75


DESKS = (
    Desk("desk A1", (2.5, 1.0), (1.6, 0.8), (2.5, 1.95), "A"),
    Desk("desk A2", (7.0, 1.0), (1.6, 0.8), (7.0, 1.95), "A"),
    Desk("desk B1", (12.5, 1.0), (1.6, 0.8), (12.5, 1.95), "B"),
    Desk("desk B2", (18.5, 4.5), (0.8, 1.6), (17.55, 4.5), "B"),
    Desk("desk C1", (2.5, 19.0), (1.6, 0.8), (2.5, 18.05), "C"),
    Desk("desk C2", (8.5, 16.0), (0.8, 1.6), (7.55, 16.0), "C"),
    Desk("desk D1", (15.0, 19.0), (1.6, 0.8), (15.0, 18.05), "D"),
)
KITCHEN_TABLE = Desk("kitchen table", (25.0, 4.0), (2.0, 1.0), (25.0, 4.0), "kitchen")
KITCHEN_SEATS = ((24.4, 3.05), (25.6, 3.05), (24.4, 4.95), (25.6, 4.95))
SOFA = Desk("sofa", (25.0, 19.2), (2.4, 0.8), (25.0, 18.4), "lounge", height=0.45)


@dataclass
class Office:
    """Wall segments (sensor-visible), furniture and the map."""

    walls: FloatArray = field(default_factory=lambda: np.empty((0, 4)))  # (K, 4) x0 y0 x1 y1
    furniture: list[Desk] = field(default_factory=list)

    @property
    def furniture_segments(self) -> FloatArray:
        """(4 F, 4) edges of every furniture box, with (4 F,) their heights."""
        if not self.furniture:
            return np.empty((0, 4))
        centre = np.array([d.centre for d in self.furniture], dtype=float)[:, None, :]
        half = np.array([d.size for d in self.furniture], dtype=float)[:, None, :] / 2
        corners = centre + half * np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
        return np.concatenate([corners, np.roll(corners, -1, axis=1)], axis=2).reshape(-1, 4)

    @property
    def furniture_heights(self) -> FloatArray:
        return np.repeat([d.height for d in self.furniture], 4)

    def occupancy(
        self,
        resolution: float = 0.05,
        margin: float = 1.0,
        width: float = WIDTH,
        depth: float = DEPTH,
        window: tuple[tuple[float, float], tuple[float, float]] | None = WINDOW,
    ) -> OccupancyMap:
        """The OccupancyGrid a mapping run would produce: free rooms, occupied walls and
        furniture (the window too), unknown outside (the floor spans width x depth metres)."""
        w = round((width + 2 * margin) / resolution)
        h = round((depth + 2 * margin) / resolution)
        xs = -margin + (np.arange(w) + 0.5) * resolution
        ys = -margin + (np.arange(h) + 0.5) * resolution
        gx, gy = np.meshgrid(xs, ys)
        data = np.full((h, w), -1, dtype=np.int8)
        inside = (gx > 0) & (gx < width) & (gy > 0) & (gy < depth)
        data[inside] = 0
        occupied = np.zeros_like(inside)
        walls = (
            self.walls if window is None else np.vstack([self.walls, [[*window[0], *window[1]]]])
        )
        for x0, y0, x1, y1 in walls:
            occupied |= _near_segment(gx, gy, x0, y0, x1, y1, 0.1)
        for d in self.furniture:
            (cx, cy), (fw, fh) = d.centre, d.size
            occupied |= (np.abs(gx - cx) <= fw / 2) & (np.abs(gy - cy) <= fh / 2)
        data[occupied] = 100
        return OccupancyMap(data, resolution, (-margin, -margin, 0.0))


def _near_segment(
    gx: FloatArray, gy: FloatArray, x0: float, y0: float, x1: float, y1: float, r: float
) -> npt.NDArray[np.bool_]:
    """Grid points within r of the segment (x0, y0)-(x1, y1)."""
    dx, dy = x1 - x0, y1 - y0
    t = np.clip(((gx - x0) * dx + (gy - y0) * dy) / max(dx * dx + dy * dy, 1e-12), 0, 1)
    return np.asarray(np.hypot(gx - (x0 + t * dx), gy - (y0 + t * dy)) <= r)


def build_office() -> Office:
    """The floor plan."""
    walls: list[list[float]] = []

    def wall(x0: float, y0: float, x1: float, y1: float) -> None:
        walls.append([x0, y0, x1, y1])

    # outer walls (the south wall of office A is the window, left out for sensors)
    wall(0, 0, WINDOW[0][0], 0)
    wall(WINDOW[1][0], 0, WIDTH, 0)
    wall(WIDTH, 0, WIDTH, DEPTH)
    wall(WIDTH, DEPTH, 0, DEPTH)
    wall(0, DEPTH, 0, 0)
    # corridor walls with doors
    for y in (9.0, 11.0):
        xs = sorted(x for x, yy, _ in DOORS.values() if yy == y)
        start = 0.0
        for x in xs:
            wall(start, y, x - DOOR_HALF, y)
            start = x + DOOR_HALF
        wall(start, y, WIDTH, y)
    # walls between rooms
    for x in (10.0, 20.0):
        wall(x, 0, x, 9.0)
        wall(x, 11.0, x, DEPTH)
    return Office(np.array(walls, dtype=np.float64), [*DESKS, KITCHEN_TABLE, SOFA])
