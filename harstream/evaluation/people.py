"""People per scan against truth: CLEAR-MOT and per-scan recall and precision.

Truth is a list of scans, each with the people in view: id, centre (the hypotheses' frame),
how many laser returns fell on their better-seen leg and what they were doing. A person counts
as **visible** in a scan when at least ``min_beams`` returns fell on one leg (the detector's
smallest segment: fewer returns make no segment at all); people in view with fewer are *don't
care*: a hypothesis on them is neither right nor a false alarm, missing them is
no miss (a tracker coasting through an occlusion is not punished, nor rewarded).

Matching follows Bernardin and Stiefelhagen (2008, "Evaluating multiple object tracking
performance: the CLEAR MOT metrics"): a truth–hypothesis pair matched in the previous scan is
kept while they stay within ``radius``; the rest are matched by optimal assignment on distance,
gated at ``radius``; a visible person matched to another track id than last time is an id
switch. MOTA = 1 - (misses + false alarms + id switches) / visible people; MOTP = the mean
distance of the matches. Recall and precision are per scan, pooled over scans.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import linear_sum_assignment

from harstream.errors import SourceError, read_json
from harstream.observation import FloatArray, IntArray

RADIUS = 0.5  # metres: a hypothesis this close to a person found them
BENCHMARK_RADIUS = 0.75  # metres: leg_tracker_benchmarks' clear_mot.py (ICRA 2015's tables)
MIN_BEAMS = 3  # returns on a person's better-seen leg for them to count as visible
STATES = {1: "standing", 2: "walking", 3: "sitting"}  # the simulator's states
FORMAT = "harstream.people-truth/1"


@dataclass(frozen=True)
class TruthScan:
    """One scan's people: ids (N,), centres (N, 2), returns on their better-seen leg (N,), state
    (N,) (0 when unknown)."""

    t_ns: int
    ids: IntArray
    xy: FloatArray
    beams: IntArray
    state: IntArray


@dataclass(frozen=True)
class HypScan:
    """One scan's reported people: centres (M, 2) and track ids (M,)."""

    t_ns: int
    xy: FloatArray
    ids: IntArray


