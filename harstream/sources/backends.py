"""One recording file as a source of raw messages: an indexed ROS1 bag, a ROS2 bag or a
``.db3`` read with rosbags (:class:`RosbagsSource`), or an unindexed / truncated ROS1 bag or a
plain ``.mcap`` read record by record (:class:`ScanSource`); :func:`open_source` picks one.
Each knows its topics, exact time span and what was lost; :mod:`harstream.sources.recording`
merges several into one stream and decodes.
"""

from __future__ import annotations

import contextlib
import functools
from collections import Counter
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, Protocol

from rosbags.typesys import get_types_from_idl

from harstream.errors import SourceError
from harstream.sources import mcap_raw, ros1
from harstream.sources.types import base_store, normalise_type, register_definition


class Source(Protocol):
    path: Path
    topics: dict[str, tuple[str, int]]
    start_ns: int
    end_ns: int
    lost: list[str]

    def raw(self, topics: set[str]) -> Iterator[tuple[int, str, bytes]]: ...

    def decoder(self, topic: str) -> Callable[[bytes], Any]: ...

    def suspend(self) -> None: ...

    def close(self) -> None: ...


class _Decoder:
    """A typestore over the recording's own definitions, and which topics it can decode.

    Made when first asked for (a fifth of a second, most of it rosbags compiling each type's
    decoder): what only lists topics and counts (``harstream info``) never pays it, and
    recordings with the same definitions (a watch's bags, a batch's) share one store and its
    compiled decoders. A definition that arrives once the store is made (a record-by-record
    read) gives this recording a store of its own."""

    def __init__(self, ros1_data: bool) -> None:
        self._ros1 = ros1_data
        self._store: Any = None
        self._shared = False
        self._defs: list[tuple[str, str, str]] = []

    @property
    def store(self) -> Any:
        if self._store is None:
            self._store = _store_of(self._ros1, tuple(self._defs))
            self._shared = True
        return self._store

    def add(self, msgtype: str, text: str, encoding: str = "msg") -> None:
        if not text.strip():
            return
        self._defs.append((msgtype, text, encoding))
        if self._store is None:
            return
        if self._shared:  # never change a store others decode with
            self._store, self._shared = _new_store(self._ros1, tuple(self._defs)), False
        else:
            _register(self._store, msgtype, text, encoding)


@functools.lru_cache(maxsize=8)
def _store_of(ros1: bool, defs: tuple[tuple[str, str, str], ...]) -> Any:
    """One store per set of definitions in a process (see :class:`_Decoder`)."""
    return _new_store(ros1, defs)


def _new_store(ros1: bool, defs: tuple[tuple[str, str, str], ...]) -> Any:
    store = base_store(ros1)
    for msgtype, text, encoding in defs:
        _register(store, msgtype, text, encoding)
    return store


def _register(store: Any, msgtype: str, text: str, encoding: str) -> None:
    if encoding.endswith("idl"):
        with contextlib.suppress(Exception):
            store.register(get_types_from_idl(text))
    else:
        register_definition(store, msgtype, text)


