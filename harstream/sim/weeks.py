"""Weeks of a floor as a position file: a robot's patrols, and the people a detector reports at
places used by weekly schedules (issue 29: a forecast's data and its truth).

A random floor (:func:`harstream.sim.layout.random_layout`) gets a schedule per place
(:mod:`harstream.sim.schedule`): its desks are desks (on floors of three desks or more the last
is a **meeting** table), the kitchen table is lunch, the sofa irregular. Every 15-minute bin of
every place is drawn **occupied** with its schedule's probability at the bin's middle; an
occupied place has someone at one of its seats for the whole bin (at a kitchen table or a sofa,
each other seat taken too with probability 0.4). Nobody else stays anywhere:
people walk the corridor (transit) while the robot is out.

The office's offset from UTC is drawn from the seed (UTC-8 to UTC+10; the schedules and the
patrols keep local hours, the file UTC stamps). What the deployment draws from the seed (the
robot and detector are not harstream's to choose):
patrols per day (2-12, at any hour from 6:00 to 22:00, a night patrol now and then), the
robot's speed (0.3-1.0 m/s), how long it stops to look at each place (0-30 s, from 1.5-3.5 m
on the way from its room's door), a fixed loop
or a new order each patrol, and the detector's range (5-7 m), recall (0.8-0.95) and noise
(5-15 cm). The robot reports its position at 2 Hz while on patrol, and nothing while docked:
a bin it did not patrol is unobserved. Walls do not hide anyone (the file has no map, so
harstream's coverage has none either).

The CSV has ``t,x,y,robot_x,robot_y`` (UTC seconds, metres; ``x,y`` empty on a stamp where
nobody was seen). The truth file holds the places (marked squares, kinds, schedules), every
place's drawn state per bin, the patrols and the deployment.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from harstream.errors import ParameterError
from harstream.geometry.polygon import rectangle
from harstream.sim.layout import PLACE_SIZE, Layout, random_layout
from harstream.sim.schedule import DAY, HOUR, MONDAY_NS, NS, draw_schedules

BIN_NS = 900 * NS
HZ = 2.0  # the robot's position and the detector's reports per second
WALKERS_PER_MIN = 0.5  # people crossing the corridor while the robot is out
WALK_SPEED = 1.2
TRUTH_FORMAT = "harstream-weeks-4"
UTC_OFFSETS_H = (-8.0, -7.0, -6.0, -5.0, -3.0, 0.0, 0.0, 1.0, 1.0, 2.0, 3.0, 5.5, 8.0, 9.0, 10.0)


def simulate_weeks(path: Path, days: int, seed: int) -> dict[str, Any]:
    """Write ``path`` (CSV) and ``path.truth.json``; returns the truth."""
    if not (isinstance(days, int) and days >= 1):
        raise ParameterError(f"days must be an integer >= 1, got {days!r}")
    rng = np.random.default_rng(seed)
    lay = random_layout(seed)
    places = _places(lay)
    utc_offset_h = float(np.random.default_rng([seed, 29]).choice(UTC_OFFSETS_H))
    epoch = MONDAY_NS - int(utc_offset_h * HOUR)  # local midnight of the first Monday
    schedules = draw_schedules([p["kind"] for p in places], rng, days, epoch)
    n_bins = days * DAY // BIN_NS
    mid = epoch + np.arange(n_bins, dtype=np.int64) * BIN_NS + BIN_NS // 2
    state = np.array([rng.random(n_bins) < s.probability(mid) for s in schedules])
    seated = [_seated(rng, len(p["seats"]), n_bins) for p in places]
    dep = _deployment(rng)
    stops = _stops(lay, places, rng)
    order = list(range(len(stops)))  # a room's places in a row
    rows: list[np.ndarray] = []
    patrols = []
    for day in range(days):
        for start in _patrol_starts(rng, dep, epoch + day * DAY):
            if dep["fixed_loop"] is False:
                order = list(range(len(stops)))  # a room's places in a row
            t, robot = _patrol_path(lay, [stops[k] for k in order], start, dep, rng)
            if len(t) == 0 or t[-1] >= epoch + days * DAY:
                continue
            patrols.append([int(t[0]), int(t[-1])])
            rows.append(_detections(t, epoch, robot, places, state, seated, dep, lay, rng))
    table = np.vstack(rows) if rows else np.zeros((0, 5))
    _write_csv(path, table)
    truth = {
        "format": TRUTH_FORMAT,
        "seed": seed,
        "days": days,
        "epoch_ns": epoch,
        "utc_offset_h": utc_offset_h,
        "bin_ns": BIN_NS,
        "deployment": dep,
        "patrols": patrols,
        "places": [
            {
                "name": p["name"],
                "kind": p["kind"],
                "polygon": rectangle(*p["centre"], *p["size"]).tolist(),
                "seats": p["seats"],
                "schedule": s.to_json(),
                "occupied": np.flatnonzero(st).tolist(),  # the bins someone was there
            }
            for p, s, st in zip(places, schedules, state, strict=True)
        ],
    }
    Path(f"{path}.truth.json").write_text(json.dumps(truth) + "\n")
    return truth


def _places(lay: Layout) -> list[dict[str, Any]]:
    """The floor's used places: name, kind, seats, the marked square (centre, size), room."""
    out = []
    for k, d in enumerate(lay.desks):
        kind = "meeting" if len(lay.desks) >= 3 and k == len(lay.desks) - 1 else "desk"
        out.append(_place(d.name, kind, [d.seat], lay))
    if lay.kitchen_seats:
        out.append(_place("kitchen table", "lunch", list(lay.kitchen_seats), lay))
    if lay.sofa is not None:
        out.append(_place("sofa", "irregular", list(lay.sofa_seats), lay))
    return out


