"""People tracked scan by scan: in each laser's own frame (``harstream legs``), or placed in
the world by each scan's transform (``harstream run``)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

from harstream.geometry.placement import apply2
from harstream.observation import FloatArray, IntArray
from harstream.perception.legs import MAX_LEG_WIDTH, pair_indices, segment, split_pairs
from harstream.sources.convert import Scan
from harstream.tracking.people import PeopleTracker


def people_per_scan(
    scans: list[Scan],
    score: Callable[[npt.NDArray[np.float32]], FloatArray],
    threshold: float,
    lone_legs: bool = False,
) -> list[dict[str, Any]]:
    """``harstream legs``'s entries: per scan its legs and the people tracked in its laser's
    frame (one tracker per frame); ``score`` maps segment features to leg probabilities."""
    seg = segment(scans, max_width=MAX_LEG_WIDTH)
    scores = score(seg.features)
    trackers: dict[str, PeopleTracker] = {}
    out: list[dict[str, Any]] = []
    for rows, s in zip(seg.of_scan(len(scans)), scans, strict=True):
        sc = scores[rows]
        is_leg = sc >= threshold
        legs, leg_sc = seg.centre[rows][is_leg], sc[is_leg]
        pairs = pair_indices(legs)
        if s.frame not in trackers:
            trackers[s.frame] = PeopleTracker()
        tracker = trackers[s.frame]
        got = tracker.update(s.t_ns, legs, leg_sc, pairs, seg.centre[rows][~is_leg])
        people = [
            [*row, i]
            for row, i in zip(
                np.round(np.column_stack([got.xy, got.confidence]), 4).tolist(),
                got.ids.tolist(),
                strict=True,
            )
        ]
        if lone_legs:  # unpaired legs no track took, as people without a track
            lone = np.ones(len(legs), bool)
            lone[pairs.reshape(-1)] = False
            free = got.leg_ids == 0
            people += [
                [*row, 0]
                for row in np.round(np.column_stack([legs[lone], leg_sc[lone]])[free], 4).tolist()
            ]
        out.append(
            {
                "t": s.t_ns,
                "frame": s.frame,
                "legs": np.round(np.column_stack([legs, leg_sc]), 4).tolist(),
                "people": people,
            }
        )
    return out


def track_scans(
    tracker: PeopleTracker,
    found: list[tuple[FloatArray, FloatArray, IntArray, FloatArray]],
    t_ns: list[int],
    placed: list[Any],
    lone_legs: bool = False,
) -> list[tuple[FloatArray, FloatArray, IntArray]]:
    """Scans' legs (per scan: legs, scores, pairs and other segments in the laser's frame, as
    :meth:`LaserPeople.legs` gives them) tracked in the world frame, each scan placed by its
    transform (None: no TF). Per scan, in the laser's frame: the leg pairs and unpaired legs
    that confirmed tracks took (someone seated side-on shows one leg), their scores and track
    ids; with ``lone_legs`` every other unpaired leg too (track -1); without TF every pair
    (track -1)."""
    out: list[tuple[FloatArray, FloatArray, IntArray]] = []
    for (legs, sc, pairs, others), stamp, tr in zip(found, t_ns, placed, strict=True):
        mid, msc, lone = split_pairs(legs, sc, pairs)
        if tr is None:
            out.append((mid, msc, np.full(len(mid), -1, np.int64)))
            continue
        world = apply2(tr, legs) if len(legs) else legs
        got = tracker.update(stamp, world, sc, pairs, apply2(tr, others) if len(others) else None)
        take_p = got.pair_ids > 0
        take_l = np.ones(len(got.leg_ids), bool) if lone_legs else got.leg_ids > 0
        out.append(
            (
                np.concatenate([mid[take_p], legs[lone][take_l]]),
                np.concatenate([msc[take_p], sc[lone][take_l]]),
                np.concatenate(
                    [got.pair_ids[take_p], np.where(got.leg_ids > 0, got.leg_ids, -1)[take_l]]
                ),
            )
        )
    return out
