"""What flows into and out of the engine: where messages come from, where the evidence goes,
and what one re-clustering and one whole run hand back (no algorithm here)."""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from harstream.clustering.hars import Har, HarEvent
from harstream.engine.regions import RegionsResult
from harstream.geometry.occupancy import OccupancyMap
from harstream.geometry.raster import Heatmap
from harstream.observation import FloatArray, IntArray
from harstream.presence.result import PresenceResult
from harstream.sources.recording import Message, TopicInfo


class MessageSource(Protocol):
    """Where messages come from: :class:`Recording` (finished files) or
    :class:`harstream.sources.follow.Follower` (files being written; its times grow)."""

    @property
    def topics(self) -> list[TopicInfo]: ...

    @property
    def start_ns(self) -> int | None: ...

    @property
    def end_ns(self) -> int: ...

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[Message]: ...


class Sink(Protocol):
    """Where a run's evidence goes (the Rerun recording implements it)."""

    def map(self, t_ns: int, occupancy: OccupancyMap) -> None: ...

    def image(self, t_ns: int, jpeg: bytes) -> None: ...

    def boxes(self, t_ns: int, boxes: FloatArray) -> None: ...

    def scans(self, t_ns: IntArray, points: list[FloatArray]) -> None: ...

    def robot(self, t_ns: IntArray, poses: FloatArray) -> None: ...

    def positions(self, t_ns: IntArray, xy: FloatArray, status: npt.NDArray[np.int8]) -> None: ...

    def regions(self, t_ns: int, clustering: Clustering) -> None: ...

    def close(self) -> None: ...


@dataclass(frozen=True)
class Clustering:
    """One re-clustering: the HARs, what changed, and the counts and heatmaps behind them."""

    t_ns: int
    hars: list[Har]
    events: list[HarEvent]
    n_positions: int
    n_valid: int
    n_kept: int
    heatmaps: dict[str, Heatmap]
    positions_per_s: float
    method: str = "presence"
    forecasts: dict[int, Any] = field(default_factory=dict)  # HAR id -> PlaceForecast


@dataclass
class RunStats:
    """Counters of a run (messages per role, frames and scans processed, wall time)."""

    messages: dict[str, int] = field(default_factory=dict)
    frames: int = 0
    scans: int = 0
    detections: dict[str, int] = field(default_factory=dict)
    reclusterings: int = 0
    seconds: float = 0.0
    interrupted: bool = False
    world_frame: str = ""
    leg_model: str = ""
    reach_m: dict[str, float] = field(default_factory=dict)  # per sensor: metres it observed to


@dataclass(frozen=True)
class RunResult:
    """The final state: every position with its status (a RegionsResult for the thesis method,
    a PresenceResult for presence), the run's counters, every HAR event and the time span."""

    regions: RegionsResult | PresenceResult
    events: list[HarEvent]
    stats: RunStats
    start_ns: int
    end_ns: int
    topics: dict[str, list[str]]
