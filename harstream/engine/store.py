"""Every position a run has seen, as growable columns (amortised O(1) append)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from harstream.observation import IntArray, Observations
from harstream.preprocess.reject import KEPT, REASONS

SOURCE_NAMES = ("camera", "laser", "positions")
# status codes: what the pipeline decided about a position; rejections keep their reason
STATUS_NAMES = ("kept", "filtered", *REASONS, "no_depth", "no_tf")
KEPT_CODE = 0
FILTERED_CODE = 1
STATUS_CODE = {name: k for k, name in enumerate(STATUS_NAMES)}


class PositionStore:
    """Columns t_ns, xy, robot_xy, score, source code and status code of every position.

    Memory is 50 bytes per position. (The density itself lives in the grid, bounded by occupied
    cells; the positions are kept for DBSCAN and for the positions table.)
    """

    def __init__(self, capacity: int = 4096) -> None:
        self.n = 0
        self.t_ns = np.empty(capacity, np.int64)
        self.xy = np.empty((capacity, 2))
        self.robot_xy = np.empty((capacity, 2))
        self.score = np.empty(capacity)
        self.source = np.empty(capacity, np.int8)
        self.status = np.empty(capacity, np.int8)

    def _grow(self, need: int) -> None:
        cap = len(self.t_ns)
        if need <= cap:
            return
        new = max(need, 2 * cap)
        for name in ("t_ns", "xy", "robot_xy", "score", "source", "status"):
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
        self.n += k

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
