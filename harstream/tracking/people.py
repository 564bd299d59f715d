"""People tracked from laser legs: a constant-velocity Kalman filter per person.

One scan at a time, in one frame (the world's for ``harstream run``, and for ``harstream legs``
when TF places the scans; else the laser's), :meth:`PeopleTracker.update` takes the scan's leg
pairs (a person at their midpoint) and its unpaired legs, and

1. predicts every track to the scan's time (state x, y, vx, vy; white-noise acceleration); a
   track not seen for a while slows down (its velocity decays with ``coast_s``), so a seated
   person who is hidden for a few scans stays where they were;
2. assigns pairs to tracks optimally (``scipy.optimize.linear_sum_assignment``) on their
   distance, gated by the innovation (Mahalanobis distance² ≤ ``gate_chi2``) and by ``gate_m``;
   then the tracks left over take unpaired legs the same way (a person seen side-on, or with one
   leg hidden behind the other, or with both legs in one segment, shows the laser one "leg");
   then the tracks left over that walk take *weak* legs — segments scored under the leg
   threshold but at least WEAK_LEG, off static clutter — a hysteresis for walkers: the legs of
   someone crossing the robot's view score around the threshold, and a track that needs a hit
   in most scans to be confirmed otherwise never is, nor kept. A tentative track walks once
   it is WALK_M from where it started, along a path at most 1/STRAIGHT as long; a confirmed
   one while its speed is STILL_SPEED or more, for WEAK_KEEP_S after its last leg (on the
   Moving Robot bag, world frame: misses 97 -> 91 of 133, false people 11 -> 24, MOTA 18.8 ->
   13.5 %; 1 s chosen there, 2 s gave 30 false; without the speed, furniture a walker passed
   kept their track: on the labelled bags' standing lasers 13 -> 59 false people-scans on
   spots never empty). Weak legs start no track and are given
   only in a fixed frame — the world's, or a standing laser's own
   (:mod:`harstream.perception.standing`), to the tracks started since it stood — (in a moving
   laser's own frame furniture walks: on the real negative_2 bag, driven through an empty room,
   false people 334 -> 1198 there). WEAK_LEG 0.35 was chosen on the Moving Robot benchmark bag
   (0.45, 0.4, 0.35, 0.3 tried; harstream's random floors could not tell them apart), so that
   bag's figure is not held out for it. The path rule: a track hopping between two pieces of
   furniture 0.5 m apart, each taken for a leg in turn, "walked" 0.5 m and was confirmed, on
   positive_4's standing laser, as someone who then stood there for 29 s (the classifier scores
   that furniture 0.49-0.53); a walker's detections go one way;
3. updates the matched tracks, and their confidence c ← 0.95 c + 0.05 d (d: the detection's
   leg probability, 0 when missed; leg_tracker's rule);
4. starts a tentative track at every pair and every unpaired leg left over, unless the spot is
   *static clutter* (:mod:`harstream.tracking.clutter`, a local occupancy grid): a cell where
   segments that are not legs keep being seen (a decaying count of them against the count of
   legs seen there) — a chair or table leg the classifier sometimes takes for a leg;
5. confirms a track after ``confirm_hits`` hits with c ≥ CONFIRM_C — and, for a track that never
   took a pair, once it has moved LONE_MOVE_M from where it started (along a path at most
   1/STRAIGHT as long), or once it has stayed put
   for STILL_S seconds, taking a leg in STILL_SHARE of its scans, with its detections spread
   STILL_JITTER_M or more (per axis, rms) and its spot not static clutter: a person seated
   side-on shows the laser one leg and never moves, but fidgets; a chair's leg the classifier
   keeps taking for a leg is as still as the laser's noise (on the real leg_tracker bags, such
   legs spread 1-4 mm; confirming every unmoved lone leg halves the precision there, this rule
   leaves it as it was). STILL_S is short because a robot that never stops lights a desk's
   sitter for 3-4 s per pass (5 s confirmed none of them on harstream's fast-robot floors;
   2 s left the real bags' people precision as it was, scored with the shipped model, which
   was trained on them). A track started from a pair needs no motion: seated people do not
   move. A confirmed track is reported while it missed at most
   SHOW_MISSES scans in a row, and kept (its id with it) until it is not seen for ``drop_s``
   (a still one for ``drop_still_s``); ``still=False`` turns the still rule off.

The scan that confirms a track also hands on what it took while tentative (``Tracked.history``,
at most HISTORY detections): ``harstream run`` reports them at their own bag times, so a person
glimpsed for a few seconds keeps the seconds before the tracker was sure (a robot that never
stops lights a desk's sitter 3-4 s per pass, and the first 2 s were lost); ``eval-people`` and
``legs`` report them for the tracks a standing laser confirmed (:mod:`harstream.tracking.laser`).

Ids are 1, 2, ... in order of creation; a confirmed track keeps its id until dropped.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from harstream.errors import ParameterError, require_positive
from harstream.observation import FloatArray, IntArray
from harstream.tracking.chain import assign
from harstream.tracking.clutter import ClutterMap
from harstream.tracking.track import Track

Points = npt.NDArray[Any] | Sequence[Sequence[Any]]  # (N, 2): positions, or index pairs
Values = npt.NDArray[Any] | Sequence[float]
NS = 1_000_000_000
ACCEL = 2.0  # m/s^2: spectral density of the white-noise acceleration (walking people)
PAIR_NOISE = 0.06  # metres: a leg pair's midpoint against the person's centre
LEG_NOISE = 0.15  # metres: one leg against the person's centre
GATE_CHI2 = 9.21  # 99 % of a 2-D Gaussian innovation
GATE_M = 0.8  # and never farther than this
ALPHA = 0.95  # confidence smoothing (leg_tracker)
CONFIRM_HITS = 3
CONFIRM_C = 0.1
LONE_MOVE_M = 0.5  # a track only lone legs fed is confirmed once it moved this far ...
STILL_S = 2.0  # ... or once it stayed put this long,
STILL_SHARE = 0.4  # seen in this share of its scans,
STILL_JITTER_M = 0.01  # its detections spread this much (furniture is still), off clutter
SHOW_MISSES = 3  # a confirmed track is reported while it missed at most this many scans
DROP_S = 1.0
DROP_STILL_S = 4.0  # a person standing or sitting still may vanish behind someone for longer
STILL_SPEED = 0.3  # m/s
HISTORY = 100  # a tentative track's detections kept, to be reported once it is confirmed
WALK_M = 0.2  # metres from its start: a tentative track that walks
WEAK_KEEP_S = 1.0  # a confirmed track that walks takes weak legs this long after its last leg
STRAIGHT = 0.4  # a walk's distance from its start against its path: hops go back and forth
WEAK_LEG = 0.35  # leg probability a walking track still takes (none starts there)
COAST_S = 0.5  # velocity decay time constant while unseen
_FAR = 1e9
_NO_IDS = np.zeros(0, np.int64)
_NO_XY = np.zeros((0, 2))
_NO_SCORES = np.zeros(0)
COAST_AFTER_NS = 200_000_000


@dataclass
class Tracked:
    """What one scan gave: per pair, per unpaired leg (in the order of the legs) and per weak
    leg the confirmed track that took it (0: none, or a tentative track), and the confirmed
    tracks after the update (ids, filtered positions, confidence)."""

    pair_ids: IntArray
    leg_ids: IntArray
    ids: IntArray
    xy: FloatArray
    confidence: FloatArray
    history: list[tuple[int, list[tuple[int, float, float, float]]]] = field(
        default_factory=list
    )  # tracks confirmed by this scan: (id, their earlier detections: t_ns, x, y, score)
    weak_ids: IntArray = field(default_factory=lambda: np.zeros(0, np.int64))  # per weak leg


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
        still: bool = True,
    ) -> None:
        require_positive(
            gate_chi2=gate_chi2, gate_m=gate_m, drop_s=drop_s, drop_still_s=drop_still_s
        )
        if confirm_hits < 1:
            raise ParameterError(f"confirm_hits must be >= 1, got {confirm_hits}")
        self.gate_chi2, self.gate_m = gate_chi2, gate_m
        self.confirm_hits, self.drop_s, self.drop_still_s = confirm_hits, drop_s, drop_still_s
        self.clutter, self.still = clutter, still
        self.next_id = 1
        self._t_ns: int | None = None
        self.tracks: list[Track] = []
        self._clutter = ClutterMap()

    @property
    def n_tracks(self) -> int:
        """Live tracks, tentative ones included."""
        return len(self.tracks)

    # ------------------------------------------------------------------ one scan
    def update(
        self,
        t_ns: int,
        legs: Points,
        scores: Values,
        pairs: Points,
        others: Points | None = None,
        weak: Points | None = None,
        weak_scores: Values | None = None,
        fixed_since: int | None = None,
    ) -> Tracked:
        """Track the people of one scan at bag time ``t_ns``: its legs (L, 2) with their leg
        probabilities (L,), ``pairs`` (P, 2) indices of the legs paired into people, and
        ``others`` (K, 2): the centres of its segments that are not legs (the clutter map);
        ``weak`` (W, 2): segments scored below the leg threshold but at least WEAK_LEG, with
        their ``weak_scores``: a track that walks and took no leg may take one (hysteresis;
        ``Tracked.weak_ids``: the confirmed track that took each), none starts a track. Give
        them only in a fixed frame (the world's, or a standing laser's, fixed since bag time
        ``fixed_since``: only tracks started since then take them): in a moving laser's own
        frame furniture walks too. Arrays or lists (of [x, y], of [i, j]) alike."""
        xy = _rows(legs)
        if self.clutter:
            self._clutter.add(t_ns, xy, _rows(others))
        if not xy and not self.tracks:  # nobody seen, nobody tracked
            self._t_ns = t_ns if self._t_ns is None else max(self._t_ns, t_ns)
            n = len(weak) if weak is not None else 0
            return Tracked(_NO_IDS, _NO_IDS, _NO_IDS, _NO_XY, _NO_SCORES, [], np.zeros(n, np.int64))
        self._predict(t_ns)
        sc = _values(scores)
        pair_list = _rows(pairs)
        paired = {k for ab in pair_list for k in ab}
        mid = [((xy[a][0] + xy[b][0]) * 0.5, (xy[a][1] + xy[b][1]) * 0.5) for a, b in pair_list]
        mid_sc = [(sc[a] + sc[b]) * 0.5 for a, b in pair_list]
        lone = [k for k in range(len(xy)) if k not in paired]
        lone_xy = [(xy[k][0], xy[k][1]) for k in lone]
        lone_sc = [sc[k] for k in lone]
        free = list(self.tracks)
        d = {id(t): 0.0 for t in self.tracks}
        took_pair: list[Track | None] = [None] * len(mid)
        took_leg: list[Track | None] = [None] * len(lone_xy)
        for obs, score, noise, out in (
            (mid, mid_sc, PAIR_NOISE, took_pair),
            (lone_xy, lone_sc, LEG_NOISE, took_leg),
        ):
            if not obs or not free:
                continue
            for i, j in self._assign(obs, free, noise):
                t = free[j]
                t.paired |= out is took_pair
                self._take(t, t_ns, obs[i], score[i], noise, d)
                t.leg_seen = t_ns
                out[i] = t
            taken = {id(t) for t in out if t is not None}
            free = [t for t in free if id(t) not in taken]
        took_weak = self._weak(t_ns, _rows(weak), weak_scores, free, fixed_since, d)
        hit = {id(t) for t in took_pair + took_leg + took_weak if t is not None}
        history: list[tuple[int, list[tuple[int, float, float, float]]]] = []
        for t in self.tracks:
            t.c = ALPHA * t.c + (1 - ALPHA) * d[id(t)]
            t.missed += 1
            if id(t) in hit:
                t.missed = 0
                t.hits += 1
                t.seen = t_ns
                t.speed = math.hypot(t.x[2], t.x[3])
            t.scans += 1
            if not t.confirmed and t.hits >= self.confirm_hits and t.c >= CONFIRM_C:
                t.confirmed = self._confirms(t, t_ns)
                if t.confirmed:  # what it saw before, but for this scan's (reported below)
                    history.append((t.id, [h for h in t.history if h[0] != t_ns]))
                    t.history = []
        pair_ids = np.array([t.id if t and t.confirmed else 0 for t in took_pair], np.int64)
        leg_ids = np.array([t.id if t and t.confirmed else 0 for t in took_leg], np.int64)
        weak_ids = np.array([t.id if t and t.confirmed else 0 for t in took_weak], np.int64)
        new = [k for k, t in enumerate(took_pair) if t is None]
        if self.clutter and new:
            on = self._clutter.on([xy[pair_list[k][e]] for e in (0, 1) for k in new], t_ns)
            new = [k for n, k in enumerate(new) if not (on[n] or on[n + len(new)])]
        for k in new:
            self._start(t_ns, mid[k], mid_sc[k], paired=True)
        new = [k for k, t in enumerate(took_leg) if t is None]
        if self.clutter and new:
            on = self._clutter.on([lone_xy[k] for k in new], t_ns)
            new = [k for n, k in enumerate(new) if not on[n]]
        for k in new:
            self._start(t_ns, lone_xy[k], lone_sc[k], paired=False)
        self._drop(t_ns)
        shown = [t for t in self.tracks if t.confirmed and t.missed <= SHOW_MISSES]
        return Tracked(
            pair_ids,
            leg_ids,
            np.array([t.id for t in shown], np.int64),
            np.array([t.x[:2] for t in shown], np.float64).reshape(-1, 2),
            np.array([t.c for t in shown], np.float64),
            [h for h in history if h[1]],
            weak_ids,
        )

    def _take(
        self,
        t: Track,
        t_ns: int,
        z: tuple[float, float],
        score: float,
        noise: float,
        d: dict[int, float],
    ) -> None:
        """Track ``t`` takes the detection ``z`` (leg probability ``score``)."""
        t.correct(z, noise)
        d[id(t)] = score
        t.took(z)
        if not t.confirmed and len(t.history) < HISTORY:
            t.history.append((t_ns, z[0], z[1], score))

    def _weak(
        self,
        t_ns: int,
        weak: list[Sequence[Any]],
        weak_scores: Values | None,
        free: list[Track],
        fixed_since: int | None,
        d: dict[int, float],
    ) -> list[Track | None]:
        """Per weak leg, the track left over that took it: a track that walks (a tentative
        one: WALK_M one way; a confirmed one: STILL_SPEED or more, for WEAK_KEEP_S after its
        last leg), started since ``fixed_since``; a weak leg on static clutter is
        furniture's."""
        out: list[Track | None] = [None] * len(weak)
        since = -_FAR if fixed_since is None else fixed_since
        keep = t_ns - WEAK_KEEP_S * NS
        walking = [
            t
            for t in free
            if t.born >= since
            and (
                t.walks(WALK_M, STRAIGHT)
                if not t.confirmed
                else t.leg_seen >= keep and t.speed >= STILL_SPEED
            )
        ]
        if not weak or not walking:
            return out
        xy = [(a, b) for a, b in weak]
        sc = _values(weak_scores)
        at = range(len(xy))
        if self.clutter:
            on = self._clutter.on(xy, t_ns)
            at = [k for k in at if not on[k]]
        obs = [xy[k] for k in at]
        for i, j in self._assign(obs, walking, LEG_NOISE) if obs else []:
            t = walking[j]
            self._take(t, t_ns, obs[i], sc[at[i]], LEG_NOISE, d)
            out[at[i]] = t
        return out

    def _confirms(self, t: Track, t_ns: int) -> bool:
        """Whether a tentative track with enough hits and confidence is a person: it took a
        pair, or it moved LONE_MOVE_M, or it stayed put for STILL_S seconds or more, seen in
        STILL_SHARE of its scans, its detections spread STILL_JITTER_M, off static clutter."""
        if t.paired:
            return True
        ox, oy = t.origin
        moved = math.hypot(t.x[0] - ox, t.x[1] - oy)
        if moved >= LONE_MOVE_M and moved >= STRAIGHT * t.path:
            return True
        if not self.still or t_ns - t.born < STILL_S * NS:
            return False
        if t.hits < STILL_SHARE * t.scans or t.spread < STILL_JITTER_M:
            return False
        return not (self.clutter and self._clutter.at(np.array([t.x[:2]]), t_ns)[0])

    # ---------------------------------------------------------------- the filter
    def _predict(self, t_ns: int) -> None:
        """x <- F x and P <- F P F' + Q for F = [[I, dt I], [0, I]] (by 2 x 2 blocks), and a
        track unseen for a couple of scans slows down."""
        if self._t_ns is None or not self.tracks:
            self._t_ns = t_ns if self._t_ns is None else max(self._t_ns, t_ns)
            return
        dt = max(0.0, (t_ns - self._t_ns) / NS)
        self._t_ns = max(self._t_ns, t_ns)
        if dt == 0.0:
            return
        q_pos, q_cross, q_vel = ACCEL * dt**3 / 3, ACCEL * dt * dt / 2, ACCEL * dt
        slow = math.exp(-dt / COAST_S)
        for t in self.tracks:
            x = t.x
            x[0] += dt * x[2]
            x[1] += dt * x[3]
            a, b, c = t.p  # F P F' + Q, per axis: F = [[1, dt], [0, 1]]
            t.p = (a + dt * (2.0 * b + dt * c) + q_pos, b + dt * c + q_cross, c + q_vel)
            if t_ns - t.seen > COAST_AFTER_NS:
                x[2] *= slow
                x[3] *= slow

    def _assign(
        self, obs: list[tuple[float, float]], tracks: list[Track], noise: float
    ) -> list[tuple[int, int]]:
        """Optimal gated assignment of observations to tracks: (observation, track) pairs."""
        r2, gate2 = noise * noise, self.gate_m * self.gate_m
        cost = []
        for ox, oy in obs:
            row = []
            for t in tracks:
                v0, v1 = ox - t.x[0], oy - t.x[1]
                d2 = v0 * v0 + v1 * v1  # the innovation's covariance is (a + r2) I
                ok = d2 <= self.gate_chi2 * (t.p[0] + r2) and d2 <= gate2
                row.append(math.sqrt(d2) if ok else _FAR)
            cost.append(row)
        best = [min(range(len(tracks)), key=row.__getitem__) for row in cost]
        if len(set(best)) == len(best):  # no two observations want one track
            return [(i, j) for i, j in enumerate(best) if cost[i][j] < _FAR]
        rows, cols = assign(np.array(cost), _FAR)
        return list(zip(rows.tolist(), cols.tolist(), strict=True))

    def _start(self, t_ns: int, xy: tuple[float, float], score: float, paired: bool) -> None:
        p = (PAIR_NOISE**2, 0.0, 1.0)  # position to the pair's noise, speed unknown
        confirmed = self.confirm_hits <= 1 and paired
        self.tracks.append(
            Track(
                self.next_id,
                [xy[0], xy[1], 0.0, 0.0],
                p,
                (1 - ALPHA) * score,
                1,
                t_ns,
                confirmed=confirmed,
                paired=paired,
                origin=xy,
                last=xy,
                born=t_ns,
                leg_seen=t_ns,
                history=[] if confirmed else [(t_ns, xy[0], xy[1], score)],
            )
        )
        self.next_id += 1

    def _drop(self, t_ns: int) -> None:
        keep_ns, still_ns = self.drop_s * NS, self.drop_still_s * NS
        self.tracks = [
            t
            for t in self.tracks
            if t_ns - t.seen <= (still_ns if t.confirmed and t.speed < STILL_SPEED else keep_ns)
        ]


def _rows(a: Points | None) -> list[Sequence[Any]]:
    """An (N, 2) array or a list of pairs, as a list of pairs."""
    if a is None:
        return []
    if isinstance(a, np.ndarray):
        return a.reshape(-1, 2).tolist()  # type: ignore[no-any-return]
    return list(a)


def _values(a: Values | None) -> list[float]:
    """An (N,) array or a list of numbers, as a list."""
    if a is None:
        return []
    if isinstance(a, np.ndarray):
        return a.reshape(-1).tolist()  # type: ignore[no-any-return]
    return list(a)
