"""Dwell or transit: which detections are someone staying, and which someone passing.

A track's speed at each detection is a robust least-squares slope over a window of
``window_s`` seconds centred on it, with its standard error (:mod:`harstream.presence.speeds`:
a detection off its window's line, a hop onto someone else, votes in no speed). A detection is
**slow** below ``speed`` m/s. Slow detections in a row form a run.

* A run that lasts ``min_s`` seconds or more (first to last detection, gaps included: a track
  re-found where it was is still the same run) is **dwell**.
* A shorter run with motion seen on both sides (walk, pause, walk on) is **transit**: the pause
  of someone passing.
* A shorter run at an end of what was seen of its track (the track starts or ends slow, or is
  lost for more than ``GAP_S`` just before or after the run: a glimpse, cut by what the sensor
  saw, not by the person walking off) is evidence of someone staying, weighted by how sure its
  speed is: each detection counts as dwell with the probability that its speed is below
  ``speed`` (normal on the estimate and its error); a robot that never stops sees a desk's
  sitter this way, a few seconds per pass. A track re-found where it was after the robot looked
  away is one track, but what it did while unseen is not motion seen: the first detections
  after a gap have a one-sided window, and one false alarm in it reads as fast (given-noisy
  floors: a sitter's 4.9 s between two returns of the robot was transit).
* A fast detection is **transit**: motion seen.
* A detection whose speed cannot be told (a track of one instant) is **unknown**: neither.

Each detection stands for its sensor's period, or the time to its track's next detection when that
is longer and at most BRIDGE_S (a person missed for a few scans was there all along). Only
dwell makes HARs (each detection's seconds times its weight); transit is kept and logged.

Online: a detection is settled once the track's future it needs is known (``window_s``
seconds for its speed: its window, and the windows that tell which detections in it vote; up to
``min_s`` more for its run), or when the track ends, or at the end.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
from scipy.special import ndtr

from harstream.errors import ParameterError
from harstream.observation import FloatArray, IntArray
from harstream.presence.speeds import (
    NEAREST,
    track_speeds,
    tracks_speeds,
)

BoolArray = npt.NDArray[np.bool_]

NS = 1_000_000_000
SPEED = 0.3  # m/s: slower is someone staying
WINDOW_S = 4.0  # seconds of track the speed is measured over
MIN_S = 5.0  # seconds a slow run must last to be dwell
TRACK_GONE_S = 60.0  # a track not seen for this long has ended (the chainer's still gap)
_KEEP = NEAREST  # settled detections kept per track for later speeds
BRIDGE_S = 1.0  # a track seen again this soon was there in between (missed scans, hidden legs)
GAP_S = 2.0  # a track unseen this long (the chainer's gap for a moving track) was not seen moving


@dataclass(frozen=True)
class Settled:
    """Detections whose motion is decided: their keys (store rows), tracks, bag times, (N, 2)
    positions, the seconds each represents, the share of them that is dwell (0..1; NaN:
    unknown, the speed could not be told)."""

    key: IntArray
    track: IntArray
    t_ns: IntArray
    xy: FloatArray
    seconds: FloatArray
    weight: FloatArray

    @property
    def dwell(self) -> BoolArray:
        """Detections labelled dwell: at least half of them is."""
        return np.asarray(self.weight >= 0.5)

    @property
    def known(self) -> BoolArray:
        """Detections whose speed could be told (dwell or transit, not unknown)."""
        return np.asarray(np.isfinite(self.weight))

    @staticmethod
    def empty() -> Settled:
        z = np.zeros(0, np.int64)
        return Settled(z, z, z, np.zeros((0, 2)), np.zeros(0), np.zeros(0))


@dataclass
class _Track:
    t: IntArray = field(default_factory=lambda: np.zeros(0, np.int64))
    xy: FloatArray = field(default_factory=lambda: np.zeros((0, 2)))
    key: IntArray = field(default_factory=lambda: np.zeros(0, np.int64))
    seconds: FloatArray = field(default_factory=lambda: np.zeros(0))
    p: FloatArray = field(default_factory=lambda: np.zeros(0))  # P(slow) once speed is known
    done: int = 0  # detections [0, done) are settled
    run_start: int | None = None  # bag time of the current slow run's first detection
    run_dwell: bool = False
    run_edge: bool = False  # the current slow run began with the track or after a gap
    run: IntArray = field(default_factory=lambda: np.zeros(0, np.int64))  # its unsettled ones


class DwellClassifier:
    """Labels tracked detections dwell or transit (see the module docstring)."""

    def __init__(
        self, speed: float = SPEED, window_s: float = WINDOW_S, min_s: float = MIN_S
    ) -> None:
        for name, v in (("speed", speed), ("window_s", window_s), ("min_s", min_s)):
            if not (np.isfinite(v) and v >= 0):
                raise ParameterError(f"{name} must be a finite number >= 0, got {v!r}")
        if window_s <= 0:
            raise ParameterError(f"window_s must be > 0, got {window_s!r}")
        self.speed, self.window_s, self.min_s = speed, window_s, min_s
        self._tracks: dict[int, _Track] = {}

    @property
    def n_pending(self) -> int:
        """Detections not settled yet."""
        return sum(len(tr.t) - tr.done for tr in self._tracks.values())

    def add(
        self, key: IntArray, track: IntArray, t_ns: IntArray, xy: FloatArray, seconds: FloatArray
    ) -> None:
        """Detections (each track's in time order), their keys and the seconds each stands for."""
        tracks = np.asarray(track, np.int64)
        if len(tracks) == 0:
            return
        ids, inverse = np.unique(tracks, return_inverse=True)
        order = np.argsort(inverse, kind="stable")  # each track's detections keep their order
        bounds = np.flatnonzero(np.diff(inverse[order])) + 1
        keys, times = np.asarray(key, np.int64)[order], np.asarray(t_ns, np.int64)[order]
        pts = np.asarray(xy, np.float64).reshape(-1, 2)[order]
        secs = np.asarray(seconds, np.float64)[order]
        lo = [0, *bounds.tolist()]
        hi = [*bounds.tolist(), len(order)]
        for tid, a, b in zip(ids.tolist(), lo, hi, strict=True):
            rec = self._tracks.get(tid)
            if rec is None:
                nan = np.full(b - a, np.nan)
                self._tracks[tid] = _Track(times[a:b], pts[a:b], keys[a:b], secs[a:b], nan)
                continue
            rec.t = np.concatenate([rec.t, times[a:b]])
            rec.xy = np.concatenate([rec.xy, pts[a:b]])
            rec.key = np.concatenate([rec.key, keys[a:b]])
            rec.seconds = np.concatenate([rec.seconds, secs[a:b]])
            rec.p = np.concatenate([rec.p, np.full(b - a, np.nan)])

    def settle(self, now_ns: int | None) -> Settled:
        """Decide every detection whose future is known at bag time ``now_ns`` (None: all)."""
        got: list[tuple[IntArray, IntArray, IntArray, FloatArray, FloatArray, FloatArray]] = []
        # every track at once where none has a past (a position file read at once)
        fresh = self._settle_fresh() if now_ns is None else {}
        for tid in list(self._tracks):
            rec = self._tracks[tid]
            ended = now_ns is None or now_ns - int(rec.t[-1]) > TRACK_GONE_S * NS
            i, weight = fresh[tid] if tid in fresh else self._decide(rec, now_ns, ended)
            if len(i):
                tracks = np.full(len(i), tid, np.int64)
                secs = _bridged(rec.t, rec.seconds, i, min(BRIDGE_S, self.window_s / 2))
                got.append((rec.key[i], tracks, rec.t[i], rec.xy[i], secs, weight))
            if ended:
                del self._tracks[tid]
            else:
                self._trim(rec)
        if not got:
            return Settled.empty()
        key, track, t, xy, seconds, weight = (np.concatenate(c) for c in zip(*got, strict=True))
        return Settled(key, track, t, xy.reshape(-1, 2), seconds, weight)

    # ------------------------------------------------------------------------------------
    def _decide(self, rec: _Track, now_ns: int | None, ended: bool) -> tuple[IntArray, FloatArray]:
        """The slow-run state machine over the detections whose speed is known, a run at a
        time: the slow detections between two fast ones are one run, dwell when it lasts
        ``min_s`` (the first of them continues the run the track was in); a shorter one is
        transit between two fast detections and weighted dwell at an end of the track.
        Returns the indices decided (ascending) and each one's dwell weight (NaN: unknown);
        the last run, still open, waits."""
        t = rec.t
        a = rec.done
        if ended or now_ns is None:
            ready = len(t)
        else:
            ready = max(a, int(np.searchsorted(t, now_ns - self.window_s * NS, "right")))
        speed, error = self._speeds(t, rec.xy, a, ready)
        rec.p[a:ready] = p_slow(speed, error, self.speed)
        slow = speed < self.speed
        fast = np.flatnonzero(~slow)
        starts = np.concatenate([[0], fast + 1])  # run j: positions starts[j] .. ends[j] - 1
        ends = np.concatenate([fast, [len(slow)]])
        has = ends > starts
        run_t0 = np.zeros(len(starts), np.int64)
        last_t = np.zeros(len(starts), np.int64)
        run_t0[has], last_t[has] = t[a + starts[has]], t[a + ends[has] - 1]
        full = has.copy()  # runs with a start: the open one the track was in, and any new one
        # runs at an edge of what was seen: begun with the track or after a gap, or closed by a
        # fast detection after a gap (detection a - 1, settled, is kept: see _trim)
        gap = GAP_S * NS
        first = np.minimum(np.maximum(a + starts, 1), len(t) - 1)
        begun = has & ((a + starts == 0) | (t[first] - t[first - 1] > gap))
        if rec.run_start is not None:
            run_t0[0], full[0], begun[0] = rec.run_start, True, rec.run_edge
        closer = a + fast
        edge = begun.copy()
        edge[: len(fast)] |= t[closer] - t[np.maximum(closer - 1, 0)] > gap
        reached = has & (last_t - run_t0 >= self.min_s * NS)
        reached[0] |= rec.run_dwell
        seg: IntArray = np.cumsum(~slow) - ~slow  # the run each position is in (or closes)
        n_runs = len(fast)  # runs [0, n_runs) are closed by a fast detection
        p = rec.p[a:ready]
        weight = np.where(slow, np.where(reached[seg], 1.0, np.where(edge[seg], p, 0.0)), 0.0)
        weight[~np.isfinite(speed)] = np.nan
        decided = ~slow | (seg < n_runs) | reached[n_runs]
        idx = np.flatnonzero(decided) + a
        out = weight[decided]
        if n_runs > 0 or reached[0]:  # the open run the track was in is decided
            carried = 1.0 if reached[0] else (rec.p[rec.run] if edge[0] else 0.0)
            idx = np.concatenate([rec.run, idx])
            out = np.concatenate([np.broadcast_to(carried, rec.run.shape), out])
            rec.run = np.zeros(0, np.int64)
        waiting = np.flatnonzero(slow & (seg == n_runs) & ~reached[n_runs]) + a
        rec.run = np.concatenate([rec.run, waiting])
        if full[n_runs]:
            rec.run_start, rec.run_dwell = int(run_t0[n_runs]), bool(reached[n_runs])
            rec.run_edge = bool(begun[n_runs])
        else:
            rec.run_start, rec.run_dwell, rec.run_edge = None, False, False
        rec.done = ready
        if ended and len(rec.run):  # the track ended slow: nobody saw them leave
            idx = np.concatenate([idx, rec.run])
            out = np.concatenate([out, np.ones(len(rec.run)) if rec.run_dwell else rec.p[rec.run]])
            rec.run = np.zeros(0, np.int64)
        return idx.astype(np.int64), out.astype(np.float64)

    def _trim(self, rec: _Track) -> None:
        """Forget settled detections no later speed needs."""
        if rec.done == 0:
            return
        t = rec.t
        first = t[rec.done] if rec.done < len(t) else t[-1]
        cut = int(np.searchsorted(t, first - self.window_s * NS, "left"))
        cut = min(cut, max(rec.done - _KEEP, 0), *(rec.run[:1].tolist() or [cut]))
        if cut <= 0:
            return
        rec.t, rec.xy, rec.key = rec.t[cut:], rec.xy[cut:], rec.key[cut:]
        rec.seconds, rec.p = rec.seconds[cut:], rec.p[cut:]
        rec.done -= cut
        rec.run = rec.run - cut

    def _settle_fresh(self) -> dict[int, tuple[IntArray, FloatArray]]:
        """:meth:`_decide` of every ended track with nothing settled yet, all in one pass
        (the same speeds, bit for bit: each track's sums are its own cumulative sums; the same
        runs and weights). Returns the tracks' decided indices and dwell weights."""
        tids = [k for k, r in self._tracks.items() if r.done == 0 and r.run_start is None]
        if len(tids) < 2:
            return {}
        recs = [self._tracks[k] for k in tids]
        got = self._speeds_of(recs)
        if got is None:
            return {}
        speed, error, g, start, sizes, t = got
        slow = speed < self.speed
        # runs: slow detections in a row within a track; dwell when one lasts min_s, weighted
        # dwell when a shorter one begins or ends its track, transit otherwise
        at = np.arange(len(t))
        first = slow & (np.r_[True, ~slow[:-1]] | (at == start[g]))
        run = np.cumsum(first) - 1
        run_t0 = t[first]
        run_t1 = np.zeros(len(run_t0), np.int64)
        np.maximum.at(run_t1, run[slow], t[slow])
        # a run at an edge of what was seen: it touches its track's first or last detection,
        # or the track was lost for GAP_S just before or after it
        head, tail = at == start[g], at == (start + sizes - 1)[g]
        gap = GAP_S * NS
        before = head | (t - t[np.maximum(at - 1, 0)] > gap)
        after = tail | (t[np.minimum(at + 1, len(t) - 1)] - t > gap)
        last = slow & (np.r_[~slow[1:], True] | tail)
        edge = np.zeros(len(run_t0), bool)
        np.logical_or.at(edge, run[first], before[first])
        np.logical_or.at(edge, run[last], after[last])
        long = run_t1 - run_t0 >= self.min_s * NS
        p = p_slow(speed, error, self.speed)
        weight = np.zeros(len(t))
        r = run[slow]
        weight[slow] = np.where(long[r], 1.0, np.where(edge[r], p[slow], 0.0))
        weight[~np.isfinite(speed)] = np.nan
        return {  # every detection of each (the tracks end: settle lets them go)
            k: (np.arange(m, dtype=np.int64), weight[a : a + m])
            for k, a, m in zip(tids, start.tolist(), sizes.tolist(), strict=True)
        }

    def _speeds_of(
        self, recs: list[_Track]
    ) -> tuple[FloatArray, FloatArray, IntArray, IntArray, IntArray, IntArray] | None:
        """:func:`~harstream.presence.speeds.tracks_speeds` of whole tracks."""
        return tracks_speeds([r.t for r in recs], [r.xy for r in recs], self.window_s)

    def _speeds(self, t: IntArray, xy: FloatArray, a: int, b: int) -> tuple[FloatArray, FloatArray]:
        """:func:`~harstream.presence.speeds.track_speeds` of detections a..b-1."""
        return track_speeds(t, xy, a, b, self.window_s)


def _bridged(t: IntArray, seconds: FloatArray, i: IntArray, bridge_s: float) -> FloatArray:
    """The seconds detections ``i`` of a track stand for: their own, or the time to the
    track's next detection when that is longer and at most ``bridge_s`` (a person the sensor
    missed for a few scans was there all along). Exact online: a detection is decided at
    least ``window_s / 2`` >= ``bridge_s`` after it, so a next one that close is known."""
    nxt = np.minimum(i + 1, len(t) - 1)
    gap = (t[nxt] - t[i]) / NS
    close = (i + 1 < len(t)) & (gap <= bridge_s)
    return np.where(close, np.maximum(seconds[i], gap), seconds[i])


def p_slow(speed: FloatArray, error: FloatArray, limit: float) -> FloatArray:
    """Probability that each true speed is below ``limit``: normal on the estimate and its
    standard error (0 where the speed is unknowable)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        z = (limit - np.asarray(speed, np.float64)) / np.asarray(error, np.float64)
    return np.asarray(np.where(np.isfinite(speed), ndtr(np.nan_to_num(z, nan=0.0)), 0.0))
