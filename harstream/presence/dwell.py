"""Dwell or transit: which detections are someone staying, and which someone passing.

A track's speed at each detection is the least-squares slope of its positions over a window
of ``window_s`` seconds centred on it (with fewer than 3 detections there: over the 4
detections of the track nearest in time). A detection is **slow** below ``speed`` m/s. Slow
detections in a row form a run; a run that lasts ``min_s`` seconds or more (first to last
detection, gaps included: a track re-found where it was is still the same run) is **dwell**,
the rest is **transit**. Only dwell makes HARs; transit is kept and logged.

Online: a detection is settled once the track's future it needs is known (``window_s / 2``
seconds for its speed, up to ``min_s`` more for its run), or when the track ends, or at the end.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from harstream.errors import ParameterError
from harstream.observation import FloatArray, IntArray

BoolArray = npt.NDArray[np.bool_]

NS = 1_000_000_000
SPEED = 0.3  # m/s: slower is someone staying
WINDOW_S = 4.0  # seconds of track the speed is measured over
MIN_S = 5.0  # seconds a slow run must last to be dwell
TRACK_GONE_S = 60.0  # a track not seen for this long has ended (the chainer's still gap)
_KEEP = 4  # settled detections kept per track for later speeds


@dataclass(frozen=True)
class Settled:
    """Detections whose motion is decided: their keys (store rows), tracks, bag times, (N, 2)
    positions, the seconds each represents, and whether each is dwell."""

    key: IntArray
    track: IntArray
    t_ns: IntArray
    xy: FloatArray
    seconds: FloatArray
    dwell: npt.NDArray[np.bool_]

    @staticmethod
    def empty() -> Settled:
        z = np.zeros(0, np.int64)
        return Settled(z, z, z, np.zeros((0, 2)), np.zeros(0), np.zeros(0, bool))


@dataclass
class _Track:
    t: IntArray = field(default_factory=lambda: np.zeros(0, np.int64))
    xy: FloatArray = field(default_factory=lambda: np.zeros((0, 2)))
    key: IntArray = field(default_factory=lambda: np.zeros(0, np.int64))
    seconds: FloatArray = field(default_factory=lambda: np.zeros(0))
    done: int = 0  # detections [0, done) are settled
    run_start: int | None = None  # bag time of the current slow run's first detection
    run_dwell: bool = False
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
                self._tracks[tid] = _Track(times[a:b], pts[a:b], keys[a:b], secs[a:b])
                continue
            rec.t = np.concatenate([rec.t, times[a:b]])
            rec.xy = np.concatenate([rec.xy, pts[a:b]])
            rec.key = np.concatenate([rec.key, keys[a:b]])
            rec.seconds = np.concatenate([rec.seconds, secs[a:b]])

    def settle(self, now_ns: int | None) -> Settled:
        """Decide every detection whose future is known at bag time ``now_ns`` (None: all)."""
        got: list[tuple[IntArray, IntArray, IntArray, FloatArray, FloatArray, BoolArray]] = []
        # every track at once where none has a past (a position file read at once)
        fresh = self._settle_fresh() if now_ns is None else {}
        for tid in list(self._tracks):
            rec = self._tracks[tid]
            ended = now_ns is None or now_ns - int(rec.t[-1]) > TRACK_GONE_S * NS
            i, dwell = fresh[tid] if tid in fresh else self._decide(rec, now_ns, ended)
            if len(i):
                tracks = np.full(len(i), tid, np.int64)
                got.append((rec.key[i], tracks, rec.t[i], rec.xy[i], rec.seconds[i], dwell))
            if ended:
                del self._tracks[tid]
            else:
                self._trim(rec)
        if not got:
            return Settled.empty()
        key, track, t, xy, seconds, dwell = (np.concatenate(c) for c in zip(*got, strict=True))
        return Settled(key, track, t, xy.reshape(-1, 2), seconds, dwell)

    # ------------------------------------------------------------------------------------
    def _decide(
        self, rec: _Track, now_ns: int | None, ended: bool
    ) -> tuple[IntArray, npt.NDArray[np.bool_]]:
        """The slow-run state machine over the detections whose speed is known, a run at a
        time: the slow detections between two fast ones are one run, dwell when it lasts
        ``min_s`` (the first of them continues the run the track was in). Returns the indices
        decided (ascending) and whether each is dwell; the last run, still open, waits."""
        t = rec.t
        a = rec.done
        if ended or now_ns is None:
            ready = len(t)
        else:
            ready = max(a, int(np.searchsorted(t, now_ns - self.window_s / 2 * NS, "right")))
        slow = self._speeds(t, rec.xy, a, ready) < self.speed
        fast = np.flatnonzero(~slow)
        starts = np.concatenate([[0], fast + 1])  # run j: positions starts[j] .. ends[j] - 1
        ends = np.concatenate([fast, [len(slow)]])
        has = ends > starts
        run_t0 = np.zeros(len(starts), np.int64)
        last_t = np.zeros(len(starts), np.int64)
        run_t0[has], last_t[has] = t[a + starts[has]], t[a + ends[has] - 1]
        full = has.copy()  # runs with a start: the open one the track was in, and any new one
        if rec.run_start is not None:
            run_t0[0], full[0] = rec.run_start, True
        reached = has & (last_t - run_t0 >= self.min_s * NS)
        reached[0] |= rec.run_dwell
        seg: IntArray = np.cumsum(~slow) - ~slow  # the run each position is in (or closes)
        n_runs = len(fast)  # runs [0, n_runs) are closed by a fast detection
        flags = np.where(slow, reached[seg], False)
        decided = ~slow | (seg < n_runs) | reached[n_runs]
        idx = np.flatnonzero(decided) + a
        dwell = flags[decided]
        if n_runs > 0 or reached[0]:  # the open run the track was in is decided
            idx = np.concatenate([rec.run, idx])
            dwell = np.concatenate([np.full(len(rec.run), bool(reached[0])), dwell])
            rec.run = np.zeros(0, np.int64)
        waiting = np.flatnonzero(slow & (seg == n_runs) & ~reached[n_runs]) + a
        rec.run = np.concatenate([rec.run, waiting])
        if full[n_runs]:
            rec.run_start, rec.run_dwell = int(run_t0[n_runs]), bool(reached[n_runs])
        else:
            rec.run_start, rec.run_dwell = None, False
        rec.done = ready
        if ended and len(rec.run):
            idx = np.concatenate([idx, rec.run])
            dwell = np.concatenate([dwell, np.full(len(rec.run), rec.run_dwell)])
            rec.run = np.zeros(0, np.int64)
        return idx.astype(np.int64), dwell.astype(bool)

    def _trim(self, rec: _Track) -> None:
        """Forget settled detections no later speed needs."""
        if rec.done == 0:
            return
        t = rec.t
        first = t[rec.done] if rec.done < len(t) else t[-1]
        cut = int(np.searchsorted(t, first - self.window_s / 2 * NS, "left"))
        cut = min(cut, max(rec.done - _KEEP, 0), *(rec.run[:1].tolist() or [cut]))
        if cut <= 0:
            return
        rec.t, rec.xy, rec.key = rec.t[cut:], rec.xy[cut:], rec.key[cut:]
        rec.seconds = rec.seconds[cut:]
        rec.done -= cut
        rec.run = rec.run - cut

    def _settle_fresh(self) -> dict[int, tuple[IntArray, BoolArray]]:
        """:meth:`_decide` of every ended track with nothing settled yet, all in one pass
        (the same speeds, bit for bit: each track's sums are its own cumulative sums; the same
        runs). Returns the tracks' decided indices and dwell flags."""
        tids = [k for k, r in self._tracks.items() if r.done == 0 and r.run_start is None]
        if len(tids) < 2:
            return {}
        recs = [self._tracks[k] for k in tids]
        got = self._speeds_of(recs)
        if got is None:
            return {}
        speed, g, start, sizes, t = got
        slow = speed < self.speed
        # runs: slow detections in a row within a track; dwell when one lasts min_s
        first = slow & (np.r_[True, ~slow[:-1]] | (np.arange(len(t)) == start[g]))
        run = np.cumsum(first) - 1
        run_t0 = t[first]
        run_t1 = np.zeros(len(run_t0), np.int64)
        np.maximum.at(run_t1, run[slow], t[slow])
        dwell = np.zeros(len(t), bool)
        dwell[slow] = (run_t1 - run_t0 >= self.min_s * NS)[run[slow]]
        return {  # every detection of each (the tracks end: settle lets them go)
            k: (np.arange(m, dtype=np.int64), dwell[a : a + m])
            for k, a, m in zip(tids, start.tolist(), sizes.tolist(), strict=True)
        }

    def _speeds_of(
        self, recs: list[_Track]
    ) -> tuple[FloatArray, IntArray, IntArray, IntArray, IntArray] | None:
        """The speeds of whole tracks laid end to end (each track's bit for bit what
        :meth:`_speeds` gives it alone), each detection's track, the tracks' starts and
        sizes, and the times; None when the tracks span too long to lay out in int64."""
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
        cums = [_own_cumsums(v, start, sizes) for v in (ts, ts * ts, xy, ts[:, None] * xy)]
        li, hi_ = lo + g, hi + g  # the cumulative sums carry a leading 0 per track
        st, stt, sx, stx = (c[hi_] - c[li] for c in cums)
        span = ts[np.maximum(hi - 1, lo)] - ts[lo]
        speed, good = _fit(hi - lo, st, stt, sx, stx, span, half)
        for i in np.flatnonzero(~good).tolist():
            r = recs[g[i]]
            speed[i] = _sparse_speed(r.t, r.xy, i - int(start[g[i]]))
        return speed, g, start, sizes, t

    def _speeds(self, t: IntArray, xy: FloatArray, a: int, b: int) -> FloatArray:
        """(b - a,) speeds (m/s) of detections a..b-1; inf where unknowable."""
        if b <= a:
            return np.zeros(0)
        # Windows in integer nanoseconds and sums from the first detection a window reaches,
        # in seconds from detection a: the same speeds whatever came before (so forgetting
        # settled detections changes nothing) and no precision lost far into a long track.
        half = self.window_s / 2
        half_ns = round(half * NS)
        lo = np.searchsorted(t, t[a:b] - half_ns, "left")
        hi = np.searchsorted(t, t[a:b] + half_ns, "right")
        base = int(lo.min())
        lo, hi = lo - base, hi - base
        ts, p = (t[base:] - t[a]) / NS, xy[base:]
        c = np.concatenate([[0.0], np.cumsum(ts)])
        cx = np.concatenate([[[0.0, 0.0]], np.cumsum(p, axis=0)])
        ctt = np.concatenate([[0.0], np.cumsum(ts * ts)])
        ctx = np.concatenate([[[0.0, 0.0]], np.cumsum(ts[:, None] * p, axis=0)])
        st, stt, sx, stx = (v[hi] - v[lo] for v in (c, ctt, cx, ctx))
        span = ts[np.maximum(hi - 1, lo)] - ts[lo]
        speed, good = _fit(hi - lo, st, stt, sx, stx, span, half)
        for k in np.flatnonzero(~good).tolist():  # a sparse stretch
            speed[k] = _sparse_speed(t, xy, a + k)
        return np.asarray(speed)


