"""The presence method over a set of positions at once (``harstream regions``, ``eval``).

Position files say where people were, and sometimes where the robot was (``robot_x,robot_y``
columns). Coverage then comes from the robot: at every time stamp of the file the robot saw a
disc of ``view_range`` round it (cut by the map's walls when a map is given) for the time until
the next stamp (at most MAX_PERIOD_S), and wherever it saw someone. Files without a robot (ETH/UCY,
Edinburgh: a fixed camera) have a **fixed observer**: every cell of the data's extent was
observed for the whole span. Track ids in the file are used as they are; positions without one
are chained. Each position stands for the time to the next stamp of its track's source.
"""

from __future__ import annotations

import time

import numpy as np

from harstream.clustering.hars import Har
from harstream.errors import ParameterError, SourceError
from harstream.geometry.occupancy import OccupancyMap
from harstream.observation import IntArray, Observations
from harstream.preprocess.reject import KEPT, preprocess
from harstream.presence.model import PresenceModel
from harstream.presence.params import MAX_PERIOD_S, PresenceParams
from harstream.presence.result import DWELL, TRANSIT, UNKNOWN, PresenceResult
from harstream.temporal.cells import CellBins

NS = 1_000_000_000
MARGIN = 1.0  # metres a fixed observer sees beyond the data's extent
MAX_FIXED_AREA_M2 = 1e6  # a fixed camera sees a square, a hall, a forum: not a square kilometre


def find_presence(
    obs: Observations,
    params: PresenceParams,
    occupancy: OccupancyMap | None = None,
    track: IntArray | None = None,
) -> PresenceResult:
    """Run pre-processing, coverage, tracks, dwell and regions over ``obs`` (input order kept)."""
    clock = time.perf_counter()
    status = preprocess(obs, max_range=params.range_limit, occupancy=occupancy).astype("<U12")
    n = len(obs)
    known = np.full(n, -1, np.int64) if track is None else np.asarray(track, np.int64)
    model = PresenceModel(params)
    order = np.argsort(obs.t_ns, kind="stable")
    stamps, first = np.unique(obs.t_ns[order], return_index=True)
    gaps = np.minimum(np.diff(stamps, append=stamps[-1] if len(stamps) else 0) / NS, MAX_PERIOD_S)
    if len(stamps) > 1:
        gaps[-1] = float(np.median(gaps[:-1]))
    period = gaps[np.searchsorted(stamps, obs.t_ns)] if n else np.zeros(0)
    valid = np.asarray(status == KEPT)
    robot_known = np.asarray(np.isfinite(obs.robot_xy).all(axis=1))
    if robot_known.any():
        _robot_views(model, obs, order, stamps, first, gaps, valid, robot_known, occupancy)
    elif valid.any():
        lo, hi = _fixed_view(obs.xy[valid])
        span = (int(obs.t_ns.max()) - int(obs.t_ns.min())) / NS + float(np.median(gaps))
        model.observe_everything(lo, hi, span, int(obs.t_ns.max()))
    rows = order[valid[order]]
    for source in np.unique(obs.source[rows]).tolist():
        mine = rows[obs.source[rows] == source]
        model.detect(str(source), mine, obs.t_ns[mine], obs.xy[mine], period[mine], known[mine])
    end = int(obs.t_ns.max()) if n else 0
    up = model.update(end, final=True)
    status[up.rows] = up.status
    tracks = np.full(n, -1, np.int64)
    if up.track is not None:
        tracks[up.rows] = up.track
    assert set(np.unique(status[valid]).tolist()) <= {DWELL, TRANSIT, UNKNOWN}
    result = model.result(obs, status, tracks)
    result.seconds = {"presence": time.perf_counter() - clock}
    return result


def hars_before(
    obs: Observations,
    params: PresenceParams,
    until_ns: int | None,
    occupancy: OccupancyMap | None = None,
    track: IntArray | None = None,
) -> tuple[list[Har], CellBins]:
    """What a forecast fits: the HARs of the positions before ``until_ns`` (None: all of
    them) and the time bins of every position (the bins after it are what it is scored on).

    The positions before and after ``until_ns`` are found apart, as two recordings would be,
    and their bins added (each position read once: a stay across ``until_ns`` is two)."""
    if until_ns is None:
        everything = find_presence(obs, params, occupancy, track)
        assert everything.bins is not None
        return everything.hars, everything.bins
    before = np.asarray(obs.t_ns < until_ns)
    if not before.any():
        raise ParameterError("no position before --train-until")
    parts = []
    for rows in (np.flatnonzero(before), np.flatnonzero(~before)):
        if len(rows):
            known = None if track is None else np.asarray(track)[rows]
            parts.append(find_presence(obs.take(rows), params, occupancy, known))
    bins = parts[0].bins
    assert bins is not None
    for later in parts[1:]:
        assert later.bins is not None
        bins = bins.merge(later.bins)
    return parts[0].hars, bins


def _fixed_view(xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The box a fixed observer sees: the positions' extent and a margin, refused (one line)
    when it is wider than any camera's view, as one corrupt coordinate makes it."""
    lo, hi = xy.min(axis=0) - MARGIN, xy.max(axis=0) + MARGIN
    w, h = (hi - lo).tolist()
    if not w * h <= MAX_FIXED_AREA_M2:  # also inf and NaN
        raise SourceError(
            f"positions without a robot span {w:.3g} m x {h:.3g} m, more than "
            f"{MAX_FIXED_AREA_M2 / 1e6:g} km² one fixed observer can see: is a coordinate "
            "corrupt? (give robot_x,robot_y columns for a moving observer)"
        )
    return lo, hi


def _robot_views(
    model: PresenceModel,
    obs: Observations,
    order: IntArray,
    stamps: IntArray,
    first: IntArray,
    gaps: np.ndarray,
    valid: np.ndarray,
    robot_known: np.ndarray,
    occupancy: OccupancyMap | None,
) -> None:
    """One view per time stamp whose robot position is known."""
    at = order[first]  # the first row of each stamp
    keep = robot_known[at]
    bounds = np.r_[first, len(order)]
    seen = []
    for k in np.flatnonzero(keep).tolist():
        rows = order[bounds[k] : bounds[k + 1]]
        seen.append(obs.xy[rows[valid[rows]]])
    poses = np.column_stack([obs.robot_xy[at[keep]], np.full(int(keep.sum()), np.nan)])
    model.observe_discs(poses, gaps[keep], stamps[keep], occupancy, seen)
