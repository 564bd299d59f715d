"""Recordings: ROS1 bags, ROS2 bags (sqlite3, mcap), plain MCAP (ros1 or cdr), several at once.

:class:`Recording` opens any mix of them and yields one stream of :class:`Message` in bag-time
order (heap-merged across files), decoding only the topics asked for. Indexed bags are read with
rosbags; unindexed or truncated ROS1 bags and every plain ``.mcap`` go through harstream's own
record-level readers (:mod:`harstream.sources.ros1`, :mod:`harstream.sources.mcap_raw`), which
recover every complete message and say what was lost. Decoding is rosbags' everywhere.
"""

from __future__ import annotations

import heapq
import warnings
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any, NamedTuple

from harstream.errors import SourceError
from harstream.sources.backends import ScanSource, Source, open_source
from harstream.sources.types import knows, normalise_type

ROLES = (
    "camera",
    "depth",
    "camera_info",
    "scan",
    "tf",
    "tf_static",
    "odom",
    "pose",
    "map",
    "positions",
    "other",
)
_ROLE_OF_TYPE = {
    "sensor_msgs/msg/Image": "camera",
    "sensor_msgs/msg/CompressedImage": "camera",
    "sensor_msgs/msg/CameraInfo": "camera_info",
    "sensor_msgs/msg/LaserScan": "scan",
    "tf2_msgs/msg/TFMessage": "tf",
    "tf/msg/tfMessage": "tf",
    "nav_msgs/msg/Odometry": "odom",
    "geometry_msgs/msg/PoseWithCovarianceStamped": "pose",
    "geometry_msgs/msg/PoseStamped": "pose",
    "nav_msgs/msg/OccupancyGrid": "map",
    "people_msgs/msg/PositionMeasurementArray": "positions",
    "geometry_msgs/msg/PoseArray": "positions",
}


def role_of(topic: str, msgtype: str) -> str:
    """The pipeline role of a topic, from its type (and its name where the type is shared)."""
    role = _ROLE_OF_TYPE.get(normalise_type(msgtype), "other")
    name = topic.lower()
    if role == "camera" and "depth" in name:
        return "depth"
    if role == "tf" and name.rstrip("/").endswith("tf_static"):
        return "tf_static"
    return role


@dataclass(frozen=True)
class TopicInfo:
    """One topic of a recording: name, type (``pkg/msg/Type``), exact message count, role."""

    topic: str
    msgtype: str
    count: int
    role: str


class Message(NamedTuple):
    """A decoded message: topic, bag time (receive/log time, int ns), type, rosbags object."""

    topic: str
    t_ns: int
    msgtype: str
    msg: Any


def _merge(
    streams: list[tuple[int, Iterator[tuple[int, str, bytes]]]],
    starts: list[int],
    sources: list[Source],
) -> Iterator[tuple[int, int, str, bytes]]:
    """(t, source index, topic, raw) of every stream in time order, ties broken by file. A
    stream is first read when the merge reaches its file's first message time, and its file
    suspended (its index forgotten) once it has ended: files recorded one after the other
    hold one index in memory at a time."""
    waiting = sorted(zip(starts, (k for k, _ in streams), (it for _, it in streams), strict=True))
    heap: list[tuple[int, int, str, bytes, Iterator[tuple[int, str, bytes]]]] = []
    w = 0

    def pull(k: int, it: Iterator[tuple[int, str, bytes]]) -> None:
        item = next(it, None)
        if item is None:
            sources[k].suspend()
        else:
            heapq.heappush(heap, (item[0], k, item[1], item[2], it))

    while heap or w < len(waiting):
        while w < len(waiting) and (not heap or waiting[w][0] <= heap[0][0]):
            _, k, it = waiting[w]
            w += 1
            pull(k, it)
        if not heap:
            continue
        t, k, topic, raw, it = heapq.heappop(heap)
        yield t, k, topic, raw
        pull(k, it)


