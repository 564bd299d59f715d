"""People tracked from laser legs: a constant-velocity Kalman filter per person.

One scan at a time, in one frame (the laser's for ``harstream legs``, the world's for
``harstream run``), :meth:`PeopleTracker.update` takes the scan's leg pairs (a person at their
midpoint) and its unpaired legs, and

1. predicts every track to the scan's time (state x, y, vx, vy; white-noise acceleration); a
   track not seen for a while slows down (its velocity decays with ``coast_s``), so a seated
   person who is hidden for a few scans stays where they were;
2. assigns pairs to tracks optimally (``scipy.optimize.linear_sum_assignment``) on their
   distance, gated by the innovation (Mahalanobis distance² ≤ ``gate_chi2``) and by ``gate_m``;
   then the tracks left over take unpaired legs the same way (a person seen side-on, or with one
   leg hidden behind the other, shows the laser one leg: it keeps the track, never starts one);
3. updates the matched tracks, and their confidence c ← 0.95 c + 0.05 d (d: the detection's
   leg probability, 0 when missed; leg_tracker's rule);
4. starts a tentative track at every pair left over, unless the spot is *static clutter*: a
   cell (``clutter_cell``) where segments that are not legs keep being seen (a decaying count
   of them against the count of legs seen there) — a chair or table leg the classifier
   sometimes takes for a leg. Seated people do not move, so motion is never required;
5. confirms a track after ``confirm_hits`` hits with c ≥ ``confirm_c``, and drops a track not
   seen for ``drop_s`` (a still one for ``drop_still_s``).

Ids are 1, 2, ... in order of creation; a confirmed track keeps its id until dropped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from harstream.errors import ParameterError
from harstream.observation import FloatArray, IntArray
from harstream.presence.tiles import TileGrid
from harstream.tracking.chain import assign

NS = 1_000_000_000
ACCEL = 2.0  # m/s^2: spectral density of the white-noise acceleration (walking people)
PAIR_NOISE = 0.06  # metres: a leg pair's midpoint against the person's centre
LEG_NOISE = 0.15  # metres: one leg against the person's centre
GATE_CHI2 = 9.21  # 99 % of a 2-D Gaussian innovation
GATE_M = 0.8  # and never farther than this
ALPHA = 0.95  # confidence smoothing (leg_tracker)
CONFIRM_HITS = 3
CONFIRM_C = 0.1
DROP_S = 1.0
DROP_STILL_S = 4.0  # a person standing or sitting still may vanish behind someone for longer
STILL_SPEED = 0.3  # m/s
COAST_S = 0.5  # velocity decay time constant while unseen
CLUTTER_CELL = 0.15  # metres
CLUTTER_HALF_LIFE_S = 30.0
CLUTTER_MIN = 5.0  # non-leg sightings (decayed) that make a cell clutter ...
CLUTTER_SHARE = 0.5  # ... when they are at least this share of all sightings there
_FAR = 1e9


@dataclass
class Tracked:
    """What one scan gave: per pair and per unpaired leg (in the order of the legs) the
    confirmed track that took it (0: none, or a tentative track), and the confirmed tracks
    after the update (ids, filtered positions, confidence)."""

    pair_ids: IntArray
    leg_ids: IntArray
    ids: IntArray = field(default_factory=lambda: np.zeros(0, np.int64))
    xy: FloatArray = field(default_factory=lambda: np.zeros((0, 2)))
    confidence: FloatArray = field(default_factory=lambda: np.zeros(0))


class PeopleTracker:
    """Multi-person tracking from legs (see the module docstring)."""

    def __init__(
        self,
        *,
        gate_chi2: float = GATE_CHI2,
        gate_m: float = GATE_M,
        confirm_hits: int = CONFIRM_HITS,
        drop_s: float = DROP_S,
        drop_still_s: float = DROP_STILL_S,
        clutter: bool = True,
    ) -> None:
        for name, v in (
            ("gate_chi2", gate_chi2),
            ("gate_m", gate_m),
            ("drop_s", drop_s),
            ("drop_still_s", drop_still_s),
        ):
            if not (math.isfinite(v) and v > 0):
                raise ParameterError(f"{name} must be a finite number > 0, got {v!r}")
        if confirm_hits < 1:
            raise ParameterError(f"confirm_hits must be >= 1, got {confirm_hits}")
        self.gate_chi2, self.gate_m = gate_chi2, gate_m
        self.confirm_hits, self.drop_s, self.drop_still_s = confirm_hits, drop_s, drop_still_s
        self.clutter = clutter
        self.next_id = 1
        self._t_ns: int | None = None
        self._id = np.zeros(0, np.int64)
        self._x = np.zeros((0, 4))
        self._p = np.zeros((0, 4, 4))
        self._c = np.zeros(0)
        self._hits = np.zeros(0, np.int64)
        self._seen = np.zeros(0, np.int64)  # bag time of the last hit
        self._speed = np.zeros(0)  # m/s at the last hit
        self._confirmed = np.zeros(0, bool)
        self._clutter = ClutterMap()
        self._motion: dict[float, tuple[FloatArray, FloatArray]] = {}  # dt -> (F, Q)

    @property
    def n_tracks(self) -> int:
        """Live tracks, tentative ones included."""
        return len(self._id)

    # ------------------------------------------------------------------ one scan
    def update(
        self,
        t_ns: int,
        legs: FloatArray,
        scores: FloatArray,
        pairs: IntArray,
        others: FloatArray | None = None,
    ) -> Tracked:
        """Track the people of one scan at bag time ``t_ns``: its legs (L, 2) with their leg
        probabilities (L,), ``pairs`` (P, 2) indices of the legs paired into people, and
        ``others`` (K, 2): the centres of its segments that are not legs (the clutter map)."""
        legs = np.asarray(legs, np.float64).reshape(-1, 2)
        if len(legs) == 0 and len(self._id) == 0:  # nobody seen, nobody tracked
            self._t_ns = t_ns if self._t_ns is None else max(self._t_ns, t_ns)
            if self.clutter:
                self._clutter.add(t_ns, legs, others)
            return Tracked(np.zeros(0, np.int64), np.zeros(0, np.int64))
        scores = np.asarray(scores, np.float64).reshape(-1)
        pairs = np.asarray(pairs, np.int64).reshape(-1, 2)
        lone = np.ones(len(legs), bool)
        lone[pairs.reshape(-1)] = False
        mid = legs[pairs].mean(axis=1) if len(pairs) else np.zeros((0, 2))
        mid_sc = scores[pairs].mean(axis=1) if len(pairs) else np.zeros(0)
        self._predict(t_ns)
        matched = np.zeros(len(self._id), bool)
        pair_ids = np.zeros(len(pairs), np.int64)
        leg_ids = np.zeros(int(lone.sum()), np.int64)
        d = np.zeros(len(self._id))
        for obs, score, noise, out in (
            (mid, mid_sc, PAIR_NOISE, pair_ids),
            (legs[lone], scores[lone], LEG_NOISE, leg_ids),
        ):
            free = np.flatnonzero(~matched)
            if len(obs) == 0 or len(free) == 0:
                continue
            rows, cols = self._assign(obs, free, noise)
            tr = free[cols]
            self._correct(tr, obs[rows], noise)
            matched[tr] = True
            d[tr] = score[rows]
            out[rows] = -1 - tr  # resolved to ids below, once confirmation is known
        self._c = ALPHA * self._c + (1 - ALPHA) * d
        self._hits[matched] += 1
        self._seen[matched] = t_ns
        self._confirmed |= (self._hits >= self.confirm_hits) & (self._c >= CONFIRM_C)
        free_pairs = pair_ids == 0
        for out in (pair_ids, leg_ids):
            took = out < 0
            tr = -1 - out[took]
            out[took] = np.where(self._confirmed[tr], self._id[tr], 0)
        if self.clutter:
            self._clutter.add(t_ns, legs, others)
        new = np.flatnonzero(free_pairs)
        if self.clutter and len(new):
            on = self._clutter.at(np.vstack([legs[pairs[new, 0]], legs[pairs[new, 1]]]), t_ns)
            new = new[~(on[: len(new)] | on[len(new) :])]
        self._start(t_ns, mid[new], mid_sc[new])
        self._drop(t_ns)
        ok = self._confirmed
        return Tracked(
            pair_ids, leg_ids, self._id[ok].copy(), self._x[ok, :2].copy(), self._c[ok].copy()
        )

    # ---------------------------------------------------------------- the filter
    def _predict(self, t_ns: int) -> None:
        if self._t_ns is None or len(self._id) == 0:
            self._t_ns = t_ns if self._t_ns is None else max(self._t_ns, t_ns)
            return
        dt = max(0.0, (t_ns - self._t_ns) / NS)
        self._t_ns = max(self._t_ns, t_ns)
        if dt == 0.0:
            return
        F, q = self._motion_model(dt)
        self._x = self._x @ F.T
        self._p = F @ self._p @ F.T + q
        unseen = (t_ns - self._seen) / NS
        coasting = unseen > 0.2  # unseen for a couple of scans: slow down
        if coasting.any():
            self._x[coasting, 2:] *= math.exp(-dt / COAST_S)

    def _motion_model(self, dt: float) -> tuple[FloatArray, FloatArray]:
        """The transition and process noise for a step of dt seconds (cached: scans come at a
        steady rate)."""
        key = round(dt, 6)
        got = self._motion.get(key)
        if got is None:
            F = np.eye(4)
            F[0, 2] = F[1, 3] = dt
            q = ACCEL * np.array(
                [
                    [dt**3 / 3, 0, dt**2 / 2, 0],
                    [0, dt**3 / 3, 0, dt**2 / 2],
                    [dt**2 / 2, 0, dt, 0],
                    [0, dt**2 / 2, 0, dt],
                ]
            )
            if len(self._motion) > 64:
                self._motion.clear()
            self._motion[key] = got = (F, q)
        return got

    def _assign(self, obs: FloatArray, tracks: IntArray, noise: float) -> tuple[IntArray, IntArray]:
        """Optimal gated assignment of observations (N, 2) to the given tracks."""
        p = self._p[tracks]
        a = p[:, 0, 0] + noise * noise  # the innovation covariance [[a, b], [b, c]]
        b = p[:, 0, 1]
        c = p[:, 1, 1] + noise * noise
        det = a * c - b * b
        v0 = obs[:, 0, None] - self._x[tracks, 0][None, :]  # (N, M)
        v1 = obs[:, 1, None] - self._x[tracks, 1][None, :]
        m2 = (c * v0 * v0 - 2.0 * b * v0 * v1 + a * v1 * v1) / det
        dist = np.sqrt(v0 * v0 + v1 * v1)
        cost = np.where((m2 <= self.gate_chi2) & (dist <= self.gate_m), dist, _FAR)
        return assign(cost, _FAR)

    def _correct(self, tracks: IntArray, z: FloatArray, noise: float) -> None:
        p = self._p[tracks]
        a = p[:, 0, 0] + noise * noise
        b = p[:, 0, 1]
        c = p[:, 1, 1] + noise * noise
        det = a * c - b * b
        s_inv = np.empty((len(tracks), 2, 2))
        s_inv[:, 0, 0], s_inv[:, 0, 1], s_inv[:, 1, 0], s_inv[:, 1, 1] = c, -b, -b, a
        s_inv /= det[:, None, None]
        k = p[:, :, :2] @ s_inv  # (T, 4, 2)
        innov = z - self._x[tracks, :2]
        x = self._x[tracks] + (k @ innov[:, :, None])[:, :, 0]
        self._x[tracks] = x
        self._speed[tracks] = np.hypot(x[:, 2], x[:, 3])
        self._p[tracks] = p - k @ p[:, :2, :]

    def _start(self, t_ns: int, xy: FloatArray, score: FloatArray) -> None:
        n = len(xy)
        if n == 0:
            return
        ids = np.arange(self.next_id, self.next_id + n, dtype=np.int64)
        self.next_id += n
        p0 = np.diag([PAIR_NOISE**2, PAIR_NOISE**2, 1.0, 1.0])
        self._id = np.r_[self._id, ids]
        self._x = np.vstack([self._x, np.column_stack([xy, np.zeros((n, 2))])])
        self._p = np.concatenate([self._p, np.broadcast_to(p0, (n, 4, 4))])
        self._c = np.r_[self._c, (1 - ALPHA) * score]
        self._hits = np.r_[self._hits, np.ones(n, np.int64)]
        self._seen = np.r_[self._seen, np.full(n, t_ns, np.int64)]
        self._speed = np.r_[self._speed, np.zeros(n)]
        self._confirmed = np.r_[self._confirmed, np.full(n, self.confirm_hits <= 1)]

    def _drop(self, t_ns: int) -> None:
        unseen = (t_ns - self._seen) / NS
        still = self._speed < STILL_SPEED  # as last seen (coasting slows every track down)
        keep = unseen <= np.where(still & self._confirmed, self.drop_still_s, self.drop_s)
        if keep.all():
            return
        for name in ("_id", "_x", "_p", "_c", "_hits", "_seen", "_speed", "_confirmed"):
            setattr(self, name, getattr(self, name)[keep])


class ClutterMap:
    """Where segments that are not legs keep being seen (decaying counts per cell, learnt in
    batches: sightings wait until a check needs them)."""

    def __init__(self) -> None:
        hl = int(CLUTTER_HALF_LIFE_S * NS)
        self.other = TileGrid(CLUTTER_CELL, half_life_ns=hl, prune=1e-3)
        self.legs = TileGrid(CLUTTER_CELL, half_life_ns=hl, prune=1e-3)
        self._pending: list[tuple[int, FloatArray, FloatArray]] = []
        self._n_pending = 0

    def add(self, t_ns: int, legs: FloatArray, others: FloatArray | None) -> None:
        """One scan's legs and other segments (centres, the tracker's frame)."""
        o = np.zeros((0, 2)) if others is None else np.asarray(others, np.float64).reshape(-1, 2)
        if len(legs) == 0 and len(o) == 0:
            return
        self._pending.append((t_ns, legs, o))
        self._n_pending += len(legs) + len(o)
        if self._n_pending > 20_000:
            self._flush()

    def _flush(self) -> None:
        if not self._pending:
            return
        for grid, k in ((self.legs, 1), (self.other, 2)):
            parts: list[tuple[int, FloatArray]] = [
                (p[0], p[1] if k == 1 else p[2]) for p in self._pending
            ]
            parts = [(t, q) for t, q in parts if len(q)]
            if parts:
                xy = np.vstack([q for _, q in parts])
                t = np.concatenate([np.full(len(q), t, np.int64) for t, q in parts])
                grid.add_points(xy, np.ones(len(xy)), t)
        self._pending.clear()
        self._n_pending = 0

    def at(self, xy: FloatArray, t_ns: int) -> npt.NDArray[np.bool_]:
        """(N,) which points lie on clutter at bag time ``t_ns``."""
        self._flush()
        pts = np.asarray(xy, np.float64).reshape(-1, 2)
        if len(pts) == 0 or self.other.t_last_ns is None:
            return np.zeros(len(pts), bool)
        self.other.decay_to(t_ns)
        if self.legs.t_last_ns is not None:
            self.legs.decay_to(t_ns)
        non = self.other.values_at(self.other.cell_of(pts))
        leg = self.legs.values_at(self.legs.cell_of(pts))
        return np.asarray((non >= CLUTTER_MIN) & (non >= CLUTTER_SHARE * (non + leg)))
