"""Every position a run has seen, as growable columns (amortised O(1) append)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from harstream.observation import IntArray, Observations
from harstream.preprocess.reject import KEPT, REASONS

SOURCE_NAMES = ("camera", "laser", "positions")
# status codes: what the pipeline decided about a position; rejections keep their reason.
# "kept" is also what a valid position is until its region model decides (kept / filtered for
# the thesis method, dwell / transit for presence).
STATUS_NAMES = ("kept", "filtered", *REASONS, "no_depth", "no_tf", "dwell", "transit")
KEPT_CODE = 0
FILTERED_CODE = 1
STATUS_CODE = {name: k for k, name in enumerate(STATUS_NAMES)}
UNDECIDED = -1
_COLUMNS = ("t_ns", "xy", "robot_xy", "score", "source", "status", "decision", "track")


class PositionStore:
    """Columns of every position: t_ns, xy, robot_xy, score, source code, pre-processing status
    code, the region model's decision (a status code, or UNDECIDED) and track id (-1: none).

    Memory is 59 bytes per position (the positions table and the thesis method's DBSCAN need
    them; the presence method's own state is its grids).
    """

    def __init__(self, capacity: int = 4096) -> None:
        self.n = 0
        self.t_ns = np.empty(capacity, np.int64)
        self.xy = np.empty((capacity, 2))
        self.robot_xy = np.empty((capacity, 2))
        self.score = np.empty(capacity)
        self.source = np.empty(capacity, np.int8)
        self.status = np.empty(capacity, np.int8)
        self.decision = np.empty(capacity, np.int8)
        self.track = np.empty(capacity, np.int64)

    def _grow(self, need: int) -> None:
        cap = len(self.t_ns)
        if need <= cap:
            return
        new = max(need, 2 * cap)
        for name in _COLUMNS:
            old = getattr(self, name)
            arr = np.empty((new, *old.shape[1:]), old.dtype)
            arr[: self.n] = old[: self.n]
            setattr(self, name, arr)

    def append(
        self,
        obs: Observations,
        source: int,
        status: npt.NDArray[np.int8],
    ) -> None:
        """Add a batch of one source with its pre-processing status codes."""
        k = len(obs)
        if k == 0:
            return
        self._grow(self.n + k)
        s = slice(self.n, self.n + k)
        self.t_ns[s], self.xy[s], self.robot_xy[s] = obs.t_ns, obs.xy, obs.robot_xy
        self.score[s], self.source[s], self.status[s] = obs.score, source, status
        self.decision[s], self.track[s] = UNDECIDED, -1
        self.n += k

    def decide(
        self, rows: IntArray, status: npt.NDArray[np.str_], track: IntArray | None = None
    ) -> None:
        """The region model's decision for these rows (status names), and their tracks."""
        self.decision[rows] = [STATUS_CODE[str(v)] for v in status.tolist()]
        if track is not None:
            self.track[rows] = track

    def codes(self, rows: slice) -> npt.NDArray[np.int8]:
        """Status codes as of now: the decision where there is one, else pre-processing's."""
        d, st = self.decision[rows], self.status[rows]
        return np.where(d != UNDECIDED, d, st).astype(np.int8)

    def names(self) -> npt.NDArray[np.str_]:
        """(n,) status names as of now."""
        return np.asarray(STATUS_NAMES)[self.codes(slice(0, self.n))].astype("<U12")

    def decided_upto(self, start: int) -> int:
        """The first row at or after ``start`` whose valid position is still undecided (n if
        none): rows before it have their final status for now."""
        s = slice(start, self.n)
        open_ = (self.status[s] == KEPT_CODE) & (self.decision[s] == UNDECIDED)
        hit = np.flatnonzero(open_)
        return start + int(hit[0]) if len(hit) else self.n

    def observations(self) -> Observations:
        """Everything so far as Observations (copies)."""
        n = self.n
        names = np.asarray(SOURCE_NAMES)[self.source[:n]]
        return Observations(
            self.t_ns[:n].copy(),
            self.xy[:n].copy(),
            names,
            self.robot_xy[:n].copy(),
            self.score[:n].copy(),
        )

    def valid(self) -> IntArray:
        """Indices of the positions that passed pre-processing."""
        return np.flatnonzero(self.status[: self.n] == KEPT_CODE)


def status_codes(status: npt.NDArray[np.str_]) -> npt.NDArray[np.int8]:
    """preprocess()'s status strings as codes."""
    out = np.zeros(len(status), np.int8)
    for name in REASONS:
        out[status == name] = STATUS_CODE[name]
    out[status == KEPT] = KEPT_CODE
    return out
