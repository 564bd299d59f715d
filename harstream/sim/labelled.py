"""Labelled laser scans from the simulator, to train the leg classifier beside real bags.

Each scan is ray-cast from the patrolling robot in the simulated office; its labels are the
centres (laser frame) of the legs that at least ``min_points`` beams hit. Leg radius and the gap
between a person's legs vary from scan to scan (4.5-9 cm, 18-32 cm between centres), so that
the classifier does not learn one simulated leg.
"""

from __future__ import annotations

import math

import numpy as np

from harstream.observation import FloatArray
from harstream.sim import sensors as S
from harstream.sim.office import build_office
from harstream.sim.world import simulate_world
from harstream.sources.convert import Scan


def simulated_labelled(
    duration_s: float, seed: int = 0, every: int = 2, min_points: int = 3
) -> tuple[list[Scan], list[FloatArray | None]]:
    """Scans every ``every`` world steps (20 Hz / every) and their visible leg centres."""
    world = simulate_world(duration_s, seed)
    office = build_office()
    rng = np.random.default_rng(seed + 1)
    xy = np.stack([p.xy for p in world.people], axis=1)
    heading = np.stack([p.heading for p in world.people], axis=1)
    state = np.stack([p.state for p in world.people], axis=1)
    ang = np.asarray(
        -S.LASER_FOV / 2 + np.arange(S.LASER_BEAMS) * (S.LASER_FOV / (S.LASER_BEAMS - 1)),
        dtype=np.float64,
    )
    scans: list[Scan] = []
    labels: list[FloatArray | None] = []
    for k in range(0, len(world.t_ns), every):
        t_s = k * 0.05
        radius = float(rng.uniform(0.045, 0.09))
        half_gap = float(rng.uniform(0.09, 0.16))
        pose = world.robot[k]
        r = S.laser_scan(
            office, pose, xy[k], heading[k], state[k], t_s, rng, radius, half_gap
        ).astype(np.float64)
        r[~np.isfinite(r)] = np.nan
        x, y, yaw = pose
        lx, ly = x + S.LASER_OFFSET[0] * math.cos(yaw), y + S.LASER_OFFSET[0] * math.sin(yaw)
        c, s = math.cos(yaw), math.sin(yaw)
        centres = S.legs(xy[k], heading[k], state[k], t_s, half_gap)
        centres = centres[np.isfinite(centres).all(axis=1)]
        local = np.column_stack(
            [
                c * (centres[:, 0] - lx) + s * (centres[:, 1] - ly),
                -s * (centres[:, 0] - lx) + c * (centres[:, 1] - ly),
            ]
        )
        pts = np.column_stack([r * np.cos(ang), r * np.sin(ang)])
        pts = pts[np.isfinite(r)]
        near = np.hypot(*(pts[None, :, :] - local[:, None, :]).transpose(2, 0, 1)) <= radius + 0.03
        scans.append(Scan(int(world.t_ns[k]), "laser", ang, r))
        labels.append(local[near.sum(axis=1) >= min_points])
    return scans, labels