def _place(name: str, kind: str, seats: list[Any], lay: Layout) -> dict[str, Any]:
    xy = np.array(seats, np.float64).reshape(-1, 2)
    lo, hi = xy.min(axis=0) - PLACE_SIZE / 2, xy.max(axis=0) + PLACE_SIZE / 2
    room = lay.room_of((float(xy[0, 0]), float(xy[0, 1])))
    return {
        "name": name,
        "kind": kind,
        "seats": xy.tolist(),
        "centre": ((lo + hi) / 2).tolist(),
        "size": (hi - lo).tolist(),
        "room": None if room is None else room.name,
    }


def _seated(rng: np.random.Generator, n_seats: int, n_bins: int) -> np.ndarray:
    """(seats, bins): who sits where when the place is occupied: one person, and at a place
    of several seats each other seat taken with probability 0.4."""
    first = rng.integers(0, n_seats, n_bins)
    out = rng.random((n_seats, n_bins)) < 0.4
    out[first, np.arange(n_bins)] = True
    return out


def _deployment(rng: np.random.Generator) -> dict[str, Any]:
    return {
        "patrols_per_day": int(rng.integers(2, 13)),
        "night_patrols": float(rng.uniform(0.0, 0.5)),  # chance per night
        "speed_m_s": float(rng.uniform(0.3, 1.0)),
        "look_s": float(rng.uniform(0.0, 30.0)),
        "fixed_loop": bool(rng.random() < 0.5),
        "reach_m": float(rng.uniform(5.0, 7.0)),
        "recall": float(rng.uniform(0.8, 0.95)),
        "noise_m": float(rng.uniform(0.05, 0.15)),
    }


def _stops(
    lay: Layout, places: list[dict[str, Any]], rng: np.random.Generator
) -> list[tuple[float, float]]:
    """Where the robot looks from: for each place, a point 1.5-3.5 m from its first seat
    towards its room's door (the door itself when nearer), places of a room one after another."""
    out = []
    rooms = {r.name: r for r in lay.rooms}
    for p in sorted(places, key=lambda p: (str(p["room"]), p["name"])):
        room = rooms.get(p["room"])
        if room is None:
            continue
        seat = np.array(p["seats"][0])
        door = np.array([room.door_x, room.inner_y])
        gap = float(np.hypot(*(door - seat)))
        at = seat + (door - seat) * min(1.0, rng.uniform(1.5, 3.5) / max(gap, 1e-9))
        out.append((float(at[0]), float(at[1])))
    return out


def _patrol_starts(rng: np.random.Generator, dep: dict[str, Any], midnight: int) -> list[int]:
    n = int(dep["patrols_per_day"])
    hours = np.sort(rng.uniform(6.0, 22.0, n))
    if rng.random() < dep["night_patrols"]:
        hours = np.r_[hours, rng.uniform(22.0, 30.0)]  # before 6:00 the next day
    return [midnight + int(h * HOUR) for h in hours.tolist()]