class RosbagsSource:
    """An indexed ROS1 bag, a ROS2 bag directory or a .db3 file, read with rosbags."""

    def __init__(self, path: Path, reader: Any, is_ros1: bool) -> None:
        self.path, self.is_ros1 = path, is_ros1
        self.reader: Any = reader
        self.lost: list[str] = []
        self.dec = _Decoder(is_ros1)
        self.topics: dict[str, tuple[str, int]] = {}
        self.types: dict[str, str] = {}
        self.conns: dict[str, list[Any]] = {}
        for c in reader.connections:
            msgtype = normalise_type(c.msgtype)
            fmt = getattr(getattr(c.msgdef, "format", None), "name", "")
            self.dec.add(
                msgtype, getattr(c.msgdef, "data", "") or "", "idl" if fmt == "IDL" else "msg"
            )
            old = self.topics.get(c.topic, (msgtype, 0))
            self.topics[c.topic] = (msgtype, old[1] + int(c.msgcount))
            self.types[c.topic] = msgtype
            self.conns.setdefault(c.topic, []).append(c)
        self.start_ns, self.end_ns = _exact_span(path, reader, is_ros1)

    def raw(self, topics: set[str]) -> Iterator[tuple[int, str, bytes]]:
        """(t, topic, raw) in time order. Messages with a time int64 ns cannot hold (or
        before 1970) are skipped and counted. A chunk that fails to decompress or parse
        mid-read does not end it: the rest of the file is read record by record (damaged
        chunks skipped), from the time reached on."""
        if not any(self.conns.get(t) for t in topics):
            return
        if self.reader is None:
            self._reopen()
        conns = [c for t in topics for c in self.conns.get(t, [])]
        last, at_last, absurd = -1, Counter[str](), 0
        try:
            for c, t, data in self.reader.messages(connections=conns):
                if not 0 <= t <= mcap_raw.MAX_NS:
                    absurd += 1
                    continue
                if t != last:
                    last, at_last = t, Counter()
                at_last[c.topic] += 1
                yield t, c.topic, data
        except Exception as err:
            rescue = self._rescue()
            if rescue is None:
                raise SourceError(f"{self.path}: {err}") from err
            self.lost.append(
                f"a damaged chunk or index ({str(err)[:120]}); read on record by record from "
                f"{last / 1e9:.3f} s"
            )
            for t, topic, data in rescue.raw(topics):
                if t < last or (t == last and at_last[topic] > 0):
                    at_last[topic] -= t == last
                    continue
                yield t, topic, data
            self.lost.extend(rescue.lost)
        if absurd:
            self.lost.append(f"{absurd:,} messages with a time before 1970 or after 2262, skipped")

    def suspend(self) -> None:
        """Close the file and forget its index (a ROS1 bag's takes ~100 bytes a message);
        :meth:`raw` opens it again. Several files read one after the other then hold one
        index at a time, not all of them."""
        if self.reader is not None:
            self.reader.close()
            self.reader = None

    def _reopen(self) -> None:
        if self.is_ros1:
            from rosbags.rosbag1 import Reader as Reader1

            reader: Any = Reader1(self.path)
        else:
            from rosbags.rosbag2 import Reader as Reader2

            reader = Reader2(self.path)
        try:
            reader.open()
        except Exception as err:
            raise SourceError(f"{self.path}: cannot open it again ({err})") from err
        self.reader, self.conns = reader, {}
        for c in reader.connections:
            self.conns.setdefault(c.topic, []).append(c)

    def _rescue(self) -> ScanSource | None:
        """The file read record by record: a ROS1 bag, or a ROS2 bag's only MCAP file."""
        if self.is_ros1:
            return ScanSource(self.path, "ros1")
        mcaps = sorted(self.path.glob("*.mcap")) if self.path.is_dir() else []
        if self.path.suffix == ".mcap" and self.path.is_file():
            mcaps = [self.path]
        return ScanSource(mcaps[0], "mcap") if len(mcaps) == 1 else None

    def decoder(self, topic: str) -> Callable[[bytes], Any]:
        return _bind(self.dec.store, self.types[topic], self.is_ros1)

    def close(self) -> None:
        self.suspend()


class ScanSource:
    """An unindexed/truncated ROS1 bag or a plain MCAP file, read record by record."""

    def __init__(self, path: Path, kind: str) -> None:
        self.path, self.kind = path, kind
        self.lost: list[str] = []
        self.encodings: dict[str, str] = {}
        self.types: dict[str, str] = {}
        self.dec = _Decoder(kind == "ros1")
        self.topics: dict[str, tuple[str, int]] = {}
        summary = mcap_raw.read_summary(path) if kind == "mcap" else None
        if summary is not None:
            channels, counts, self.start_ns, self.end_ns = summary
            for cid, ch in channels.items():
                self._channel(ch)
                msgtype, n = self.topics.get(ch.topic, (self.types[ch.topic], 0))
                self.topics[ch.topic] = (msgtype, n + counts.get(cid, 0))
            return
        counts_by_topic: dict[str, int] = {}
        times: list[int] = []
        for t_ns, topic, _ in self._scan(None):
            counts_by_topic[topic] = counts_by_topic.get(topic, 0) + 1
            times.append(t_ns)
        for topic, msgtype in self.types.items():
            self.topics[topic] = (msgtype, counts_by_topic.get(topic, 0))
        self.start_ns, self.end_ns = (min(times), max(times)) if times else (0, 0)

    def _channel(self, ch: mcap_raw.McapChannel) -> None:
        if not self.types:  # the first channel decides between the ROS1 and ROS2 base store
            self.dec = _Decoder(ch.message_encoding == "ros1")
        msgtype = normalise_type(ch.schema_name)
        self.types[ch.topic] = msgtype
        self.encodings[ch.topic] = ch.message_encoding
        self.dec.add(msgtype, ch.schema, ch.schema_encoding)

    def _scan(self, topics: set[str] | None) -> Iterator[tuple[int, str, bytes]]:
        """(t, topic, raw) of every complete message, registering topics as they appear."""
        scan: ros1.Ros1Scan | mcap_raw.McapScan = (
            ros1.Ros1Scan(self.path) if self.kind == "ros1" else mcap_raw.McapScan(self.path)
        )
        unknown = 0
        for part in (scan.read_new, scan.finish):
            for cid, t, data in part():
                ch = _channel_of(scan, cid)
                if ch is None:  # a damaged id, or a message before its channel record
                    unknown += 1
                    continue
                if ch.topic not in self.types:
                    self._channel(ch)
                if topics is None or ch.topic in topics:
                    yield t, ch.topic, data
        self.lost = list(scan.lost)
        if unknown:
            self.lost.append(f"{unknown:,} messages of a channel the file never defined, skipped")

    def raw(self, topics: set[str]) -> Iterator[tuple[int, str, bytes]]:
        yield from self._scan(topics)

    def decoder(self, topic: str) -> Callable[[bytes], Any]:
        return _bind(self.dec.store, self.types[topic], self.encodings.get(topic) == "ros1")

    def suspend(self) -> None:
        """Nothing to forget: a scan holds no index."""

    def close(self) -> None:
        pass


