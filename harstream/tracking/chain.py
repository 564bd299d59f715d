"""Detections chained into tracks: nearest neighbour within a gate that grows with the gap.

Detections arrive a sensor message at a time (a scan, a camera frame, a positions message, or
one time stamp of a position file). Each is matched to a live track by an optimal assignment
(``scipy.optimize.linear_sum_assignment``) on their distances, gated:

* a track last seen ``dt`` seconds ago takes a detection within ``gate + max_speed * dt``
  metres, for ``dt`` up to ``max_gap_s`` — ``gate + FIRST_SPEED * dt`` while it has been seen
  once: a single detection may be a false alarm, and a person who comes into view just after
  it must not inherit it (a walk of 2.5 m/s from it is a jump no one made; the false start
  then reads as motion, and the sitter's first seconds as transit: given-noisy floors);
* after that, for up to ``still_gap_s``, only a detection within ``still_gate`` of where the
  track was last seen: a person sitting still whom the robot looks at again a minute later is
  the same track (a passer-by who ends up there is harmless: his own speed decides his dwell).

The gate covers a noisy detector's scatter: with 20 cm of noise (given-noisy floors) two
detections of someone sitting still, 0.1 s apart, are farther apart than a 0.4 m gate allows
(0.65 m at 10 Hz) 7 % of the time (their distance is Rayleigh, σ 0.28 m), and each time a second
track may start on the same person; a spare, unfed, takes a false alarm or a passer-by metres
off (its gate grows with its gap) and jumps back, and the sitter's seconds read as motion. At
0.7 m that is 0.4 % (the test: 87 % of a sitter's third detections joined its track at 0.4 m,
over 98 % at 0.7 m). Seed 428's desk S2.3 (given-noisy): 78 tracks touched it at 0.4 m, 38 at
0.7 m, and its transit detections went from 268 to 165 (looked-at seeds 410-429, given-noisy: 49
-> 51 of 55 places).

Detections left over start new tracks; ids are 1, 2, ... in order of appearance. This is the
simplest tracker the dwell/transit split needs, for the camera and given positions; laser legs
have a people tracker of their own (:mod:`harstream.tracking.people`).

>>> chain = TrackChainer()
>>> chain.update(0, np.array([[0.0, 0.0], [5.0, 0.0]])).tolist()
[1, 2]
>>> chain.update(500_000_000, np.array([[5.1, 0.1], [0.2, 0.0]])).tolist()
[2, 1]
"""

from __future__ import annotations

import numpy as np

from harstream.errors import require_positive
from harstream.observation import FloatArray, IntArray

NS = 1_000_000_000
GATE = 0.7  # metres between two consecutive detections of a person (noise: above), plus ...
MAX_SPEED = 2.5  # ... m/s times the time between them
FIRST_SPEED = 1.5  # ... for a track seen once: a brisk walk
MAX_GAP_S = 2.0
STILL_GATE = 0.5
STILL_GAP_S = 60.0
_FAR = 1e6


class TrackChainer:
    """Online nearest-neighbour chaining of timed detections into tracks (see the module)."""

    def __init__(
        self,
        *,
        gate: float = GATE,
        max_speed: float = MAX_SPEED,
        max_gap_s: float = MAX_GAP_S,
        still_gate: float = STILL_GATE,
        still_gap_s: float = STILL_GAP_S,
    ) -> None:
        require_positive(
            gate=gate,
            max_speed=max_speed,
            max_gap_s=max_gap_s,
            still_gate=still_gate,
            still_gap_s=still_gap_s,
        )
        self.gate, self.max_speed, self.max_gap_s = gate, max_speed, max_gap_s
        self.still_gate, self.still_gap_s = still_gate, still_gap_s
        self.next_id = 1
        self._id = np.zeros(0, np.int64)
        self._t = np.zeros(0, np.int64)
        self._xy = np.zeros((0, 2))
        self._once = np.zeros(0, bool)  # seen once so far

    @property
    def n_live(self) -> int:
        """Tracks that may still take a detection."""
        return len(self._id)

    def update(self, t_ns: int, xy: FloatArray) -> IntArray:
        """Track ids (N,) of the detections (N, 2) metres seen at bag time ``t_ns``."""
        pts = np.asarray(xy, np.float64).reshape(-1, 2)
        keep = (t_ns - self._t) <= self.still_gap_s * NS
        self._id, self._t, self._xy = self._id[keep], self._t[keep], self._xy[keep]
        self._once = self._once[keep]
        ids = np.zeros(len(pts), np.int64)
        if len(pts) == 0:
            return ids
        taken = np.zeros(len(pts), bool)
        if len(self._id):
            dt = (t_ns - self._t) / NS
            dist = np.hypot(*(pts[:, None, :] - self._xy[None, :, :]).transpose(2, 0, 1))
            recent = dt <= self.max_gap_s
            speed = np.where(self._once, min(FIRST_SPEED, self.max_speed), self.max_speed)
            gate = np.where(recent, self.gate + speed * dt, self.still_gate)
            cost = np.where(dist <= gate[None, :], dist + np.where(recent, 0.0, 1.0), _FAR)
            rows, cols = assign(cost)
            ids[rows] = self._id[cols]
            self._t[cols] = t_ns
            self._xy[cols] = pts[rows]
            self._once[cols] = False
            taken[rows] = True
        new = np.flatnonzero(~taken)
        if len(new):
            fresh = np.arange(self.next_id, self.next_id + len(new), dtype=np.int64)
            self.next_id += len(new)
            ids[new] = fresh
            self._id = np.r_[self._id, fresh]
            self._t = np.r_[self._t, np.full(len(new), t_ns, np.int64)]
            self._xy = np.vstack([self._xy, pts[new]])
            self._once = np.r_[self._once, np.ones(len(new), bool)]
        return ids


def assign(cost: FloatArray, far: float = _FAR) -> tuple[IntArray, IntArray]:
    """The optimal assignment of rows to columns, pairs costing ``far`` or more left out
    (mutual nearest neighbours, the common case, need no search)."""
    if cost.size == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    best_col = cost.argmin(axis=1)
    best_row = cost.argmin(axis=0)
    rows = np.arange(cost.shape[0])
    mutual = best_row[best_col] == rows
    if mutual.all() or cost.shape[0] == 1:
        ok = cost[rows, best_col] < far
        return rows[ok], best_col[ok]
    from scipy.optimize import linear_sum_assignment  # rarely needed, 0.25 s to import

    r, c = linear_sum_assignment(cost)
    ok = cost[r, c] < far
    return r[ok].astype(np.int64), c[ok].astype(np.int64)


def chain_tracks(t_ns: IntArray, xy: FloatArray, chainer: TrackChainer | None = None) -> IntArray:
    """Track ids (N,) for detections given all at once (chained in time order, one time stamp
    at a time; input order is kept in the result)."""
    t = np.asarray(t_ns, np.int64)
    pts = np.asarray(xy, np.float64).reshape(-1, 2)
    chain = chainer or TrackChainer()
    ids = np.zeros(len(t), np.int64)
    order = np.argsort(t, kind="stable")
    bounds = np.flatnonzero(np.diff(t[order])) + 1
    for group in np.split(order, bounds):
        if len(group):
            ids[group] = chain.update(int(t[group[0]]), pts[group])
    return ids
