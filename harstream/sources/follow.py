"""Recordings as they are written: files given or appearing in watched folders, read one after
the other (in name order, which recorders make their start time), each followed as it grows.

A ROS1 bag or an ``.mcap`` file is read record by record (:mod:`ros1`, :mod:`mcap_raw`): every
complete chunk as soon as it is on disk, so a file still being written is read up to where it
has got. A file is done when it is complete (a ROS1 bag's index written, an MCAP file's end
record reached) or, once a later file exists, when it has stopped growing (a recorder that
died); its cut-off last chunk is then recovered. A ROS2 bag folder is read once its
``metadata.yaml`` exists (ros2 bag writes it at the end); a lone ``.db3`` once it stops
changing. The stream ends when ``stop()`` says so or after ``idle_exit_s`` without new data.
"""

from __future__ import annotations

import itertools
import struct
import time
import warnings
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any

from harstream.errors import SourceError
from harstream.sources import mcap_raw, ros1
from harstream.sources.backends import _bind, _channel_of, _Decoder, open_source
from harstream.sources.recording import Message, TopicInfo, role_of
from harstream.sources.types import knows, normalise_type

SUFFIXES = (".bag", ".mcap", ".db3")


def discover(paths: Iterable[Path]) -> list[Path]:
    """The recordings among ``paths`` now: files as given, and in folders (not recursively)
    their bags, ``.mcap`` / ``.db3`` files and ROS2 bag folders, in name order."""
    found: list[Path] = []
    for p in paths:
        if p.is_dir() and not (p / "metadata.yaml").exists():
            inside = [
                c
                for c in sorted(p.iterdir())
                if (c.is_file() and c.suffix in SUFFIXES and not c.name.startswith("."))
                or (c.is_dir() and (c / "metadata.yaml").exists())
            ]
            found += inside
        elif p.exists():
            found.append(p)
    return list(dict.fromkeys(found))


def ros1_index_pos(path: Path) -> int:
    """The bag header's ``index_pos`` (0: the bag is still being written, or is not one)."""
    try:
        with path.open("rb") as fh:
            fh.seek(len(ros1.MAGIC))
            raw = fh.read(4096)
    except OSError:
        return 0
    if len(raw) < 4:
        return 0
    (n,) = struct.unpack("<I", raw[:4])
    head, k = raw[4 : 4 + n], 0
    while k + 4 <= len(head):
        (m,) = struct.unpack("<I", head[k : k + 4])
        name, _, value = head[k + 4 : k + 4 + m].partition(b"=")
        if name == b"index_pos" and len(value) == 8:
            return int(struct.unpack("<Q", value)[0])
        k += 4 + m
    return 0


BATCH = 20_000  # messages a poll gives out at most: a bag read after it was written is not
# held whole in memory (a one-hour patrol bag was ~100 MB of small objects at once)


class _TooShort(OSError):
    """A file too short yet to tell what it is."""