class Recording:
    """One or more recordings read as a single stream in bag-time order.

    >>> # with Recording([Path("a.bag"), Path("b.mcap")]) as rec:
    >>> #     for m in rec.messages({"/scan"}): ...
    """

    def __init__(self, paths: Iterable[str | Path]) -> None:
        self.paths = [Path(p) for p in paths]
        if not self.paths:
            raise SourceError("no recording given")
        seen: dict[Path, Path] = {}
        for p in self.paths:  # the same file twice would count every message twice
            key = p.resolve()
            if key in seen:
                raise SourceError(f"{p}: given twice (as {seen[key]} too)")
            seen[key] = p
        self._sources: list[Source] = []
        self._warned: set[str] = set()

    def __enter__(self) -> Recording:
        try:
            for p in self.paths:
                self._sources.append(open_source(p))
                if len(self.paths) > 1:  # files are opened again when the merge reaches them
                    self._sources[-1].suspend()
        except BaseException:
            self.close()
            raise
        self._warn_overlaps()
        return self

    def _warn_overlaps(self) -> None:
        """One warning naming recordings whose time spans overlap (people seen in both would
        count twice; two robots recorded at once are fine)."""
        spans = sorted(
            (s.start_ns, s.end_ns, p)
            for s, p in zip(self._sources, self.paths, strict=True)
            if s.topics
        )
        pairs = [
            f"{a.name} and {b.name}"
            for k, (_, end_a, a) in enumerate(spans)
            for start_b, _, b in spans[k + 1 :]
            if start_b < end_a
        ]
        if pairs:
            import warnings

            warnings.warn(
                f"recordings overlap in time: {', '.join(pairs)} (a person both saw counts twice)",
                stacklevel=3,
            )

    def __exit__(
        self, et: type[BaseException] | None, e: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    def close(self) -> None:
        """Close every file (topics, times and what was lost stay readable)."""
        for s in self._sources:
            s.close()

    @property
    def topics(self) -> list[TopicInfo]:
        """Every topic of every file (counts added up), sorted by name."""
        merged: dict[str, tuple[str, int]] = {}
        for s in self._sources:
            for topic, (msgtype, count) in s.topics.items():
                old = merged.get(topic, (msgtype, 0))
                merged[topic] = (old[0], old[1] + count)
        return [TopicInfo(t, m, c, role_of(t, m)) for t, (m, c) in sorted(merged.items())]

    @property
    def start_ns(self) -> int:
        """Earliest message time (ns)."""
        return min((s.start_ns for s in self._sources if s.topics), default=0)

    @property
    def end_ns(self) -> int:
        """Latest message time (ns)."""
        return max((s.end_ns for s in self._sources if s.topics), default=0)

    @property
    def recovered(self) -> bool:
        """Whether any file was read by recovery (unindexed, truncated or still written)."""
        return any(isinstance(s, ScanSource) and s.kind == "ros1" for s in self._sources) or any(
            s.lost for s in self._sources
        )

    @property
    def lost(self) -> list[str]:
        """What recovery could not read, one line per problem (``path: what``)."""
        return [f"{s.path}: {x}" for s in self._sources for x in s.lost]

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[Message]:
        """Decoded messages of the given topics (default: all), in bag-time order.

        Topics whose type cannot be decoded are skipped with one warning each; a message that
        does not decode is skipped and counted in a warning at the end.
        """
        known = {t.topic for t in self.topics}
        wanted = set(known if topics is None else topics)
        missing = wanted - known
        if missing:
            raise SourceError(
                f"unknown topic(s): {', '.join(sorted(missing))} "
                f"(the recording has: {', '.join(sorted(known)) or 'none'})"
            )
        streams = []
        decoders: dict[tuple[int, str], tuple[Callable[[bytes], Any], str]] = {}
        for k, s in enumerate(self._sources):
            mine = {name for name in wanted if name in s.topics and self._decodable(s, name)}
            if mine:
                streams.append((k, s.raw(mine)))
                for name in mine:
                    decoders[k, name] = (s.decoder(name), s.topics[name][0])
        failed: dict[str, int] = {}
        # Two loops on purpose: one shared loop (a lookup table over both cases) measured ~3 %
        # slower on the hot path, against a goal of 0.9 of plain rosbags' rate.
        if len(streams) == 1:  # the common case: no merge, no tagging
            single = {topic: d for (_, topic), d in decoders.items()}
            for t, topic, raw in streams[0][1]:
                decode, msgtype = single[topic]
                try:
                    msg = decode(raw)
                except Exception:  # rosbags raises KeyError, SerdeError, ...
                    failed[topic] = failed.get(topic, 0) + 1
                    continue
                yield Message(topic, t, msgtype, msg)
        else:
            starts = [self._sources[k].start_ns for k, _ in streams]
            for t, k, topic, raw in _merge(streams, starts, self._sources):
                decode, msgtype = decoders[k, topic]
                try:
                    msg = decode(raw)
                except Exception:  # rosbags raises KeyError, SerdeError, ...
                    failed[topic] = failed.get(topic, 0) + 1
                    continue
                yield Message(topic, t, msgtype, msg)
        for topic, n in failed.items():
            warnings.warn(f"{topic}: {n} message(s) did not decode and were skipped", stacklevel=2)
        for line in self.lost:
            if line not in self._warned:
                self._warned.add(line)
                warnings.warn(f"recovered what was readable; lost: {line}", stacklevel=2)

    def _decodable(self, src: Source, topic: str) -> bool:
        msgtype = src.topics[topic][0]
        dec = getattr(src, "dec", None)
        if dec is not None and knows(dec.store, msgtype):
            return True
        key = f"{topic}:{msgtype}"
        if key not in self._warned:
            self._warned.add(key)
            warnings.warn(f"{topic}: unknown message type {msgtype}; topic skipped", stacklevel=3)
        return False