@dataclass
class MotScore:
    """CLEAR-MOT counts over a recording."""

    scans: int = 0
    visible: int = 0
    matches: int = 0
    misses: int = 0
    false_alarms: int = 0
    id_switches: int = 0
    distance: float = 0.0
    by_state: dict[str, list[int]] = field(default_factory=dict)  # state -> [visible, matched]
    unmatched_scans: int = 0  # truth scans no hypothesis scan was found for

    @property
    def mota(self) -> float:
        return 1.0 - (self.misses + self.false_alarms + self.id_switches) / max(self.visible, 1)

    @property
    def motp(self) -> float:
        return self.distance / self.matches if self.matches else float("nan")

    @property
    def recall(self) -> float:
        return self.matches / self.visible if self.visible else float("nan")

    @property
    def precision(self) -> float:
        n = self.matches + self.false_alarms
        return self.matches / n if n else float("nan")

    def state_recall(self, name: str) -> float:
        seen, got = self.by_state.get(name, [0, 0])
        return got / seen if seen else float("nan")

    def __add__(self, other: MotScore) -> MotScore:
        """Two recordings' counts pooled."""
        states = {k: list(v) for k, v in self.by_state.items()}
        for k, (seen, got) in other.by_state.items():
            row = states.setdefault(k, [0, 0])
            row[0] += seen
            row[1] += got
        return MotScore(
            self.scans + other.scans,
            self.visible + other.visible,
            self.matches + other.matches,
            self.misses + other.misses,
            self.false_alarms + other.false_alarms,
            self.id_switches + other.id_switches,
            self.distance + other.distance,
            states,
            self.unmatched_scans + other.unmatched_scans,
        )

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready counts and rates."""
        return {
            "scans": self.scans,
            "visible": self.visible,
            "matches": self.matches,
            "misses": self.misses,
            "false_alarms": self.false_alarms,
            "id_switches": self.id_switches,
            "mota": self.mota,
            "motp": _or_none(self.motp),
            "recall": _or_none(self.recall),
            "precision": _or_none(self.precision),
            "by_state": {k: {"visible": v[0], "matched": v[1]} for k, v in self.by_state.items()},
            "unmatched_scans": self.unmatched_scans,
        }


def _or_none(v: float) -> float | None:
    return None if math.isnan(v) else v


def clear_mot(
    truth: Iterable[TruthScan],
    hyps: Iterable[HypScan],
    radius: float = RADIUS,
    min_beams: int = MIN_BEAMS,
) -> MotScore:
    """Score hypotheses against truth scan by scan (paired by stamp, see :func:`pair_scans`)."""
    score = MotScore()
    kept: dict[int, int] = {}  # person -> track matched in the previous scan
    last: dict[int, int] = {}  # person -> the last track a visible match gave them
    for gt, hy in pair_scans(list(truth), list(hyps), score):
        score.scans += 1
        care = gt.beams >= min_beams
        d = np.hypot(*(gt.xy[:, None, :] - hy.xy[None, :, :]).transpose(2, 0, 1))
        pairs: dict[int, int] = {}  # truth row -> hypothesis row
        for i, pid in enumerate(gt.ids.tolist()):  # keep last scan's pairs still close
            same = np.flatnonzero(hy.ids == kept.get(pid, -1))
            if len(same) and d[i, same[0]] <= radius:
                pairs[i] = int(same[0])
        free_t = [i for i in range(len(gt.ids)) if i not in pairs]
        used = set(pairs.values())
        free_h = [j for j in range(len(hy.ids)) if j not in used]
        if free_t and free_h:
            sub = d[np.ix_(free_t, free_h)]
            cost = np.where(sub <= radius, sub, 1e6)
            rows, cols = linear_sum_assignment(cost)
            for r, c in zip(rows, cols, strict=True):
                if sub[r, c] <= radius:
                    pairs[free_t[r]] = free_h[c]
        kept = {}
        for i, j in pairs.items():
            pid, tid = int(gt.ids[i]), int(hy.ids[j])
            kept[pid] = tid
            if not care[i]:
                continue
            score.matches += 1
            score.distance += float(d[i, j])
            if pid in last and last[pid] != tid:
                score.id_switches += 1
            last[pid] = tid
        matched_t = np.zeros(len(gt.ids), bool)
        matched_t[list(pairs)] = True
        matched_h = np.zeros(len(hy.ids), bool)
        matched_h[list(pairs.values())] = True
        score.visible += int(care.sum())
        score.misses += int((care & ~matched_t).sum())
        score.false_alarms += int((~matched_h).sum())
        for s, m in zip(gt.state[care].tolist(), matched_t[care].tolist(), strict=True):
            row = score.by_state.setdefault(STATES.get(s, "unknown"), [0, 0])
            row[0] += 1
            row[1] += int(m)
    return score


def within_bearings(scans: list[Any], lo_deg: float, hi_deg: float) -> list[Any]:
    """Truth or hypothesis scans with only the people whose bearing (atan2(y, x) in the laser
    frame, degrees) lies in [lo_deg, hi_deg]: leg_tracker_benchmarks' ``constrain_to_specific_
    angle``, which its general-tracking benchmarks (Moving and Stationary Robot) set to
    [-80, 12] for truth and tracks alike."""
    out = []
    for s in scans:
        a = np.degrees(np.arctan2(s.xy[:, 1], s.xy[:, 0])) if len(s.xy) else np.zeros(0)
        keep = (a >= lo_deg) & (a <= hi_deg)
        if keep.all():
            out.append(s)
            continue
        rows = {k: getattr(s, k)[keep] for k in ("ids", "xy", "beams", "state") if hasattr(s, k)}
        out.append(replace(s, **rows))
    return out


def pair_scans(
    truth: list[TruthScan], hyps: list[HypScan], score: MotScore, tolerance_ns: int = 50_000_000
) -> list[tuple[TruthScan, HypScan]]:
    """Each truth scan with the hypothesis scan of the nearest stamp (within ``tolerance_ns``);
    truth scans without one are counted in ``score.unmatched_scans`` and left out."""
    if not hyps:
        score.unmatched_scans += len(truth)
        return []
    stamps = np.array([h.t_ns for h in hyps], np.int64)
    order = np.argsort(stamps, kind="stable")
    stamps = stamps[order]
    out = []
    for gt in truth:
        k = int(np.searchsorted(stamps, gt.t_ns))
        best = min(
            (c for c in (k - 1, k) if 0 <= c < len(stamps)), key=lambda c: abs(stamps[c] - gt.t_ns)
        )
        if abs(int(stamps[best]) - gt.t_ns) <= tolerance_ns:
            out.append((gt, hyps[int(order[best])]))
        else:
            score.unmatched_scans += 1
    return out


def read_people_truth(path: Path) -> list[TruthScan]:
    """Truth scans from a simulator truth file (its ``laser_people``) or a file of this
    module's format: ``{"format": "harstream.people-truth/1", "scans": [[t_ns, [[id, x, y
    (, beams, state)], ...]], ...]}`` (beams default to visible, state to unknown)."""
    doc = read_json(path, "JSON truth file")
    if isinstance(doc, dict) and isinstance(doc.get("laser_people"), dict):
        doc = doc["laser_people"]
    elif not (isinstance(doc, dict) and doc.get("format") == FORMAT):
        raise SourceError(
            f"{path}: no people truth (a simulator truth file with laser_people, or {FORMAT})"
        )
    scans = doc.get("scans")
    if not isinstance(scans, list):
        raise SourceError(f"{path}: 'scans' must be a list of [t_ns, people]")
    out = []
    for k, item in enumerate(scans):
        try:
            t, people = item
            rows = [list(p) for p in people]
            if any(len(r) not in (3, 5) for r in rows):
                raise ValueError("a person is [id, x, y] or [id, x, y, beams, state]")
            full = [r if len(r) == 5 else [*r, MIN_BEAMS, 0] for r in rows]
            a = np.array(full, np.float64).reshape(-1, 5)
            if not np.isfinite(a).all():
                raise ValueError("not finite")
            out.append(
                TruthScan(
                    int(t),
                    a[:, 0].astype(np.int64),
                    a[:, 1:3].copy(),
                    a[:, 3].astype(np.int64),
                    a[:, 4].astype(np.int64),
                )
            )
        except (TypeError, ValueError) as err:
            raise SourceError(
                f"{path}: scan {k} is not [t_ns, [[id, x, y, ...], ...]] ({err})"
            ) from err
    return out


def truth_from_labels(
    t_ns: list[int], labels: list[FloatArray | None], pair_gap: float = 0.5
) -> list[TruthScan]:
    """People from labelled leg centres (leg_tracker's bags): per scan, legs paired nearest
    first within ``pair_gap`` (a person at the midpoint), an unpaired leg a person of its own.
    Ids are not known: every person of every scan gets a new one (no id switches counted)."""
    from harstream.perception.legs import pair_indices

    out, next_id = [], 1
    for t, lab in zip(t_ns, labels, strict=True):
        legs = np.zeros((0, 2)) if lab is None else np.asarray(lab, np.float64).reshape(-1, 2)
        pairs = pair_indices(legs, pair_gap)
        lone = np.ones(len(legs), bool)
        lone[pairs.reshape(-1)] = False
        xy = np.vstack([legs[pairs].mean(axis=1).reshape(-1, 2), legs[lone]])
        n = len(xy)
        ids = np.arange(next_id, next_id + n, dtype=np.int64)
        out.append(TruthScan(int(t), ids, xy, np.full(n, MIN_BEAMS), np.zeros(n, np.int64)))
        next_id += n
    return out


def where_labelled(
    hyps: list[HypScan],
    truth: list[TruthScan],
    lo: FloatArray,
    hi: FloatArray,
    radius: float = RADIUS,
) -> list[HypScan]:
    """The hypotheses a bag labelled in one region only can judge: those inside the box
    ``lo``..``hi`` and those within ``radius`` of a person labelled in their scan. leg_tracker's
    positive bags label the legs inside a box in front of the laser; a track outside it is no
    one's false alarm: on positive_4 every track outside it lies on a spot the laser saw empty
    when the recording began, most of them empty again within seconds (people coming and
    going, not furniture)."""
    out = []
    for h, t in zip(hyps, truth, strict=True):
        keep = ((h.xy >= lo) & (h.xy <= hi)).all(axis=1)
        if len(t.xy) and len(h.xy):
            keep |= (np.hypot(*(h.xy[:, None, :] - t.xy[None]).transpose(2, 0, 1)) <= radius).any(1)
        out.append(HypScan(h.t_ns, h.xy[keep], h.ids[keep]))
    return out


def hyps_from_legs(entries: list[dict[str, Any]]) -> list[HypScan]:
    """``harstream legs`` entries as hypothesis scans (its confirmed people)."""
    out = []
    for e in entries:
        rows = np.array(e["people"], np.float64).reshape(-1, 4)
        out.append(HypScan(int(e["t"]), rows[:, :2].copy(), rows[:, 3].astype(np.int64)))
    return out


# ---------------------------------------------------------------- truth on a topic
PERSON_TYPES = ("leg_tracker/msg/Person", "leg_tracker/msg/PersonArray")
VISIBLE = 1 << 30  # an annotated person's "returns": annotated is visible, whatever min_beams


def is_person_type(msgtype: str) -> bool:
    """Whether a topic's type is leg_tracker's Person or PersonArray (benchmark truth)."""
    from harstream.sources.types import normalise_type

    return normalise_type(msgtype) in PERSON_TYPES


def truth_from_people_messages(
    scan_t: list[int], msgs: Iterable[tuple[int, Any]], tolerance_ns: int = 50_000_000
) -> tuple[list[TruthScan], int]:
    """Truth scans from leg_tracker_benchmarks' annotations: (bag time, message) pairs of
    Person (pose, id) or PersonArray messages, which carry no header.

    The frame is the laser's: on ``general_tracking_moving_1`` the annotations lie on the scan's
    returns (median 0.15 m from the nearest one, 75 % within 0.3 m; in base_link 0.83 m, odom
    24 m), and five scans later they no longer do (0.76 m). Their bag time is the stamp of the
    scan they annotate (within 10 ms; the scan's own bag time is 64 ms later), so each person
    joins the scan whose header stamp (``scan_t``) is nearest, within ``tolerance_ns``. Every
    scan is a truth scan, empty where nobody was annotated, as the benchmark's own scorer
    (``clear_mot.py``) counts a false positive on every scan. Returns the scans and how many
    people had no scan near."""
    stamps = np.asarray(scan_t, np.int64)
    rows: list[list[tuple[int, float, float]]] = [[] for _ in scan_t]
    lost = 0
    for t, msg in msgs:
        people = getattr(msg, "people", None)
        for p in people if people is not None else [msg]:
            k = int(np.searchsorted(stamps, t))
            near = [c for c in (k - 1, k) if 0 <= c < len(stamps)]
            best = min(near, key=lambda c: abs(int(stamps[c]) - t)) if near else -1
            if best < 0 or abs(int(stamps[best]) - t) > tolerance_ns:
                lost += 1
                continue
            rows[best].append((int(p.id), float(p.pose.position.x), float(p.pose.position.y)))
    out = []
    for t, r in zip(scan_t, rows, strict=True):
        a = np.array(r, np.float64).reshape(-1, 3)
        n = len(a)
        ids, xy = a[:, 0].astype(np.int64), a[:, 1:].copy()
        out.append(TruthScan(int(t), ids, xy, np.full(n, VISIBLE), np.zeros(n, np.int64)))
    return out, lost
