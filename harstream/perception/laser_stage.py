"""The laser stage of a run: a batch of scans in, the people they show placed in the world out,
with what each scan looked at (for the presence method's coverage) and the scans to draw.

Every ``scan_every``-th scan is used. People come from the leg classifier, tracked scan by scan
in the world (presence method: each person keeps a track id; when a track is confirmed, what
it saw while tentative is reported too, at its own bag times: a robot passing a desk lights
its sitter for a few seconds, and a pass must not lose the seconds before the track was sure)
or as they are (thesis method).
Each position stands for the seconds since its laser's previous scan; a laser's view is taken
once per VIEW_NS of bag time (consecutive scans agree); scans are drawn at ``log_gap_ns``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from harstream.geometry.placement import Placement, apply2
from harstream.observation import FloatArray, IntArray
from harstream.perception.people import LaserPeople
from harstream.presence.coverage import View, scan_views
from harstream.presence.params import MAX_PERIOD_S
from harstream.sources import convert
from harstream.tracking.laser import Earlier, track_scans
from harstream.tracking.people import PeopleTracker

NS = 1_000_000_000
VIEW_NS = 200_000_000  # a laser's coverage is taken from one scan per 0.2 s of bag time


class Periods:
    """Seconds a message stands for: the time since the last one of its key (at most
    MAX_PERIOD_S; the first one of a key stands for none)."""

    def __init__(self) -> None:
        self._last: dict[str, int] = {}

    def __call__(self, key: str, t_ns: int) -> float:
        last = self._last.get(key)
        self._last[key] = t_ns
        return 0.0 if last is None else min(max(t_ns - last, 0) / NS, MAX_PERIOD_S)


@dataclass
class LaserBatch:
    """What a batch of scans gave: positions (world; NaN and ``unplaced`` where no transform
    placed them), the seconds each stands for and its track id (presence); views
    with their seconds and times; the scans to draw (world points) and their times."""

    n_scans: int
    t_ns: IntArray
    xy: FloatArray
    score: FloatArray
    unplaced: np.ndarray
    seconds: FloatArray
    track: IntArray | None
    reach: FloatArray = field(default_factory=lambda: np.zeros(0))  # per position: its scan's
    views: list[View] = field(default_factory=list)
    view_s: list[float] = field(default_factory=list)
    view_t: list[int] = field(default_factory=list)
    drawn_t: list[int] = field(default_factory=list)
    drawn: list[FloatArray] = field(default_factory=list)


class LaserStage:
    """Scans -> placed people, views and scans to draw (see the module).

    Args:
        laser: the leg classifier; tracked: track people (presence method) or not (thesis).
        scan_every: use every n-th scan; reach: how far a laser's view counts (m; None: as
            far as the scanner finds legs, :func:`harstream.presence.reach.laser_reach`).
        views: whether views are wanted; log_gap_ns: bag time between drawn scans (None:
            no scan is drawn).
    """

    def __init__(
        self,
        laser: LaserPeople,
        tracked: bool,
        scan_every: int,
        reach: float | None,
        views: bool,
        log_gap_ns: int | None,
        periods: Periods,
        lone_legs: bool = False,
    ) -> None:
        self.laser, self.tracked, self.scan_every = laser, tracked, scan_every
        self.reach, self.views, self.log_gap_ns = reach, views, log_gap_ns
        self.periods, self.lone_legs = periods, lone_legs
        self.people = PeopleTracker()
        self._seen = 0
        self._next_view: dict[str, int] = {}
        self._next_log = -(1 << 62)
        self._reaches: dict[tuple[float, ...], float] = {}
        self.reach_by_frame: dict[str, float] = {}  # metres each laser observed to, as used

    def _reach(self, scan: Any) -> float:
        """Metres this scan observes people: the reach given, else its scanner's."""
        if self.reach is not None:
            return self.reach
        from harstream.presence.reach import laser_reach

        a = scan.angles
        first, last = (float(a[0]), float(a[-1])) if len(a) else (0.0, 0.0)
        key = (float(len(a)), first, last, float(scan.range_max))
        got = self._reaches.get(key)
        if got is None:  # one per laser
            got = self._reaches[key] = laser_reach(a, scan.range_max)
        return got

    def __call__(self, msgs: list[Any], place: Placement) -> LaserBatch | None:
        """A batch of LaserScan messages, in order; None when none of them is used."""
        used = []
        for msg in msgs:
            self._seen += 1
            if (self._seen - 1) % self.scan_every == 0:
                used.append(msg)
        if not used:
            return None
        scans = convert.laser_scans(used)
        placed = [place.transform(s.frame, s.t_ns) for s in scans]
        stamps = [s.t_ns for s in scans]
        found: list[tuple[FloatArray, FloatArray, IntArray | None]] = []
        earlier: list[Earlier] = []
        if self.tracked:
            found += track_scans(
                self.people, self.laser.segments(scans), stamps, placed, self.lone_legs, earlier
            )
        else:
            for (people, pscore), tr in zip(self.laser(scans), placed, strict=True):
                found.append((_in_world(tr, people), pscore, None))
        out = LaserBatch(len(scans), *_NONE)
        ts, xys, scs, reasons, secs, ids, reaches = [], [], [], [], [], [], []
        viewed: list[tuple[Any, Any, float]] = []
        for k, ((xy, pscore, track), s, tr) in enumerate(zip(found, scans, placed, strict=True)):
            period = self.periods("scan:" + s.frame, s.t_ns)
            reach = self.reach_by_frame[s.frame] = self._reach(s)
            if tr is not None and self.log_gap_ns is not None and s.t_ns >= self._next_log:
                self._next_log = s.t_ns + self.log_gap_ns
                out.drawn_t.append(s.t_ns)
                out.drawn.append(apply2(tr, s.points[np.isfinite(s.ranges)]))
            if tr is not None and self.views and s.t_ns >= self._next_view.get(s.frame, s.t_ns):
                self._next_view[s.frame] = s.t_ns + VIEW_NS  # what the laser looked at
                seconds = self.periods("view:" + s.frame, s.t_ns)
                if seconds > 0:
                    viewed.append((tr, s, reach))
                    out.view_s.append(seconds)
                    out.view_t.append(s.t_ns)
            if earlier and len(earlier[k][0]):  # tracks this scan confirmed: what they saw
                et, exy, esc, eid = earlier[k]
                ts.append(et)
                scs.append(esc)
                secs.append(np.full(len(et), period))
                ids.append(eid)
                xys.append(exy)
                reasons.append(np.zeros(len(et), bool))
                reaches.append(np.full(len(et), reach))
            if len(xy) == 0:
                continue
            ts.append(np.full(len(xy), s.t_ns, np.int64))
            scs.append(pscore)
            secs.append(np.full(len(xy), period))
            if track is not None:
                ids.append(track)
            xys.append(xy)
            reasons.append(np.full(len(xy), tr is None))
            reaches.append(np.full(len(xy), reach))
        views: list[View | None] = [None] * len(viewed)
        for r in {v[2] for v in viewed}:  # one call per reach (one per laser), in scan order
            ks = [k for k, v in enumerate(viewed) if v[2] == r]
            got = scan_views([viewed[k][0] for k in ks], [viewed[k][1] for k in ks], r)
            for k, view in zip(ks, got, strict=True):
                views[k] = view
        out.views = [v for v in views if v is not None]
        if ts:
            out.t_ns, out.xy, out.score = (
                np.concatenate(ts),
                np.concatenate(xys),
                np.concatenate(scs),
            )
            out.unplaced, out.seconds = np.concatenate(reasons), np.concatenate(secs)
            out.reach = np.concatenate(reaches)
            out.track = np.concatenate(ids) if ids else None
        return out


def _in_world(tr: Any, xy: FloatArray) -> FloatArray:
    """Points of a scan in the world (NaN without a transform)."""
    return np.full((len(xy), 2), np.nan) if tr is None else apply2(tr, xy)


_NONE = (
    np.zeros(0, np.int64),
    np.zeros((0, 2)),
    np.zeros(0),
    np.zeros(0, bool),
    np.zeros(0),
    None,
)
