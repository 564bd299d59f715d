"""People tracked scan by scan: in each laser's own frame (``harstream legs``), or placed in
the world by each scan's transform (``harstream run``)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

from harstream.geometry.placement import apply_planar, planar
from harstream.observation import FloatArray, IntArray
from harstream.perception.legs import MAX_LEG_WIDTH, pair_indices, segment, split_pairs
from harstream.perception.people import ScoredSegments
from harstream.sources.convert import Scan
from harstream.tracking.people import WEAK_LEG, PeopleTracker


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


Earlier = tuple[IntArray, FloatArray, FloatArray, IntArray]  # t_ns, (R, 2) xy, score, track


def track_scans(
    tracker: PeopleTracker,
    found: ScoredSegments,
    t_ns: list[int],
    placed: list[Any],
    lone_legs: bool = False,
    earlier: list[Earlier] | None = None,
) -> list[tuple[FloatArray, FloatArray, IntArray]]:
    """A batch of scans' scored segments (:meth:`LaserPeople.segments`) tracked in the world
    frame, each scan placed by its transform (None: no TF). Per scan, in the world frame: the
    leg pairs and unpaired legs that confirmed tracks took (someone seated side-on shows one
    leg), their scores and track ids; with ``lone_legs`` every other unpaired leg too (track
    -1). A scan without TF gives every pair, at NaN, with track -1. With ``earlier``, each
    scan appends what the tracks it confirmed saw while tentative (their bag times, world
    positions, scores and ids: a person glimpsed for a few seconds keeps them all)."""
    world = _placed(found, placed)
    out: list[tuple[FloatArray, FloatArray, IntArray]] = []
    for rows, stamp, tr in zip(found.rows, t_ns, placed, strict=True):
        is_leg = found.is_leg[rows]
        sc = found.scores[rows][is_leg]
        some = bool(is_leg.any())
        seen = found.centre[rows][is_leg]
        pairs = pair_indices(seen) if some else _NO_PAIRS  # as the laser saw them
        if tr is None:
            msc = split_pairs(seen, sc, pairs)[1]
            out.append((np.full((len(msc), 2), np.nan), msc, np.full(len(msc), -1, np.int64)))
            if earlier is not None:
                earlier.append(_NO_EARLIER)
            continue
        all_sc = found.scores[rows]
        weak = ~is_leg & (all_sc >= WEAK_LEG)
        legs, others = world[rows][is_leg], world[rows][~is_leg]
        got = tracker.update(
            stamp,
            legs,
            sc,
            pairs,
            others if len(others) else None,
            world[rows][weak],
            all_sc[weak],
        )
        if earlier is not None:
            earlier.append(_earlier(got.history))
        if not some:  # most scans: nobody there
            out.append((_NO_XY, _NO_SCORES, _NO_IDS))
            continue
        mid, msc, lone = split_pairs(legs, sc, pairs)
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


def _earlier(history: list[tuple[int, list[tuple[int, float, float, float]]]]) -> Earlier:
    """The tracker's history of the tracks a scan confirmed, as arrays."""
    rows = [(t, x, y, s, k) for k, seen in history for t, x, y, s in seen]
    if not rows:
        return _NO_EARLIER
    t, x, y, sc, k = zip(*rows, strict=True)
    return (
        np.array(t, np.int64),
        np.column_stack([x, y]).astype(np.float64),
        np.array(sc, np.float64),
        np.array(k, np.int64),
    )


_NO_XY = np.zeros((0, 2))
_NO_SCORES = np.zeros(0)
_NO_PAIRS = np.zeros((0, 2), np.int64)
_NO_IDS = np.zeros(0, np.int64)
_NO_EARLIER: Earlier = (_NO_IDS, _NO_XY, _NO_SCORES, _NO_IDS)


def _placed(found: ScoredSegments, placed: list[Any]) -> FloatArray:
    """(S, 2) every segment's centre in the world frame (NaN where its scan has no TF), all
    at once: each scan's planar rotation and translation gathered per segment."""
    rot, shift = planar(placed)
    s = found.scan
    return np.column_stack(apply_planar(rot[s], shift[s], found.centre[:, 0], found.centre[:, 1]))


def people_in_world(
    scans: list[Scan], placed: list[Any], found: ScoredSegments
) -> list[tuple[FloatArray, IntArray]]:
    """``harstream run``'s people of a recording's scans (:func:`track_scans`: tracked in the
    world frame, where furniture stays put while the robot moves), each scan's given back in
    its laser's frame: (P, 2) centres and (P,) track ids. A scan without TF gives none."""
    tracker = PeopleTracker()
    out: list[tuple[FloatArray, IntArray]] = []
    got = track_scans(tracker, found, [s.t_ns for s in scans], placed)
    for (xy, _, ids), tr in zip(got, placed, strict=True):
        if tr is None or len(xy) == 0:
            out.append((_NO_XY, _NO_IDS))
            continue
        back = tr.inverse().apply(np.column_stack([xy, np.zeros(len(xy))]))[:, :2]
        out.append((np.asarray(back, np.float64), ids))
    return out
