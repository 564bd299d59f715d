"""Labelled laser scans from the simulator, to train the leg classifier beside real bags.

Each scan is ray-cast from the patrolling robot in the simulated office; its labels are the
centres (laser frame) of the legs that at least ``min_points`` beams hit. Leg radius and the gap
between a person's legs vary from scan to scan (4.5-9 cm, 18-32 cm between centres), so that
the classifier does not learn one simulated leg. :func:`floors_labelled` takes scans from random
floors instead, each with the scanner, robot and seating its seed draws (the default model's
second simulated part: LEGS_MODEL.md).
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
        centres = S.legs(xy[k], heading[k], state[k], t_s, half_gap)
        scans.append(Scan(int(world.t_ns[k]), "laser", ang, r))
        labels.append(_hit(pose, centres, r, ang, radius + 0.03, min_points))
    return scans, labels


def _hit(
    pose: FloatArray,
    centres: FloatArray,
    ranges: FloatArray,
    angles: FloatArray,
    within: float,
    min_points: int,
) -> FloatArray:
    """The leg centres (laser frame) that at least ``min_points`` returns of this scan fell
    within ``within`` metres of (NaN centres: absent people)."""
    local = S.to_laser(pose, centres[np.isfinite(centres).all(axis=1)])
    ok = np.isfinite(ranges)
    pts = np.column_stack([ranges[ok] * np.cos(angles[ok]), ranges[ok] * np.sin(angles[ok])])
    near = np.hypot(*(pts[None, :, :] - local[:, None, :]).transpose(2, 0, 1)) <= within
    return np.asarray(local[near.sum(axis=1) >= min_points], np.float64)


# random floors trained on start here (eval --worlds counts from 0, tuning used 1000-3002,
# the eval-people figures 5000 on)
FLOOR_SEED = 9000
FLOOR_SECONDS = 600.0  # of each floor
FLOOR_EVERY = 30  # one scan in 3 s


def floors_labelled(
    duration_s: float, seeds: list[int], every: int = 5, min_points: int = 3
) -> tuple[list[Scan], list[FloatArray | None]]:
    """Scans from random floors (:func:`~harstream.sim.recording.simulate_floor`, each seed its
    own drawn scanner, robot and crowd: beam spacing, range noise, leg radius, people seated
    side-on or half hidden) and the centres of the legs at least ``min_points`` beams hit;
    every ``every``-th 10 Hz scan of ``duration_s`` seconds per floor."""
    from harstream.sim.recording import simulate_floor

    scans: list[Scan] = []
    labels: list[FloatArray | None] = []
    for seed in seeds:
        floor = simulate_floor("random", duration_s, seed)
        world, sc = floor.world, floor.scenario.scanner
        if not world.people:
            continue
        rng = np.random.default_rng(seed + 7)
        xy = np.stack([p.xy for p in world.people], axis=1)
        heading = np.stack([p.heading for p in world.people], axis=1)
        state = np.stack([p.state for p in world.people], axis=1)
        hidden = np.array([p.hidden for p in world.people], dtype=bool)
        ang = sc.angles().astype(np.float64)
        for k in range(0, len(world.t_ns), 2 * every):  # the world steps at 20 Hz
            t_s = k * 0.05
            pose = world.robot[k]
            r = S.laser_scan(
                floor.office,
                pose,
                xy[k],
                heading[k],
                state[k],
                t_s,
                rng,
                scanner=sc,
                hidden=hidden,
            ).astype(np.float64)
            r[~np.isfinite(r)] = np.nan
            x, y, yaw = pose
            origin = np.array(
                [x + S.LASER_OFFSET[0] * math.cos(yaw), y + S.LASER_OFFSET[0] * math.sin(yaw)]
            )
            centres = S.visible_legs(xy[k], heading[k], state[k], t_s, origin, hidden=hidden)
            # each floor's clock starts at 0: offset by seed so the stamps keep rising across floors
            scans.append(Scan(int(world.t_ns[k]) + seed * 10**13, "laser", ang, r))
            labels.append(_hit(pose, centres, r, ang, sc.leg_radius + 3 * sc.noise, min_points))
    return scans, labels