class Followed:
    """One file being followed: what it has given so far and whether it is done."""

    def __init__(self, path: Path, refused: bool = False) -> None:
        self.path = path
        self.types: dict[str, str] = {}
        self.counts: dict[str, int] = {}
        self.lost: list[str] = []
        self.done = refused  # refused: listed among the inputs, never read
        self.cut_short = False  # ended with the stream, not complete: may grow on
        self.taken = 0  # messages read into the follower's queue (in the file's order)
        self.given = 0  # messages of them given out
        self.skip = 0  # messages to pass over first: given out before a resume
        self.size = -1
        self._read_at_release = 0  # the scan's offset when release() let it go
        self._reading: Iterator[tuple[int, int, bytes]] | None = None  # a read_new under way
        self._whole: Any = None  # a rosbags-read file (ROS2 folder, .db3): read at once
        self._encodings: dict[str, str] = {}
        if refused or path.is_dir() or path.suffix == ".db3":
            self.kind = "whole"
            self.dec: _Decoder | None = _Decoder(False)
            self.scan: ros1.Ros1Scan | mcap_raw.McapScan | None = None
        else:
            with path.open("rb") as fh:
                head = fh.read(16)
            if len(head) < len(ros1.MAGIC):
                raise _TooShort(path)
            if not head.startswith((ros1.MAGIC[:12], mcap_raw.MAGIC)):
                raise SourceError(f"{path}: not a ROS1 bag or MCAP file")
            self.kind = "ros1" if head.startswith(ros1.MAGIC[:12]) else "mcap"
            self.dec = _Decoder(self.kind == "ros1")
            self.scan = ros1.Ros1Scan(path) if self.kind == "ros1" else mcap_raw.McapScan(path)

    def _size(self) -> int:
        try:
            if self.path.is_dir():
                return sum(f.stat().st_size for f in self.path.iterdir() if f.is_file())
            return self.path.stat().st_size
        except OSError:
            return -1

    def poll(self, later_exists: bool) -> list[tuple[int, str, bytes]]:
        """New complete messages (t, topic, raw); sets ``done`` when the file is finished."""
        size = self._size()
        grew, self.size = size != self.size, size
        if self.kind == "whole":
            ready = (self.path / "metadata.yaml").exists() if self.path.is_dir() else not grew
            return self._read_whole() if ready else []
        assert self.scan is not None
        if self._reading is None:
            self._reading = self.scan.read_new()
        items = list(itertools.islice(self._reading, BATCH))
        out = self._take(iter(items))
        if len(items) == BATCH:
            return out  # more is there: a finished file is given out a batch at a time
        self._reading = None  # read to where the file ends now
        if isinstance(self.scan, mcap_raw.McapScan):
            complete = self.scan.ended
        else:
            index = ros1_index_pos(self.path)
            complete = 0 < index < size and self.scan.offset >= size  # the index follows
        if complete or (later_exists and not grew and not out):
            out += self._take(self.scan.finish())
            self.lost = list(self.scan.lost)
            self.done = True
        return out

    def finish(self) -> list[tuple[int, str, bytes]]:
        """What is left when the stream ends (a cut-off last chunk, recovered)."""
        if self.done or self.scan is None:
            return []
        self.done = self.cut_short = True
        out = self._take(self._reading) if self._reading is not None else []
        self._reading = None
        out += self._take(self.scan.finish())
        self.lost = list(self.scan.lost)
        return out

    def _take(self, items: Iterator[tuple[int, int, bytes]]) -> list[tuple[int, str, bytes]]:
        assert self.scan is not None
        out = []
        for cid, t, data in items:
            ch = _channel_of(self.scan, cid)
            if ch is None:
                continue
            if ch.topic not in self.types and self.dec is not None:
                msgtype = normalise_type(ch.schema_name)
                self.types[ch.topic] = msgtype
                self._encodings[ch.topic] = ch.message_encoding
                self.dec.add(msgtype, ch.schema, ch.schema_encoding)
            self.counts[ch.topic] = self.counts.get(ch.topic, 0) + 1
            self.taken += 1
            if self.skip:
                self.skip -= 1
                continue
            out.append((t, ch.topic, data))
        return out

    def _read_whole(self) -> list[tuple[int, str, bytes]]:
        src = open_source(self.path)
        try:
            for topic, (msgtype, n) in src.topics.items():
                self.types[topic] = msgtype
                self.counts[topic] = n
            self._whole = src
            out = list(src.raw(set(src.topics)))
            self.lost = list(src.lost)
        finally:
            src.close()
        self.done = True
        skip, self.skip = self.skip, 0
        self.taken = len(out)
        return out[skip:]

    def state(self) -> dict[str, Any]:
        """What a saved state keeps of the file: where it stands, and its topics when done."""
        # done: read to its end, and none of it waits in the queue
        done = self.done and not self.cut_short and self.given == self.taken
        out: dict[str, Any] = {"path": str(self.path), "given": self.given, "done": done}
        if done:
            out.update(kind=self.kind, types=self.types, counts=self.counts)
            out.update(lost=self.lost, bytes_read=self.bytes_read, encodings=self._encodings)
        return out

    @classmethod
    def resumed(cls, state: dict[str, Any]) -> Followed:
        """A file as a saved state left it: done (not read again), or to be read on past
        the messages it had given out."""
        path = Path(state["path"])
        if not state["done"]:
            f = cls(path)
            f.given = f.skip = int(state["given"])  # taken again as they are passed over
            return f
        f = cls(path, refused=True)
        f.kind, f.types, f.counts = state["kind"], dict(state["types"]), dict(state["counts"])
        f.lost, f._encodings = list(state["lost"]), dict(state["encodings"])
        f.given = f.taken = int(state["given"])
        f.release()
        f._read_at_release = int(state["bytes_read"])
        return f

    def release(self) -> None:
        """Forget the scan and the typestore of a file done and given out (a few MB each:
        a watch of weeks takes up thousands of files); its topics and counts stay."""
        self._read_at_release = self.bytes_read
        self.scan, self._whole, self.dec, self._reading = None, None, None, None

    @property
    def bytes_read(self) -> int:
        """How far the file was read (a file read whole: its size)."""
        if self.scan is not None:
            return self.scan.offset
        return max(self.size, 0) if self.kind == "whole" else self._read_at_release

    def decoder(self, topic: str) -> Callable[[bytes], Any] | None:
        """The deserialiser of a topic, or None when its type is unknown."""
        if self._whole is not None:
            return self._whole.decoder(topic)  # type: ignore[no-any-return]
        msgtype = self.types[topic]
        if self.dec is None or not knows(self.dec.store, msgtype):
            return None
        return _bind(self.dec.store, msgtype, self._encodings.get(topic) == "ros1")


