"""Dwell or transit: which detections are someone staying, and which someone passing.

A track's speed at each detection is the least-squares slope of its positions over a window
of ``window_s`` seconds centred on it (with fewer than 3 detections there: over the 4
detections of the track nearest in time), with its standard error (the fit's own residual
scatter, never under ``NOISE_FLOOR``, over the window's spread in time). A detection more than
``OUTLIER_M`` off the line of its own window (a false alarm taken into the track, a hop to
someone beside) votes in no speed: one such hop in a sitter's window read as a walk (given-noisy
floors, 20 cm noise). A detection is **slow** below ``speed`` m/s. Slow detections in a row form
a run.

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
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.special import ndtr

from harstream.errors import ParameterError
from harstream.observation import FloatArray, IntArray

BoolArray = npt.NDArray[np.bool_]
Sums = tuple[IntArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]

NS = 1_000_000_000
SPEED = 0.3  # m/s: slower is someone staying
WINDOW_S = 4.0  # seconds of track the speed is measured over
MIN_S = 5.0  # seconds a slow run must last to be dwell
TRACK_GONE_S = 60.0  # a track not seen for this long has ended (the chainer's still gap)
_KEEP = 4  # settled detections kept per track for later speeds
NOISE_FLOOR = 0.02  # metres: the least position scatter a speed's error assumes
BRIDGE_S = 1.0  # a track seen again this soon was there in between (missed scans, hidden legs)
GAP_S = 2.0  # a track unseen this long (the chainer's gap for a moving track) was not seen moving
OUTLIER_M = 0.6  # metres off its window's line: a detection votes in no speed (3 sigma of 20 cm)
OUTLIER_MIN = 5  # ... where that window holds at least this many detections (a line to be off)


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
        np.logical_or.at(edge, run[slow], (head | tail)[slow])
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
        """The speeds and their errors of whole tracks laid end to end (each track's bit for
        bit what :meth:`_speeds` gives it alone), each detection's track, the tracks' starts
        and sizes, and the times; None when the tracks span too long to lay out in int64."""
        sizes = np.array([len(r.t) for r in recs], np.int64)
        start = np.concatenate([[0], np.cumsum(sizes)[:-1]])
        g = np.repeat(np.arange(len(recs)), sizes)  # each detection's track
        t = np.concatenate([r.t for r in recs])
        rel = t - np.repeat(t[start], sizes)  # ns since the track's first detection
        half = self.window_s / 2
        half_ns = round(half * NS)
        gap = int(rel.max()) + 2 * half_ns + 1  # tracks laid end to end, windows apart
        if gap * len(recs) >= 1 << 62:
            return None
        placed = g * gap + rel
        lo = np.searchsorted(placed, placed - half_ns, "left")
        hi = np.searchsorted(placed, placed + half_ns, "right")
        ts = rel / NS
        xy = np.concatenate([r.xy for r in recs])
        li, hi_ = lo + g, hi + g  # the cumulative sums carry a leading 0 per track

        def sums(vote: BoolArray) -> Sums:
            cums = [_own_cumsums(v, start, sizes) for v in _terms(ts, xy, vote)]
            return _between(cums, li, hi_)

        every = sums(np.ones(len(ts), bool))
        vote = _inliers(every, ts, xy)
        n, st, stt, sx, stx, sqq = every if vote.all() else sums(vote)
        span = ts[np.maximum(hi - 1, lo)] - ts[lo]
        speed, error, good = _fit(n, st, stt, sx, stx, sqq, span, half)
        for i in np.flatnonzero(~good).tolist():
            r = recs[g[i]]
            speed[i], error[i] = _sparse_speed(r.t, r.xy, i - int(start[g[i]]))
        return speed, error, g, start, sizes, t

    def _speeds(self, t: IntArray, xy: FloatArray, a: int, b: int) -> tuple[FloatArray, FloatArray]:
        """(b - a,) speeds (m/s) of detections a..b-1 (inf where unknowable) and their
        standard errors."""
        if b <= a:
            return np.zeros(0), np.zeros(0)
        # Windows in integer nanoseconds and sums from the first detection a window reaches,
        # in seconds from detection a: the same speeds whatever came before (so forgetting
        # settled detections changes nothing) and no precision lost far into a long track.
        half = self.window_s / 2
        half_ns = round(half * NS)
        lo = np.searchsorted(t, t[a:b] - half_ns, "left")
        hi = np.searchsorted(t, t[a:b] + half_ns, "right")
        k0, k1 = int(lo.min()), int(hi.max())  # the detections these windows hold: do they vote?
        klo = np.searchsorted(t, t[k0:k1] - half_ns, "left")
        khi = np.searchsorted(t, t[k0:k1] + half_ns, "right")
        base = int(klo.min())
        lo, hi, klo, khi = lo - base, hi - base, klo - base, khi - base
        ts, p = (t[base:] - t[a]) / NS, xy[base:]
        vote = np.ones(len(ts), bool)
        cums = [_cumsum0(v) for v in _terms(ts, p, vote)]
        held = slice(k0 - base, k1 - base)
        vote[held] = _inliers(_between(cums, klo, khi), ts[held], p[held])
        if not vote.all():
            cums = [_cumsum0(v) for v in _terms(ts, p, vote)]
        n, st, stt, sx, stx, sqq = _between(cums, lo, hi)
        span = ts[np.maximum(hi - 1, lo)] - ts[lo]
        speed, error, good = _fit(n, st, stt, sx, stx, sqq, span, half)
        for k in np.flatnonzero(~good).tolist():  # a sparse stretch
            speed[k], error[k] = _sparse_speed(t, xy, a + k)
        return np.asarray(speed), np.asarray(error)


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


def _fit(
    count: IntArray,
    st: FloatArray,
    stt: FloatArray,
    sx: FloatArray,
    stx: FloatArray,
    sqq: FloatArray,
    span: FloatArray,
    half: float,
) -> tuple[FloatArray, FloatArray, BoolArray]:
    """Least-squares speeds and their standard errors from each window's count and sums of
    t, t², x, t·x and |x|² (NaN where the window is too sparse), and which windows were good
    (3 detections over half of it). The error is the fit's residual scatter (both axes,
    never under NOISE_FLOOR) over the root of the window's spread in time."""
    n = count.astype(np.float64)
    denom = n * stt - st * st  # n^2 var(t): > 0 wherever good
    good = (n >= 3) & (span >= half / 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        slope = (n[:, None] * stx - st[:, None] * sx) / denom[:, None]
        stt_c = denom / n  # sum of (t - mean t)^2
        sxt_c = stx - st[:, None] * sx / n[:, None]
        rss = sqq - (sx * sx).sum(axis=1) / n - (sxt_c * sxt_c).sum(axis=1) / stt_c
        scatter = np.sqrt(np.maximum(rss, 0.0) / (2 * (n - 2)))
        error = np.maximum(scatter, NOISE_FLOOR) / np.sqrt(stt_c)
    speed = np.where(good, np.hypot(slope[:, 0], slope[:, 1]), np.nan)
    return speed, np.where(good, error, np.nan), good


SPARSE_SCATTER = 0.1  # metres: the scatter assumed where too few detections show their own


def _sparse_speed(t: IntArray, xy: FloatArray, i: int) -> tuple[float, float]:
    """Speed at detection i of a track from the _KEEP detections nearest in time (in integer
    ns: a tie takes the earlier detection, exactly), and its standard error; inf when they
    share one time."""
    near = np.argsort(np.abs(t - t[i]), kind="stable")[:_KEEP]
    tt, pp = (t[near] - t[i]) / NS, xy[near]
    if np.ptp(tt) <= 0:
        return float("inf"), float("inf")
    tc = tt - tt.mean()  # sums to 0: the positions need no centring
    stt = float((tc * tc).sum())
    v = (tc[:, None] * pp).sum(axis=0) / stt
    if len(near) > 2:
        res = pp - pp.mean(axis=0) - tc[:, None] * v
        scatter = max(float(np.sqrt((res * res).sum() / (2 * (len(near) - 2)))), NOISE_FLOOR)
    else:
        scatter = SPARSE_SCATTER
    return float(np.hypot(*v)), scatter / float(np.sqrt(stt))


def _terms(ts: FloatArray, p: FloatArray, vote: BoolArray) -> list[npt.NDArray[Any]]:
    """What the window sums add up, of the voting detections: 1, t, t², x, t·x and |x|²."""
    w = vote.astype(np.float64)
    return [
        vote.astype(np.int64),
        ts * w,
        ts * ts * w,
        p * w[:, None],
        ts[:, None] * p * w[:, None],
        (p * p).sum(axis=1) * w,
    ]


def _cumsum0(v: npt.NDArray[Any]) -> npt.NDArray[Any]:
    """Cumulative sums along the first axis with a leading 0."""
    return np.concatenate([np.zeros((1, *v.shape[1:]), v.dtype), np.cumsum(v, axis=0)])


def _between(cums: list[npt.NDArray[Any]], lo: IntArray, hi: IntArray) -> Sums:
    """Window sums [lo, hi) from the cumulative sums of :func:`_terms`."""
    n, st, stt, sx, stx, sqq = (c[hi] - c[lo] for c in cums)
    return n, st, stt, sx, stx, sqq


def _inliers(sums: Sums, t: FloatArray, xy: FloatArray) -> BoolArray:
    """Which detections (times t, positions xy) vote: within OUTLIER_M of the least-squares
    line of their own window (its sums), or in a window of fewer than OUTLIER_MIN detections."""
    count, st, stt, sx, stx, _ = sums
    n = count.astype(np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        slope = (n[:, None] * stx - st[:, None] * sx) / (n * stt - st * st)[:, None]
        line = sx / n[:, None] + slope * (t - st / n)[:, None]
        off = np.hypot(*(xy - line).T)
    return np.asarray(~((count >= OUTLIER_MIN) & (off > OUTLIER_M)))


def _own_cumsums(v: FloatArray, start: IntArray, sizes: IntArray) -> FloatArray:
    """Each track's own cumulative sums of v (rows of tracks laid end to end), with a 0
    before each track's: a track's window sums are then exactly what it alone would give."""
    zero = np.zeros((1, *v.shape[1:]), v.dtype)
    parts = []
    for a, m in zip(start.tolist(), sizes.tolist(), strict=True):
        parts += [zero, np.cumsum(v[a : a + m], axis=0)]
    return np.concatenate(parts)
