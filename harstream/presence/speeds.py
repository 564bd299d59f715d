"""A track's speed at each detection: a robust least-squares slope over a window of time.

The speed at a detection is the least-squares slope of the track's positions over a window of
``window_s`` seconds centred on it (with fewer than 3 voting detections there, or a window
spanning under a quarter of itself: over the NEAREST detections of the track nearest in time),
with its standard error (the fit's own residual scatter, never under ``NOISE_FLOOR``, over the
window's spread in time). A detection more than ``OUTLIER_M`` off the line of its own window
(a false alarm taken into the track, a hop to someone beside) votes in no speed: one such hop in
a sitter's window read as a walk (given-noisy floors, 20 cm noise). Telling who votes needs
each detection's own window, so a speed needs a whole window of the track's future.

Sums are cumulative over the track (1, t, t², x, t·x, |x|² of the voting detections), so every
window costs O(1); windows are in integer nanoseconds, and sums start at the first detection a
window reaches, in seconds from the first detection asked for: the same speeds whatever came
before, and no precision lost far into a long track.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from harstream.observation import FloatArray, IntArray

BoolArray = npt.NDArray[np.bool_]
Sums = tuple[IntArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]

NS = 1_000_000_000
NEAREST = 4  # detections a sparse stretch's speed is measured over
NOISE_FLOOR = 0.02  # metres: the least position scatter a speed's error assumes
SPARSE_SCATTER = 0.1  # metres: the scatter assumed where too few detections show their own
OUTLIER_M = 0.6  # metres off its window's line: a detection votes in no speed (3 sigma of 20 cm)
OUTLIER_MIN = 5  # ... where that window holds at least this many detections (a line to be off)


def track_speeds(
    t: IntArray, xy: FloatArray, a: int, b: int, window_s: float
) -> tuple[FloatArray, FloatArray]:
    """(b - a,) speeds (m/s) of a track's detections a..b-1 (times t, positions xy; inf where
    unknowable) over windows of ``window_s`` seconds, and their standard errors."""
    if b <= a:
        return np.zeros(0), np.zeros(0)
    # sums from the first detection the windows' windows reach, in seconds from detection a
    # (the module docstring): forgetting settled detections changes nothing
    half = window_s / 2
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


def tracks_speeds(
    times: list[IntArray], xys: list[FloatArray], window_s: float
) -> tuple[FloatArray, FloatArray, IntArray, IntArray, IntArray, IntArray] | None:
    """The speeds and their errors of whole tracks (their times and positions) laid end to end
    (each track's bit for bit what :func:`track_speeds` gives it alone), each detection's
    track, the tracks' starts and sizes, and the times; None when the tracks span too long to
    lay out in int64."""
    sizes = np.array([len(t) for t in times], np.int64)
    start = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    g = np.repeat(np.arange(len(times)), sizes)  # each detection's track
    t = np.concatenate(times)
    rel = t - np.repeat(t[start], sizes)  # ns since the track's first detection
    half = window_s / 2
    half_ns = round(half * NS)
    gap = int(rel.max()) + 2 * half_ns + 1  # tracks laid end to end, windows apart
    if gap * len(times) >= 1 << 62:
        return None
    placed = g * gap + rel
    lo = np.searchsorted(placed, placed - half_ns, "left")
    hi = np.searchsorted(placed, placed + half_ns, "right")
    ts = rel / NS
    xy = np.concatenate(xys)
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
        speed[i], error[i] = _sparse_speed(times[g[i]], xys[g[i]], i - int(start[g[i]]))
    return speed, error, g, start, sizes, t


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


def _sparse_speed(t: IntArray, xy: FloatArray, i: int) -> tuple[float, float]:
    """Speed at detection i of a track from the NEAREST detections nearest in time (in integer
    ns: a tie takes the earlier detection, exactly), and its standard error; inf when they
    share one time."""
    near = np.argsort(np.abs(t - t[i]), kind="stable")[:NEAREST]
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