def _fit(
    count: IntArray,
    st: FloatArray,
    stt: FloatArray,
    sx: FloatArray,
    stx: FloatArray,
    span: FloatArray,
    half: float,
) -> tuple[FloatArray, BoolArray]:
    """Least-squares speeds from each window's count and sums of t, t², x and t·x (NaN where
    the window is too sparse), and which windows were good (3 detections over half of it)."""
    n = count.astype(np.float64)
    denom = n * stt - st * st  # n^2 var(t): > 0 wherever good
    good = (n >= 3) & (span >= half / 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        slope = (n[:, None] * stx - st[:, None] * sx) / denom[:, None]
    return np.where(good, np.hypot(slope[:, 0], slope[:, 1]), np.nan), good


def _sparse_speed(t: IntArray, xy: FloatArray, i: int) -> float:
    """Speed at detection i of a track from the _KEEP detections nearest in time (in integer
    ns: a tie takes the earlier detection, exactly); inf when they share one time."""
    near = np.argsort(np.abs(t - t[i]), kind="stable")[:_KEEP]
    tt, pp = (t[near] - t[i]) / NS, xy[near]
    if np.ptp(tt) <= 0:
        return float("inf")
    tc = tt - tt.mean()  # sums to 0: the positions need no centring
    v = (tc[:, None] * pp).sum(axis=0) / (tc * tc).sum()
    return float(np.hypot(*v))


def _own_cumsums(v: FloatArray, start: IntArray, sizes: IntArray) -> FloatArray:
    """Each track's own cumulative sums of v (rows of tracks laid end to end), with a 0
    before each track's: a track's window sums are then exactly what it alone would give."""
    zero = np.zeros((1, *v.shape[1:]))
    parts = []
    for a, m in zip(start.tolist(), sizes.tolist(), strict=True):
        parts += [zero, np.cumsum(v[a : a + m], axis=0)]
    return np.concatenate(parts)
