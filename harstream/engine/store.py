"""Every position a run has seen, as growable columns (amortised O(1) append), the old ones
on disk for long runs."""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
import numpy.typing as npt

from harstream.errors import SourceError
from harstream.observation import FloatArray, IntArray, Observations
from harstream.preprocess.reject import KEPT, REASONS

SOURCE_NAMES = ("camera", "laser", "positions")
# status codes: what the pipeline decided about a position; rejections keep their reason.
# "kept" is also what a valid position is until its region model decides (kept / filtered for
# the thesis method, dwell / transit / unknown for presence).
STATUS_NAMES = ("kept", "filtered", *REASONS, "no_depth", "no_tf", "dwell", "transit", "unknown")
KEPT_CODE = 0
FILTERED_CODE = 1
STATUS_CODE = {name: k for k, name in enumerate(STATUS_NAMES)}
UNDECIDED = -1
_COLUMNS = ("t_ns", "xy", "robot_xy", "score", "source", "status", "decision", "track")
_SPILL = np.dtype(
    [
        ("t_ns", "<i8"),
        ("xy", "<f8", (2,)),
        ("robot_xy", "<f8", (2,)),
        ("score", "<f8"),
        ("source", "i1"),
        ("status", "i1"),
        ("decision", "i1"),
        ("track", "<i8"),
    ]
)


