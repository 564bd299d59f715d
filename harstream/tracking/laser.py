"""People tracked scan by scan: placed in the world by each scan's transform (``harstream
run``, and ``harstream legs`` when TF places the scans), or in each laser's own frame.

Where a laser stands (:mod:`harstream.perception.standing`) its own frame is a fixed one, and
its tracker gets what the world frame's gets: weak legs, which tentative tracks that walk may
take (in a moving laser's frame furniture walks too), for the tracks started since it stood.
And a track started since its laser stood and confirmed by one of its scans adds, in ``legs``
and ``eval-people``, what it saw while tentative to those scans' people, as ``harstream run``
does everywhere: a person is there from their first sighting, not from the fifth scan on. Not
where the laser moves: on the real bags of moving robots most tracks confirmed there and soon
lost were not people (negative_2, driven through an empty room: false people-scans 334 -> 497
with them; the Moving Robot bag, world frame: 23 people found and 64 false ones), while on the
standing lasers' labelled bags they were (recall 0.803 -> 0.872, precision where people were
labelled 0.981 -> 0.980, leave one bag out). ``online=True`` reports each scan's people as an
online tracker knew them then."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

from harstream.geometry.placement import apply_planar, planar
from harstream.observation import FloatArray, IntArray
from harstream.perception.legs import MAX_LEG_WIDTH, pair_list, segment
from harstream.perception.people import ScoredSegments
from harstream.perception.standing import standing
from harstream.sources.convert import Scan
from harstream.tracking.people import WEAK_LEG, PeopleTracker


def people_per_scan(
    scans: list[Scan],
    score: Callable[[npt.NDArray[np.float32]], FloatArray],
    threshold: float,
    lone_legs: bool = False,
    online: bool = False,
) -> list[dict[str, Any]]:
    """``harstream legs``'s entries: per scan its legs and the people tracked in its laser's
    frame (one tracker per frame); ``score`` maps segment features to leg probabilities.
    A standing laser's tracker gets weak legs, and unless ``online`` a track it confirms adds
    its tentative detections to their scans' people, with its confidence then."""
    stands = standing(scans)
    seg = segment(scans, max_width=MAX_LEG_WIDTH)
    scores = np.asarray(score(seg.features), np.float64).reshape(-1)
    # plain lists: a scan holds a handful of segments, and numpy's per-call cost would dominate
    c_xy, sc_all, is_leg = seg.centre.tolist(), scores.tolist(), (scores >= threshold).tolist()
    is_weak = ((scores < threshold) & (scores >= WEAK_LEG)).tolist()
    shown = np.round(np.column_stack([seg.centre, scores]), 4).tolist()  # as reported
    trackers: dict[str, PeopleTracker] = {}
    out: list[dict[str, Any]] = []
    at: dict[tuple[str, int], list[list[float]]] = {}  # a frame's scan's people, by bag time
    for rows, s, since in zip(seg.of_scan(len(scans)), scans, stands, strict=True):
        span = range(rows.start, rows.stop)
        mine = [k for k in span if is_leg[k]]
        legs = [c_xy[k] for k in mine]
        pairs = pair_list(legs) if len(legs) > 1 else []
        if s.frame not in trackers:
            trackers[s.frame] = PeopleTracker()
        weak = [k for k in span if is_weak[k]] if since is not None else []
        got = trackers[s.frame].update(
            s.t_ns,
            legs,
            [sc_all[k] for k in mine],
            pairs,
            [c_xy[k] for k in span if not is_leg[k]],
            [c_xy[k] for k in weak],
            [sc_all[k] for k in weak],
            since,
        )
        people = (
            [
                [*row, i]
                for row, i in zip(
                    np.round(np.column_stack([got.xy, got.confidence]), 4).tolist(),
                    got.ids.tolist(),
                    strict=True,
                )
            ]
            if len(got.ids)
            else []
        )
        if lone_legs:  # unpaired legs no track took, as people without a track
            paired = {k for ab in pairs for k in ab}
            lone = [k for n, k in enumerate(mine) if n not in paired]
            free = got.leg_ids.tolist()
            people += [[*shown[k], 0] for k, lid in zip(lone, free, strict=True) if lid == 0]
        at.setdefault((s.frame, s.t_ns), people)
        if got.history and since is not None and not online:
            conf = dict(zip(got.ids.tolist(), got.confidence.tolist(), strict=True))
            for tid, seen in got.history:
                if seen[0][0] < since:  # started before the laser stood
                    continue
                c = round(conf.get(tid, 0.0), 4)
                for t, x, y, _ in seen:
                    if (s.frame, t) in at:
                        at[s.frame, t].append([round(x, 4), round(y, 4), c, tid])
        out.append(
            {"t": s.t_ns, "frame": s.frame, "legs": [shown[k] for k in mine], "people": people}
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
    confidence: list[dict[int, float]] | None = None,
) -> list[tuple[FloatArray, FloatArray, IntArray]]:
    """A batch of scans' scored segments (:meth:`LaserPeople.segments`) tracked in the world
    frame, each scan placed by its transform (None: no TF). Per scan, in the world frame: the
    leg pairs, unpaired legs and weak legs that confirmed tracks took (someone seated side-on
    shows one leg; a walker's legs may score under the threshold), their scores and track
    ids; with ``lone_legs`` every other unpaired leg too (track -1). A scan without TF gives
    every pair, at NaN, with track -1. With ``earlier``, each scan appends what the tracks it
    confirmed saw while tentative (their bag times, world positions, scores and ids: a person
    glimpsed for a few seconds keeps them all); with ``confidence``, each scan appends its
    confirmed tracks' confidence by id."""
    world = _placed(found, placed)
    weak = ~found.is_leg & (found.scores >= WEAK_LEG)
    # plain lists: a scan holds a handful of segments, and numpy's per-call cost would dominate
    w_xy, c_xy, score = world.tolist(), found.centre.tolist(), found.scores.tolist()
    is_leg, is_weak = found.is_leg.tolist(), weak.tolist()
    out: list[tuple[FloatArray, FloatArray, IntArray]] = []
    for rows, stamp, tr in zip(found.rows, t_ns, placed, strict=True):
        span = range(rows.start, rows.stop)
        mine = [k for k in span if is_leg[k]]
        sc = [score[k] for k in mine]
        pairs = pair_list([c_xy[k] for k in mine]) if len(mine) > 1 else []  # as the laser saw
        if tr is None:
            n = len(pairs)
            mid_sc = [(sc[a] + sc[b]) * 0.5 for a, b in pairs]
            out.append((np.full((n, 2), np.nan), np.array(mid_sc), np.full(n, -1, np.int64)))
            if earlier is not None:
                earlier.append(_NO_EARLIER)
            if confidence is not None:
                confidence.append({})
            continue
        legs = [w_xy[k] for k in mine]
        weak_k = [k for k in span if is_weak[k]]
        got = tracker.update(
            stamp,
            legs,
            sc,
            pairs,
            [w_xy[k] for k in span if not is_leg[k]],
            [w_xy[k] for k in weak_k],
            [score[k] for k in weak_k],
        )
        if earlier is not None:
            earlier.append(_earlier(got.history))
        if confidence is not None:
            confidence.append(dict(zip(got.ids.tolist(), got.confidence.tolist(), strict=True)))
        wk = [(k, i) for k, i in zip(weak_k, got.weak_ids.tolist(), strict=True) if i > 0]
        if not mine and not wk:  # most scans: nobody there
            out.append((_NO_XY, _NO_SCORES, _NO_IDS))
            continue
        xy, kept, ids = [], [], []
        for (a, b), pid in zip(pairs, got.pair_ids.tolist(), strict=True):
            if pid > 0:
                xy.append(((legs[a][0] + legs[b][0]) * 0.5, (legs[a][1] + legs[b][1]) * 0.5))
                kept.append((sc[a] + sc[b]) * 0.5)
                ids.append(pid)
        paired = {k for ab in pairs for k in ab}
        lone = [k for k in range(len(legs)) if k not in paired]
        for k, lid in zip(lone, got.leg_ids.tolist(), strict=True):
            if lid > 0 or lone_legs:
                xy.append(legs[k])
                kept.append(sc[k])
                ids.append(lid if lid > 0 else -1)
        for k, i in wk:
            xy.append(w_xy[k])
            kept.append(score[k])
            ids.append(i)
        out.append(
            (np.array(xy, np.float64).reshape(-1, 2), np.array(kept), np.array(ids, np.int64))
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
_NO_IDS = np.zeros(0, np.int64)
_NO_EARLIER: Earlier = (_NO_IDS, _NO_XY, _NO_SCORES, _NO_IDS)


def _placed(found: ScoredSegments, placed: list[Any]) -> FloatArray:
    """(S, 2) every segment's centre in the world frame (NaN where its scan has no TF), all
    at once: each scan's planar rotation and translation gathered per segment."""
    rot, shift = planar(placed)
    s = found.scan
    return np.column_stack(apply_planar(rot[s], shift[s], found.centre[:, 0], found.centre[:, 1]))


def people_in_world(
    scans: list[Scan], placed: list[Any], found: ScoredSegments, online: bool = False
) -> list[tuple[FloatArray, IntArray]]:
    """``harstream run``'s people of a recording's scans (:func:`track_scans`: tracked in the
    world frame, where furniture stays put while the robot moves), each scan's given back in
    its laser's frame: (P, 2) centres and (P,) track ids. A scan without TF gives none.
    Unless ``online``, with what tracks a standing laser's scans confirmed saw while
    tentative, at those scans."""
    earlier: list[Earlier] | None = None if online else []
    got = track_scans(PeopleTracker(), found, [s.t_ns for s in scans], placed, earlier=earlier)
    xys = [[xy] for xy, _, _ in got]
    idss = [[ids] for _, _, ids in got]
    for j, _, xy, ids in _backfill(scans, earlier):
        xys[j].append(xy)
        idss[j].append(ids)
    out: list[tuple[FloatArray, IntArray]] = []
    for xy, ids, tr in zip(xys, idss, placed, strict=True):
        n = sum(len(a) for a in ids)
        if tr is None or n == 0:
            out.append((_NO_XY, _NO_IDS))
            continue
        out.append((_to_laser(tr, np.concatenate(xy)), np.concatenate(ids)))
    return out


def _backfill(
    scans: list[Scan], earlier: list[Earlier] | None
) -> list[tuple[int, int, FloatArray, IntArray]]:
    """Per scan k of a standing laser that confirmed tracks started since it stood, and scan j
    they were seen in while tentative: (j, k, their (N, 2) world positions there, their ids),
    in order."""
    if not earlier:
        return []
    stands = standing(scans)
    index: dict[tuple[str, int], int] = {}
    for j, s in enumerate(scans):
        index.setdefault((s.frame, s.t_ns), j)
    by_time = {t: j for (_, t), j in reversed(list(index.items()))}  # any laser's scan then
    out = []
    for k, (t, xy, _, ids) in enumerate(earlier):
        since = stands[k]
        if not len(t) or since is None:
            continue
        frame = scans[k].frame
        js = np.array([index.get((frame, v), by_time.get(v, -1)) for v in t.tolist()])
        for i in np.unique(ids[t < since]):  # tracks started before the laser stood
            js[ids == i] = -1
        out += [(j, k, xy[js == j], ids[js == j]) for j in dict.fromkeys(js.tolist()) if j >= 0]
    return out


def _to_laser(tr: Any, xy: FloatArray) -> FloatArray:
    """World positions (N, 2) back in the frame of the laser ``tr`` placed."""
    return np.asarray(tr.inverse().apply(np.column_stack([xy, np.zeros(len(xy))]))[:, :2])


def legs_in_world(
    scans: list[Scan],
    placed: list[Any],
    found: ScoredSegments,
    lone_legs: bool = False,
    online: bool = False,
) -> list[dict[str, Any]]:
    """``harstream legs``'s entries (as :func:`people_per_scan`'s, in each laser's frame) for
    scans tracked in the world frame as ``harstream run`` tracks them (:func:`track_scans`):
    a person is where the scan saw them (a pair's midpoint, or a leg), in the scans whose legs
    a confirmed track took, with that track's confidence; a scan without TF lists its legs
    and no people. With ``lone_legs``, the unpaired legs no track took, as track 0. Unless
    ``online``, what tracks a standing laser's scans confirmed saw while tentative joins
    those scans' people, with the track's confidence when it was confirmed."""
    conf: list[dict[int, float]] = []
    earlier: list[Earlier] | None = None if online else []
    got = track_scans(
        PeopleTracker(), found, [s.t_ns for s in scans], placed, lone_legs, earlier, conf
    )
    out = []
    for s, rows, tr, (xy, sc, ids), c in zip(scans, found.rows, placed, got, conf, strict=True):
        legs = found.is_leg[rows]
        seen = np.column_stack([found.centre[rows][legs], found.scores[rows][legs]])
        people: list[list[float]] = []
        if tr is not None and len(xy):
            back = _to_laser(tr, xy)
            val = [
                c.get(i, 0.0) if i > 0 else p
                for i, p in zip(ids.tolist(), sc.tolist(), strict=True)
            ]
            rows_out = np.round(np.column_stack([back, val]), 4).tolist()
            people = [[*r, max(i, 0)] for r, i in zip(rows_out, ids.tolist(), strict=True)]
        out.append(
            {
                "t": s.t_ns,
                "frame": s.frame,
                "legs": np.round(seen, 4).tolist(),
                "people": people,
            }
        )
    for j, k, xy, ids in _backfill(scans, earlier):
        tr = placed[j]
        if tr is not None:
            back = np.round(_to_laser(tr, xy), 4).tolist()
            c = conf[k]
            out[j]["people"] += [
                [*r, round(c.get(i, 0.0), 4), i] for r, i in zip(back, ids.tolist(), strict=True)
            ]
    return out


def legs_entries(
    scans: list[Scan],
    placed: list[Any] | None,
    score: Callable[[npt.NDArray[np.float32]], FloatArray],
    threshold: float,
    segments: Callable[[list[Scan]], ScoredSegments],
    lone_legs: bool = False,
    online: bool = False,
) -> list[dict[str, Any]]:
    """``harstream legs``'s entries, in scan order: the scans of every laser TF places (any of
    its scans) tracked in the world frame (:func:`legs_in_world`, ``segments`` scoring them as
    ``run`` does), the others' in their laser's own frame (:func:`people_per_scan`)."""
    where = placed if placed is not None else [None] * len(scans)
    world = {s.frame for s, tr in zip(scans, where, strict=True) if tr is not None}
    w = [k for k, s in enumerate(scans) if s.frame in world]
    own = [k for k, s in enumerate(scans) if s.frame not in world]
    out: list[dict[str, Any]] = [{}] * len(scans)
    if w:
        assert placed is not None
        ws = [scans[k] for k in w]
        got = legs_in_world(ws, [placed[k] for k in w], segments(ws), lone_legs, online)
        for k, e in zip(w, got, strict=True):
            out[k] = e
    if own:
        got = people_per_scan([scans[k] for k in own], score, threshold, lone_legs, online)
        for k, e in zip(own, got, strict=True):
            out[k] = e
    return out
