"""The observation model: human positions in the map frame, as a struct of arrays.

Times are int64 nanoseconds, positions float64 metres in the map frame. A batch is a
struct of arrays so that every stage can work vectorised.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from harstream.errors import ParameterError

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


@dataclass(frozen=True)
class Observations:
    """A batch of human positions.

    Attributes:
        t_ns: (N,) int64, bag time of each observation in nanoseconds.
        xy: (N, 2) float64, position in metres, map frame.
        source: (N,) str, where it came from (``camera``, ``laser``, ``positions``, ...).
        robot_xy: (N, 2) float64, the robot's map position at ``t_ns``; NaN when unknown.
        score: (N,) float64, detector confidence in [0, 1]; NaN when unknown.
    """

    t_ns: IntArray
    xy: FloatArray
    source: npt.NDArray[np.str_]
    robot_xy: FloatArray = field(default_factory=lambda: np.empty((0, 2)))
    score: FloatArray = field(default_factory=lambda: np.empty(0))

    def __post_init__(self) -> None:
        n = len(self.t_ns)
        if self.xy.shape != (n, 2):
            raise ParameterError(f"xy must have shape ({n}, 2), got {self.xy.shape}")
        if self.source.shape != (n,):
            raise ParameterError(f"source must have shape ({n},), got {self.source.shape}")
        if self.robot_xy.shape != (n, 2):
            raise ParameterError(f"robot_xy must have shape ({n}, 2), got {self.robot_xy.shape}")
        if self.score.shape != (n,):
            raise ParameterError(f"score must have shape ({n},), got {self.score.shape}")

    @classmethod
    def create(
        cls,
        t_ns: npt.ArrayLike,
        xy: npt.ArrayLike,
        source: str | npt.ArrayLike = "positions",
        robot_xy: npt.ArrayLike | None = None,
        score: npt.ArrayLike | None = None,
    ) -> Observations:
        """Build a batch, broadcasting a single ``source`` and filling unknowns with NaN."""
        t = np.asarray(t_ns, dtype=np.int64).reshape(-1)
        n = len(t)
        pts = np.asarray(xy, dtype=np.float64).reshape(n, 2)
        src = np.asarray(source, dtype=np.str_)
        src = np.full(n, src.item(), dtype=src.dtype) if src.ndim == 0 else src.reshape(n)
        rxy = (
            np.full((n, 2), np.nan)
            if robot_xy is None
            else np.asarray(robot_xy, dtype=np.float64).reshape(n, 2)
        )
        sc = np.full(n, np.nan) if score is None else np.asarray(score, np.float64).reshape(n)
        return cls(t, pts, src, rxy, sc)

    @classmethod
    def empty(cls) -> Observations:
        """A batch with no observations."""
        return cls.create(np.empty(0, np.int64), np.empty((0, 2)))

    def __len__(self) -> int:
        return len(self.t_ns)

    def take(self, index: npt.ArrayLike) -> Observations:
        """The observations selected by an index or boolean mask, in that order."""
        idx = np.asarray(index)
        return Observations(
            self.t_ns[idx], self.xy[idx], self.source[idx], self.robot_xy[idx], self.score[idx]
        )

    @staticmethod
    def concat(batches: list[Observations]) -> Observations:
        """All batches one after another."""
        if not batches:
            return Observations.empty()
        return Observations(
            np.concatenate([b.t_ns for b in batches]),
            np.concatenate([b.xy for b in batches]),
            np.concatenate([b.source for b in batches]),
            np.concatenate([b.robot_xy for b in batches]),
            np.concatenate([b.score for b in batches]),
        )
