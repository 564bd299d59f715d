"""Whether a laser stands still, told from its own scans (no TF needed).

A laser that stands sees the walls where it saw them: a beam's range a second ago differs from
now by the sensor's noise, as much as it differs from the last scan. One that moves (or turns)
sees the room shift: the change over a second is many times the change from one scan to the
next. So a scan's laser is *still* when the median change of its beams' ranges against its scan
about LAG_S before is at most STILL_RATIO times the median change against its last scan, plus
STILL_M, and at most MOVED_SHARE of its beams changed by more than NOISE_TIMES that scan's
noise (its median change from the last scan) plus CHANGE_M: driven past walls parallel to its
path, most beams see what they saw and the median alone would call it still. People walking
through the view move a minority of the beams, which both ignore (every k-th of BEAMS beams is
compared). A laser driven along bare parallel walls and nothing else still looks still: only
what stands along them (doors, furniture) moves in its frame, and that is what a moving
frame's false people come from. The first LAG_S of a laser's scans are compared with the scan
LAG_S after them (or the last). The laser *stands* at a scan when it was still at every one of
its scans of the last STAND_S seconds (a laser that just stopped has moved the furniture
through its own frame), or since its first.

On the real leg_tracker bags the margin is wide: the standing lasers' scans change 0.3-0.7 cm
(median) over a second and from scan to scan alike; negative_2's moving lasers 75-79 cm over
a second against 9-11 cm from scan to scan, and the Moving Robot bag's 15 cm against 2 cm.

A standing laser's own frame is a fixed frame: the tracker gets there what it gets in the world
frame (:mod:`harstream.tracking.laser`).
"""

from __future__ import annotations

import warnings

import numpy as np

from harstream.sources.convert import Scan

LAG_S = 1.0
STILL_RATIO = 2.0
STILL_M = 0.01
NOISE_TIMES = 3.0
CHANGE_M = 0.02
MOVED_SHARE = 0.5
STAND_S = 2.0
BEAMS = 128  # beams compared per scan (every k-th): a median of 128 is steady enough


def standing(scans: list[Scan]) -> list[int | None]:
    """Per scan, where its laser (its frame) stood still for the STAND_S seconds up to it (or
    since its first scan): the bag time since which it has been still; else None (also for a
    laser with under 3 scans, or whose beam count changes)."""
    out: list[int | None] = [None] * len(scans)
    frames: dict[str, list[int]] = {}
    for k, s in enumerate(scans):
        frames.setdefault(s.frame, []).append(k)
    for rows in frames.values():
        mine = [scans[k] for k in rows]
        t = np.array([s.t_ns for s in mine], np.int64)
        still = _still(mine, t)
        moved = np.concatenate([[0], np.cumsum(~still)])  # scans not still up to each
        first = np.searchsorted(t, t - int(STAND_S * 1e9))  # the window's first scan
        stands = moved[np.arange(len(t)) + 1] - moved[first] == 0
        run = np.maximum.accumulate(np.where(still, 0, np.arange(len(t)) + 1))  # its first
        for k, ok, r in zip(rows, stands.tolist(), run.tolist(), strict=True):
            if ok:
                out[k] = int(t[r])
    return out


def _still(scans: list[Scan], t: np.ndarray) -> np.ndarray:
    """(N,) whether one laser's scans (in bag-time order, at times ``t``) were each still."""
    n = len(scans)
    if n < 3 or len({len(s.ranges) for s in scans}) != 1:
        return np.zeros(n, bool)
    lag = max(1, round(LAG_S * 1e9 / max(float(np.median(np.diff(t))), 1.0)))
    if n <= lag:
        return np.zeros(n, bool)
    step = max(1, len(scans[0].ranges) // BEAMS)
    r = np.array([s.ranges[::step] for s in scans], np.float64)
    with warnings.catch_warnings():  # a scan with no valid beam: NaN, not still
        warnings.simplefilter("ignore", RuntimeWarning)
        # scan k against the scan lag before it; the first lag scans against the one lag after
        k = np.arange(n)
        before = r[np.where(k >= lag, k - lag, np.minimum(k + lag, n - 1))]
        noise = np.nanmedian(np.abs(r[1:] - r[:-1]), axis=1)  # from one scan to the next
        noise = np.concatenate([noise[:1], noise])
        drift = np.nanmedian(np.abs(r - before), axis=1)  # over LAG_S
    valid = np.isfinite(r) & np.isfinite(before)
    tol = (NOISE_TIMES * noise + CHANGE_M)[:, None]
    changed = (valid & (np.abs(np.where(valid, r - before, 0.0)) > tol)).sum(axis=1)
    few = changed <= MOVED_SHARE * valid.sum(axis=1)
    return np.asarray((drift <= STILL_RATIO * noise + STILL_M) & few)