def _channel_of(scan: ros1.Ros1Scan | mcap_raw.McapScan, cid: int) -> mcap_raw.McapChannel | None:
    """A scan's channel (None: an id it has no record of); a ROS1 connection reads as a
    ros1-encoded channel."""
    if isinstance(scan, mcap_raw.McapScan):
        return scan.channels.get(cid)
    c = scan.connections.get(cid)
    if c is None:
        return None
    return mcap_raw.McapChannel(cid, c.topic, "ros1", c.msgtype, "ros1msg", c.msgdef)


def _bind(store: Any, msgtype: str, ros1_encoded: bool) -> Callable[[bytes], Any]:
    """The deserialiser of one message type."""
    fn = store.deserialize_ros1 if ros1_encoded else store.deserialize_cdr
    return functools.partial(fn, typename=msgtype)


def _exact_span(path: Path, reader: Any, is_ros1: bool) -> tuple[int, int]:
    """(first, last) message time in ns. rosbags reports an end "after the latest message",
    which writers fill in differently; the index (ROS1) or the storage files (ROS2) are exact."""
    if not reader.message_count:
        return 0, 0
    if is_ros1:
        times = [idx[k].time for idx in reader.indexes.values() if idx for k in (0, -1)]
        return min(times), max(times)
    spans = []
    files = [path] if path.is_file() else sorted(path.glob("*.db3")) + sorted(path.glob("*.mcap"))
    for f in files:
        if f.suffix == ".db3":
            import sqlite3

            with sqlite3.connect(f"file:{f}?mode=ro", uri=True) as db:
                lo, hi = db.execute(
                    "select min(timestamp), max(timestamp) from messages where timestamp >= 0"
                ).fetchone()
            if lo is not None:
                spans.append((int(lo), int(hi)))
        else:
            summary = mcap_raw.read_summary(f)
            if summary is not None and summary[1]:
                spans.append((summary[2], summary[3]))
    if not spans:
        spans.append((int(reader.start_time), int(reader.end_time)))
    lo, hi = min(a for a, _ in spans), max(b for _, b in spans)
    return (lo, hi) if 0 <= lo <= hi <= mcap_raw.MAX_NS else (0, 0)


def _kind(path: Path) -> str:
    if path.is_dir():
        if (path / "metadata.yaml").exists():
            return "rosbag2"
        raise SourceError(f"{path}: a directory without metadata.yaml is not a ROS2 bag")
    try:
        with path.open("rb") as fh:
            head = fh.read(16)
    except FileNotFoundError as err:
        raise SourceError(f"{path}: no such file") from err
    except OSError as err:
        raise SourceError(f"{path}: cannot read ({err.strerror or err})") from err
    if head.startswith(ros1.MAGIC[:12]):
        return "ros1"
    if head.startswith(mcap_raw.MAGIC):
        return "mcap"
    if head.startswith(b"SQLite format 3"):
        return "db3"
    raise SourceError(f"{path}: not a recording (expected a ROS1 bag, a ROS2 bag, .mcap or .db3)")


def open_source(path: Path) -> Source:
    kind = _kind(path)
    if kind == "mcap":
        return ScanSource(path, "mcap")
    if kind == "ros1":
        from rosbags.rosbag1 import Reader as Reader1

        reader = Reader1(path)
        try:
            reader.open()
        except Exception:
            return ScanSource(path, "ros1")
        return RosbagsSource(path, reader, True)
    from rosbags.rosbag2 import Reader as Reader2

    try:
        reader2 = Reader2(path)
        reader2.open()
    except Exception as err:
        mcaps = sorted(path.glob("*.mcap")) if path.is_dir() else []
        if len(mcaps) == 1:  # a ROS2 mcap bag still being written or cut short
            return ScanSource(mcaps[0], "mcap")
        raise SourceError(f"{path}: cannot open ROS2 bag ({err})") from err
    return RosbagsSource(path, reader2, False)