class PositionStore:
    """Columns of every position: t_ns, xy, robot_xy, score, source code, pre-processing status
    code, the region model's decision (a status code, or UNDECIDED) and track id (-1: none).

    Memory is 59 bytes per position. With ``spill`` (the presence method, whose decisions are
    final once made), rows that are decided and were sent to the sink go to a file once more
    than ``keep`` rows are in memory, so that a watch of weeks holds a bounded number of rows;
    :meth:`observations`, :meth:`names` and :meth:`tracks` read them back at the end. Row
    numbers are the run's own everywhere (spilled rows included). The file is ``path`` (a
    watch's state folder: a saved state of the store names how many of its rows are its own,
    and reading the state back cuts off the rows spilled after it), else an unnamed temporary.
    """

    def __init__(
        self,
        capacity: int = 4096,
        spill: bool = False,
        keep: int = 8192,
        path: Path | None = None,
    ) -> None:
        self.n = 0  # rows so far; rows [base, n) are in memory, [0, base) spilled
        self.base = 0
        self.keep = keep
        self.spill = spill
        self.path = path
        self._file: BinaryIO | None = None  # opened at the first spill, gone at close()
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
            arr[: self.n - self.base] = old[: self.n - self.base]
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
        at = self.n - self.base
        self._grow(at + k)
        s = slice(at, at + k)
        self.t_ns[s], self.xy[s], self.robot_xy[s] = obs.t_ns, obs.xy, obs.robot_xy
        self.score[s], self.source[s], self.status[s] = obs.score, source, status
        self.decision[s], self.track[s] = UNDECIDED, -1
        self.n += k

    def decide(
        self, rows: IntArray, status: npt.NDArray[np.str_], track: IntArray | None = None
    ) -> None:
        """The region model's decision for these rows (status names), and their tracks."""
        local = np.asarray(rows, np.int64) - self.base
        if len(local) and local.min() < 0:
            raise AssertionError("a decision for a row already spilled")  # a bug, not input
        self.decision[local] = [STATUS_CODE[str(v)] for v in status.tolist()]
        if track is not None:
            self.track[local] = track

    def _local(self, rows: slice) -> slice:
        start, stop, _ = rows.indices(self.n)
        if start < self.base:
            raise AssertionError("rows already spilled")
        return slice(start - self.base, stop - self.base)

    def rows(self, rows: slice) -> tuple[IntArray, FloatArray, npt.NDArray[np.int8]]:
        """(t_ns, xy, status codes) of rows in memory: what the sink draws."""
        s = self._local(rows)
        return self.t_ns[s], self.xy[s], _status_of(self.decision[s], self.status[s])

    def decided_upto(self, start: int) -> int:
        """The first row at or after ``start`` whose valid position is still undecided (n if
        none): rows before it have their final status for now."""
        s = self._local(slice(start, self.n))
        open_ = (self.status[s] == KEPT_CODE) & (self.decision[s] == UNDECIDED)
        hit = np.flatnonzero(open_)
        return start + int(hit[0]) if len(hit) else self.n

    def spill_upto(self, k: int) -> None:
        """Rows before ``k`` (decided, and sent to the sink) may leave memory: they do, in
        one block, once more than ``2 * keep`` rows are in memory."""
        if not self.spill or k - self.base <= 0 or self.n - self.base <= 2 * self.keep:
            return
        if self._file is None:  # lives as long as the store: no with-block fits
            self._file = (
                tempfile.TemporaryFile(prefix="harstream-")  # noqa: SIM115
                if self.path is None
                else self.path.open("w+b")
            )
        m = k - self.base
        block = np.empty(m, _SPILL)
        for name in _COLUMNS:
            block[name] = getattr(self, name)[:m]
        self._file.seek(0, 2)
        self._file.write(block.tobytes())
        rest = self.n - k
        for name in _COLUMNS:
            col = getattr(self, name)
            col[:rest] = col[m : m + rest]
        self.base = k

    def _all(self, *names: str) -> list[npt.NDArray[Any]]:
        """Columns over every row, the spilled ones read back in one pass (copies)."""
        m = self.n - self.base
        here = [np.array(getattr(self, name)[:m]) for name in names]
        if self.base == 0:
            return here
        if self._file is None:
            raise AssertionError("the spilled rows were closed")
        self._file.seek(0)
        spilled = np.frombuffer(self._file.read(self.base * _SPILL.itemsize), _SPILL)
        return [np.concatenate([spilled[n], h]) for n, h in zip(names, here, strict=True)]

    def names(self) -> npt.NDArray[np.str_]:
        """(n,) status names as of now."""
        codes = _status_of(*self._all("decision", "status"))
        return np.asarray(STATUS_NAMES)[codes].astype("<U12")

    def tracks(self) -> IntArray:
        """(n,) track ids (-1: none)."""
        return self._all("track")[0]

    def observations(self) -> Observations:
        """Everything so far as Observations (copies)."""
        t, xy, src, robot, score = self._all("t_ns", "xy", "source", "robot_xy", "score")
        return Observations(t, xy, np.asarray(SOURCE_NAMES)[src], robot, score)

    def __getstate__(self) -> dict[str, Any]:
        """The rows in memory and how many are in the file (see the class)."""
        if self.base and self.path is None:
            raise AssertionError("a store spilled to a temporary file cannot be saved")
        if self._file is not None:
            self._file.flush()
        m = self.n - self.base
        state = {k: v for k, v in self.__dict__.items() if k != "_file"}
        state.update({name: getattr(self, name)[:m].copy() for name in _COLUMNS})
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._file = None
        if self.base:
            assert self.path is not None
            try:
                self._file = self.path.open("r+b")
                size = self._file.seek(0, 2)
                self._file.truncate(self.base * _SPILL.itemsize)
            except OSError as err:
                raise SourceError(f"{self.path}: cannot read the positions saved ({err})") from err
            if size < self.base * _SPILL.itemsize:
                raise SourceError(f"{self.path}: shorter than the positions saved in the state")
        self._grow(max(4096, self.n - self.base))

    def close(self) -> None:
        """Forget the spilled rows (a temporary file goes, a named one stays); no more
        spilling."""
        self.spill = False
        if self._file is not None:
            self._file.close()
            self._file = None


def _status_of(
    decision: npt.NDArray[np.int8], status: npt.NDArray[np.int8]
) -> npt.NDArray[np.int8]:
    """The decision where there is one, else pre-processing's status."""
    return np.where(decision != UNDECIDED, decision, status).astype(np.int8)


def status_codes(status: npt.NDArray[np.str_]) -> npt.NDArray[np.int8]:
    """preprocess()'s status strings as codes."""
    out = np.zeros(len(status), np.int8)
    for name in REASONS:
        out[status == name] = STATUS_CODE[name]
    out[status == KEPT] = KEPT_CODE
    return out