def _patrol_path(
    lay: Layout,
    stops: list[tuple[float, float]],
    start_ns: int,
    dep: dict[str, Any],
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray]:
    """(T,) UTC ns at HZ and (T, 2) robot positions: from the dock at the corridor's west end
    through every stop (a look at each) and back."""
    dock = (lay.corridor[0] + 1.0, lay.corridor_y)
    legs: list[np.ndarray] = []
    here = dock
    for goal in [*stops, dock]:
        pts = np.array(lay.route(here, goal), np.float64)
        legs.append(_walk(pts, dep["speed_m_s"]))
        if goal != dock:
            look = round(dep["look_s"] * rng.uniform(0.5, 1.5) * HZ)
            legs.append(np.repeat(pts[-1:], look, axis=0))
        here = goal
    path = np.vstack(legs) if legs else np.zeros((0, 2))
    t = start_ns + np.round(np.arange(len(path)) * (NS / HZ)).astype(np.int64)
    return t, path


def _walk(pts: np.ndarray, speed: float) -> np.ndarray:
    """Positions every 1/HZ s along a polyline at ``speed``."""
    seg = np.hypot(*np.diff(pts, axis=0).T)
    along = np.r_[0.0, np.cumsum(seg)]
    if along[-1] <= 0:
        return pts[:1]
    s = np.arange(0.0, along[-1], speed / HZ)
    return np.column_stack([np.interp(s, along, pts[:, 0]), np.interp(s, along, pts[:, 1])])


def _detections(
    t: np.ndarray,
    epoch: int,
    robot: np.ndarray,
    places: list[dict[str, Any]],
    state: np.ndarray,
    seated: list[np.ndarray],
    dep: dict[str, Any],
    lay: Layout,
    rng: np.random.Generator,
) -> np.ndarray:
    """Rows t_s, x, y, robot_x, robot_y of one patrol: every stamp once with nobody (x, y NaN)
    unless the detector found someone then (a row per person found)."""
    b = (t - epoch) // BIN_NS
    people: list[np.ndarray] = []  # (T, 2) per candidate, NaN where absent
    for k, p in enumerate(places):
        for j, xy in enumerate(p["seats"]):
            there = state[k, b] & seated[k][j, b]
            people.append(np.where(there[:, None], np.array(xy, np.float64), np.nan))
    span_s = (t[-1] - t[0]) / NS
    x0, _, x1, _ = lay.corridor
    for _ in range(int(rng.poisson(WALKERS_PER_MIN * span_s / 60))):
        walked = (t - t[0]) / NS - rng.uniform(0, span_s)  # seconds since the walker set off
        x = x0 + WALK_SPEED * walked if rng.random() < 0.5 else x1 - WALK_SPEED * walked
        inside = (walked >= 0) & (x >= x0) & (x <= x1)
        y = lay.corridor_y + rng.uniform(-0.6, 0.6)
        people.append(np.where(inside[:, None], np.column_stack([x, np.full(len(t), y)]), np.nan))
    xy = np.stack(people, axis=1)  # (T, P, 2)
    near = np.hypot(*(xy - robot[:, None, :]).transpose(2, 0, 1)) <= dep["reach_m"]
    found = near & (rng.random(near.shape) < dep["recall"])
    ts, ps = np.nonzero(found)
    seen = xy[ts, ps] + rng.normal(0, dep["noise_m"], (len(ts), 2))
    nobody = np.flatnonzero(~found.any(axis=1))
    rows = np.vstack(
        [
            np.column_stack([t[ts] / NS, seen, robot[ts]]),
            np.column_stack([t[nobody] / NS, np.full((len(nobody), 2), np.nan), robot[nobody]]),
        ]
    )
    return rows[np.argsort(rows[:, 0], kind="stable")]


def _write_csv(path: Path, rows: np.ndarray) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    lines = ["t,x,y,robot_x,robot_y"]
    for t, x, y, rx, ry in rows.tolist():
        xs = "" if math.isnan(x) else f"{x:.3f}"
        ys = "" if math.isnan(y) else f"{y:.3f}"
        lines.append(f"{t:.3f},{xs},{ys},{rx:.3f},{ry:.3f}")
    path.write_text("\n".join(lines) + "\n")