class Follower:
    """A stream of messages from recordings that may still be growing (see the module).

    Args:
        paths: files or folders to watch.
        poll_s: seconds between looks at the files when there is nothing new.
        idle_exit_s: end after this many seconds without a new message (None: never).
        stop: called between polls; True ends the stream (SIGINT / SIGTERM).
    """

    def __init__(
        self,
        paths: Iterable[str | Path],
        poll_s: float = 0.5,
        idle_exit_s: float | None = None,
        stop: Callable[[], bool] = lambda: False,
    ) -> None:
        self.paths = [Path(p) for p in paths]
        self.poll_s, self.idle_exit_s, self.stop = poll_s, idle_exit_s, stop
        self.files: list[Followed] = []  # every file taken up, in order
        self._queue: list[tuple[int, str, bytes]] = []  # read, not yet yielded
        self._last_new = time.monotonic()
        self.start_ns: int | None = None
        self.end_ns = 0
        self._warned: set[str] = set()

    @property
    def topics(self) -> list[TopicInfo]:
        """Every topic of the files read so far (counts so far)."""
        merged: dict[str, tuple[str, int]] = {}
        for f in self.files:
            for topic, msgtype in f.types.items():
                old = merged.get(topic, (msgtype, 0))
                merged[topic] = (old[0], old[1] + f.counts.get(topic, 0))
        return [TopicInfo(t, m, c, role_of(t, m)) for t, (m, c) in sorted(merged.items())]

    def _current(self) -> Followed | None:
        """The file being read: the first one not done (a new one taken up when it appears)."""
        for f in self.files:
            if not f.done:
                return f
        taken = {f.path.resolve() for f in self.files}
        for p in discover(self.paths):
            if p.resolve() not in taken:
                try:
                    f = Followed(p)
                except _TooShort:
                    return None  # just created: its kind is known once its first bytes are
                except OSError:
                    continue  # vanished or unreadable for now: looked at again later
                except SourceError as err:
                    self.files.append(Followed(p, refused=True))
                    warnings.warn(f"{err}; skipped", stacklevel=3)
                    continue
                self.files.append(f)
                return f
        return None

    def _fill(self) -> bool:
        """Read what is new into the queue; False when the stream has ended."""
        while True:
            if self.stop():
                return False
            f = self._current()
            if f is not None:
                later = len(discover(self.paths)) > len(self.files)
                try:
                    got = f.poll(later)
                except SourceError as err:  # not a recording, or gone: the watch goes on
                    f.done = True
                    warnings.warn(f"{err}; skipped", stacklevel=2)
                    continue
                self._lost(f)
                if got:
                    self._add(got)
                    return True
                if f.done:
                    continue
            if (
                self.idle_exit_s is not None
                and time.monotonic() - self._last_new > self.idle_exit_s
            ):
                if f is not None:
                    self._add(f.finish())
                    self._lost(f)
                return bool(self._queue)
            time.sleep(self.poll_s)

    def _add(self, items: list[tuple[int, str, bytes]]) -> None:
        if not items:
            return
        self._last_new = time.monotonic()
        self._queue += items
        if self.start_ns is None:
            self.start_ns = min(t for t, _, _ in items)
        self.end_ns = max(self.end_ns, max(t for t, _, _ in items))

    def _lost(self, f: Followed) -> None:
        for line in f.lost:
            key = f"{f.path}: {line}"
            if key not in self._warned:
                self._warned.add(key)
                warnings.warn(f"recovered what was readable; lost: {key}", stacklevel=3)

    def inputs(self) -> list[dict[str, Any]]:
        """Each file taken up: its path, the bytes read so far and whether it is done."""
        return [
            {
                "path": str(f.path),
                "bytes_read": f.bytes_read,
                "done": f.done,
            }
            for f in self.files
        ]

    def state(self) -> dict[str, Any]:
        """Where the stream stands: each file's messages given out (for :meth:`resume`)."""
        files = [f.state() for f in self.files]
        return {"files": files, "start_ns": self.start_ns, "end_ns": self.end_ns}

    def resume(self, state: dict[str, Any]) -> None:
        """Go on from a saved :meth:`state`: files done are not read again, the one being
        read is read on past what it had given out."""
        try:
            self.files = [Followed.resumed(f) for f in state["files"]]
        except OSError as err:
            raise SourceError(f"cannot go on reading where the watch was: {err}") from err
        self.start_ns, self.end_ns = state["start_ns"], int(state["end_ns"])

    def prime(self) -> bool:
        """Wait for the first messages (their topics plan the run); False: none came."""
        return bool(self._queue) or self._fill()

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[Message]:
        """Decoded messages of the given topics (default: all) as they arrive, file by file."""
        wanted = None if topics is None else set(topics)
        decoders: dict[str, tuple[Callable[[bytes], Any], str] | None] = {}  # the file's
        k_of = -1  # which file the decoders are of
        while self._queue or self._fill():
            batch, self._queue = self._queue, []
            k, f = len(self.files) - 1, self.files[-1]  # a batch comes from one file
            if k != k_of:  # a new file: the earlier ones are done and given out
                decoders, k_of = {}, k
                for earlier in self.files[:k]:
                    earlier.release()
            for t, topic, raw in batch:
                if self.stop():
                    return
                f.given += 1
                if wanted is not None and topic not in wanted:
                    continue
                if topic not in decoders:
                    d = f.decoder(topic)
                    decoders[topic] = None if d is None else (d, f.types[topic])
                    if d is None:
                        warnings.warn(
                            f"{topic}: unknown message type {f.types[topic]}; topic skipped",
                            stacklevel=2,
                        )
                entry = decoders[topic]
                if entry is None:
                    continue
                try:
                    msg = entry[0](raw)
                except Exception:  # rosbags raises KeyError, SerdeError, ...
                    continue
                yield Message(topic, t, entry[1], msg)


def check_paths(paths: Iterable[Path]) -> None:
    """Refuse paths that do not exist (a folder to watch must exist already)."""
    for p in paths:
        if not p.exists():
            raise SourceError(f"{p}: no such file or folder to watch")
