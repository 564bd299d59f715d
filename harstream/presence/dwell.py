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
    t: list[int] = field(default_factory=list)
    xy: list[tuple[float, float]] = field(default_factory=list)
    key: list[int] = field(default_factory=list)
    seconds: list[float] = field(default_factory=list)
    done: int = 0  # detections [0, done) are settled
    run_start: int | None = None  # bag time of the current slow run's first detection
    run_dwell: bool = False
    run: list[int] = field(default_factory=list)  # unsettled detections of the current run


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
        keys, times = np.asarray(key)[order], np.asarray(t_ns, np.int64)[order]
        pts = np.asarray(xy, np.float64).reshape(-1, 2)[order]
        secs = np.asarray(seconds, np.float64)[order]
        for tid, idx in zip(ids.tolist(), np.split(np.arange(len(order)), bounds), strict=True):
            rec = self._tracks.setdefault(tid, _Track())
            rec.t += times[idx].tolist()
            rec.xy += [(x, y) for x, y in pts[idx].tolist()]
            rec.key += keys[idx].tolist()
            rec.seconds += secs[idx].tolist()

    def settle(self, now_ns: int | None) -> Settled:
        """Decide every detection whose future is known at bag time ``now_ns`` (None: all)."""
        keys: list[int] = []
        tracks: list[int] = []
        times: list[int] = []
        xys: list[tuple[float, float]] = []
        secs: list[float] = []
        flags: list[bool] = []
        for tid in list(self._tracks):
            rec = self._tracks[tid]
            ended = now_ns is None or now_ns - rec.t[-1] > TRACK_GONE_S * NS
            idx, dwell = self._decide(rec, now_ns, ended)
            keys += [rec.key[i] for i in idx]
            tracks += [tid] * len(idx)
            times += [rec.t[i] for i in idx]
            xys += [rec.xy[i] for i in idx]
            secs += [rec.seconds[i] for i in idx]
            flags += dwell
            if ended:
                del self._tracks[tid]
            else:
                self._trim(rec)
        if not keys:
            return Settled.empty()
        return Settled(
            np.array(keys, np.int64),
            np.array(tracks, np.int64),
            np.array(times, np.int64),
            np.array(xys, np.float64).reshape(-1, 2),
            np.array(secs, np.float64),
            np.array(flags, bool),
        )

    # ------------------------------------------------------------------------------------
    def _decide(self, rec: _Track, now_ns: int | None, ended: bool) -> tuple[list[int], list[bool]]:
        """Run the slow-run state machine over the detections whose speed is known."""
        n = len(rec.t)
        t = np.asarray(rec.t, np.int64)
        if ended or now_ns is None:
            ready = n
        else:
            ready = max(rec.done, int(np.searchsorted(t, now_ns - self.window_s / 2 * NS, "right")))
        speed = self._speeds(t, np.asarray(rec.xy, np.float64), rec.done, ready)
        out_idx: list[int] = []
        out_dwell: list[bool] = []
        for i in range(rec.done, ready):
            if speed[i - rec.done] < self.speed:
                if rec.run_start is None:
                    rec.run_start, rec.run_dwell = rec.t[i], False
                if rec.run_dwell:
                    out_idx.append(i)
                    out_dwell.append(True)
                    continue
                rec.run.append(i)
                if rec.t[i] - rec.run_start >= self.min_s * NS:
                    rec.run_dwell = True
                    out_idx += rec.run
                    out_dwell += [True] * len(rec.run)
                    rec.run = []
            else:  # the run ends here; a run that did not last was transit
                out_idx += [*rec.run, i]
                out_dwell += [False] * (len(rec.run) + 1)
                rec.run, rec.run_start, rec.run_dwell = [], None, False
        rec.done = ready
        if ended and rec.run:
            out_idx += rec.run
            out_dwell += [rec.run_dwell] * len(rec.run)
            rec.run = []
        return out_idx, out_dwell

    def _trim(self, rec: _Track) -> None:
        """Forget settled detections no later speed needs."""
        if rec.done == 0:
            return
        t = rec.t
        first = t[rec.done] if rec.done < len(t) else t[-1]
        cut = int(np.searchsorted(np.asarray(t, np.int64), first - self.window_s / 2 * NS, "left"))
        cut = min(cut, max(rec.done - _KEEP, 0), *(rec.run[:1] or [cut]))
        if cut <= 0:
            return
        del rec.t[:cut], rec.xy[:cut], rec.key[:cut], rec.seconds[:cut]
        rec.done -= cut
        rec.run = [i - cut for i in rec.run]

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
        n = (hi - lo).astype(np.float64)
        st, stt = c[hi] - c[lo], ctt[hi] - ctt[lo]
        sx, stx = cx[hi] - cx[lo], ctx[hi] - ctx[lo]
        denom = n * stt - st * st  # n^2 var(t): > 0 wherever good
        span = ts[np.maximum(hi - 1, lo)] - ts[lo]
        good = (n >= 3) & (span >= half / 2)
        with np.errstate(divide="ignore", invalid="ignore"):
            slope = (n[:, None] * stx - st[:, None] * sx) / denom[:, None]
        speed = np.where(good, np.hypot(slope[:, 0], slope[:, 1]), np.nan)
        for k in np.flatnonzero(~good):  # a sparse stretch: the nearest detections in time
            i = a + int(k)  # (in integer ns: a tie takes the earlier detection, exactly)
            near = np.argsort(np.abs(t - t[i]), kind="stable")[:_KEEP]
            tt, pp = (t[near] - t[i]) / NS, xy[near]
            if np.ptp(tt) <= 0:
                speed[k] = np.inf
                continue
            tc = tt - tt.mean()  # sums to 0: the positions need no centring
            v = (tc[:, None] * pp).sum(axis=0) / (tc * tc).sum()
            speed[k] = float(np.hypot(*v))
        return np.asarray(speed)
