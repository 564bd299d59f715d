"""A simulated office's human positions with ground truth, for the demo and for evaluation.

A 30 m x 20 m floor: six desks in offices on either side of a corridor, a kitchen table, and a
corridor people walk along. A patrolling robot "detects" people near it: workers at their desks
(jitter 0.2 m), a lunch group round the kitchen table, passers-by in the corridor, and false
positives: random spots anywhere in range, and people seen through a window, outside the floor.
Deterministic by seed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from harstream.geometry.polygon import rectangle
from harstream.observation import FloatArray, Observations

FLOOR = (0.0, 0.0, 30.0, 20.0)  # x0, y0, x1, y1 metres
CORRIDOR = (0.0, 9.0, 30.0, 11.0)
DESKS = ((3.0, 4.0), (9.0, 3.5), (15.0, 4.5), (5.0, 16.0), (12.0, 15.5), (21.0, 16.5))
KITCHEN = (25.0, 4.0)
WINDOW = (34.0, 5.0)  # a street outside the east wall


@dataclass(frozen=True)
class SimulatedPositions:
    """Positions, whether each is a real person, and the regions a person would mark.

    Attributes:
        obs: observations in time order (robot position known).
        truth: (N,) True for a real person, False for a false positive.
        regions: (name, kind, (K, 2) polygon) with kind ``har`` (desks, kitchen) or ``passing``.
    """

    obs: Observations
    truth: npt.NDArray[np.bool_]
    regions: list[tuple[str, str, FloatArray]]


def simulate_positions(
    duration_s: float = 3600.0, seed: int = 0, rate_hz: float = 2.0
) -> SimulatedPositions:
    """Simulate ``duration_s`` seconds of detections at about ``rate_hz`` per visible person."""
    rng = np.random.default_rng(seed)
    t_parts, xy_parts, truth_parts = [], [], []

    def emit(t: np.ndarray, xy: np.ndarray, real: bool) -> None:
        t_parts.append(t)
        xy_parts.append(xy)
        truth_parts.append(np.full(len(t), real))

    for cx, cy in DESKS:  # workers: present most of the time, the robot sees them now and then
        n = rng.poisson(duration_s * rate_hz * 0.05 * rng.uniform(0.6, 1.0))
        emit(rng.uniform(0, duration_s, n), rng.normal((cx, cy), 0.2, (n, 2)), True)
    lunch0 = 0.4 * duration_s
    for _ in range(4):  # a lunch group round the kitchen table
        seat = np.array(KITCHEN) + rng.normal(0, 0.6, 2)
        n = rng.poisson(duration_s * rate_hz * 0.02)
        emit(
            rng.uniform(lunch0, lunch0 + 0.3 * duration_s, n), rng.normal(seat, 0.15, (n, 2)), True
        )
    for start in rng.uniform(0, duration_s, int(duration_s / 30)):  # passers-by, ~6 s each
        steps = np.arange(0, 6.0, 1 / rate_hz)
        x0 = rng.uniform(2, 28)
        direction = rng.choice([-1.0, 1.0])
        xy = np.column_stack(
            [x0 + direction * 1.3 * steps, np.full(len(steps), rng.uniform(9.4, 10.6))]
        )
        emit(start + steps, xy + rng.normal(0, 0.05, xy.shape), True)
    n_fp = int(duration_s * rate_hz * 0.03)  # false positives anywhere on the floor
    emit(rng.uniform(0, duration_s, n_fp), rng.uniform(FLOOR[:2], FLOOR[2:], (n_fp, 2)), False)
    n_win = int(duration_s * rate_hz * 0.01)  # people on the street, seen through a window
    emit(rng.uniform(0, duration_s, n_win), rng.normal(WINDOW, (0.8, 3.0), (n_win, 2)), False)

    t = np.concatenate(t_parts)
    xy = np.concatenate(xy_parts)
    truth = np.concatenate(truth_parts)
    order = np.argsort(t, kind="stable")
    t, xy, truth = t[order], xy[order], truth[order]
    # the robot stands within ~4 m of what it sees, and inside the floor
    bearing = rng.uniform(0, 2 * np.pi, len(t))
    reach = rng.uniform(1.0, 4.0, len(t))
    robot = xy + reach[:, None] * np.column_stack([np.cos(bearing), np.sin(bearing)])
    robot = np.clip(robot, np.add(FLOOR[:2], 0.5), np.subtract(FLOOR[2:], 0.5))
    obs = Observations.create(np.round(t * 1e9).astype(np.int64), xy, "positions", robot)
    regions: list[tuple[str, str, FloatArray]] = [
        (f"desk {k + 1}", "har", rectangle(cx, cy, 1.6, 1.4)) for k, (cx, cy) in enumerate(DESKS)
    ]
    regions.append(("kitchen", "har", rectangle(*KITCHEN, 3.0, 3.0)))
    x0, y0, x1, y1 = CORRIDOR
    regions.append(
        ("corridor", "passing", rectangle((x0 + x1) / 2, (y0 + y1) / 2, x1 - x0, y1 - y0))
    )
    return SimulatedPositions(obs, truth, regions)
