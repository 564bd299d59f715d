"""MCAP at the record level: ros1- and cdr-encoded messages, truncated and growing files.

rosbags reads ros2 MCAP through a bag's metadata; this reader takes any ``.mcap`` file, parses the
records itself (chunks decompressed with zstd or lz4) and leaves decoding to rosbags. A record is
only consumed when it is complete, so ``read_new`` can be called again on a file being written.
Complete files with a summary give topics, counts and time span without reading the data.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from harstream.errors import SourceError

MAGIC = b"\x89MCAP0\r\n"
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 1, 2, 3, 4, 5, 6
OP_STATISTICS, OP_DATA_END = 11, 15
MAX_NS = (1 << 63) - 1  # int64 nanoseconds: a later log time (uint64 in MCAP) is no clock's


@dataclass(frozen=True)
class McapChannel:
    """A channel: topic, message encoding (``ros1``, ``cdr``), schema name, encoding and text."""

    id: int
    topic: str
    message_encoding: str
    schema_name: str
    schema_encoding: str
    schema: str


@dataclass
class McapScan:
    """State of a record-level scan of one MCAP file."""

    path: Path
    schemas: dict[int, tuple[str, str, str]] = field(default_factory=dict)
    channels: dict[int, McapChannel] = field(default_factory=dict)
    offset: int = len(MAGIC)
    lost: list[str] = field(default_factory=list)
    ended: bool = False  # the data section's end (DataEnd or Footer) was reached
    damaged: int = 0  # records too short for their fields, skipped
    absurd: int = 0  # messages whose log time int64 nanoseconds cannot hold, skipped

    def read_new(self) -> Iterator[tuple[int, int, bytes]]:
        """(channel id, log time ns, raw message) of every complete record after ``offset``;
        messages of one chunk come sorted by log time."""
        try:
            with self.path.open("rb") as fh:
                if self.offset == len(MAGIC) and fh.read(len(MAGIC)) != MAGIC:
                    raise SourceError(f"{self.path}: not an MCAP file")
                size = fh.seek(0, 2)
                fh.seek(self.offset)
                while not self.ended and self.offset + 9 <= size:
                    op, length = struct.unpack("<BQ", fh.read(9))
                    if self.offset + 9 + length > size:
                        break
                    body = fh.read(length)
                    self.offset += 9 + length
                    if op == OP_CHUNK:
                        yield from self._chunk(body)
                    elif op in (OP_DATA_END, OP_FOOTER):
                        self.ended = True
                    else:
                        try:
                            item = self._record(op, body)
                        except (struct.error, UnicodeDecodeError):
                            self.damaged += 1
                            continue
                        if item is not None:
                            yield item
        except OSError as err:
            raise SourceError(f"{self.path}: cannot read ({err.strerror or err})") from err
        except struct.error as err:
            raise SourceError(f"{self.path}: damaged MCAP record at byte {self.offset}") from err

    def finish(self) -> Iterator[tuple[int, int, bytes]]:
        """After ``read_new``, on a finished file: the complete messages of a cut-off last
        chunk, and a line in ``lost`` saying what a missing end cost."""
        if self.damaged:
            self.lost.append(
                f"{self.damaged:,} damaged records (too short for their fields), skipped"
            )
            self.damaged = 0
        if self.absurd:
            self.lost.append(f"{self.absurd:,} messages with an absurd log time (after 2262)")
            self.absurd = 0
        if self.ended:
            return
        try:
            with self.path.open("rb") as fh:
                size = fh.seek(0, 2)
                fh.seek(self.offset)
                head = fh.read(9)
                body = fh.read()
        except OSError as err:
            raise SourceError(f"{self.path}: cannot read ({err.strerror or err})") from err
        count = 0
        if len(head) == 9 and head[0] == OP_CHUNK and len(body) > 40:
            for item in self._chunk(body, partial=True):
                count += 1
                yield item
        self.lost.append(
            f"the file ends at byte {size:,} inside a record or before its end marker; "
            f"every complete record before that was recovered ({count} messages from the "
            "cut-off last chunk)"
        )

    def _record(self, op: int, body: bytes) -> tuple[int, int, bytes] | None:
        if op == OP_SCHEMA:
            (sid,) = struct.unpack_from("<H", body)
            name, pos = _string(body, 2)
            enc, pos = _string(body, pos)
            (n,) = struct.unpack_from("<I", body, pos)
            text = body[pos + 4 : pos + 4 + n].decode("utf-8", "replace")
            self.schemas[sid] = (name, enc, text)
        elif op == OP_CHANNEL:
            cid, sid = struct.unpack_from("<HH", body)
            topic, pos = _string(body, 4)
            enc, pos = _string(body, pos)
            name, senc, text = self.schemas.get(sid, ("", "", ""))
            self.channels[cid] = McapChannel(cid, topic, enc, name, senc, text)
        elif op == OP_MESSAGE:
            cid, _, log_time, _ = struct.unpack_from("<HIQQ", body)
            if log_time > MAX_NS:
                self.absurd += 1
                return None
            return cid, log_time, body[22:]
        return None

    def _chunk(self, body: bytes, partial: bool = False) -> Iterator[tuple[int, int, bytes]]:
        try:
            _, _, usize, _ = struct.unpack_from("<QQQI", body)
            compression, pos = _string(body, 28)
            (rlen,) = struct.unpack_from("<Q", body, pos)
        except struct.error:
            self.lost.append("a chunk whose header is damaged, skipped")
            return
        data = body[pos + 8 : pos + 8 + rlen]
        try:
            if compression == "zstd":
                import zstandard

                z = zstandard.ZstdDecompressor()
                data = (
                    z.decompressobj().decompress(data)
                    if partial
                    else z.decompress(data, max_output_size=usize)
                )
            elif compression == "lz4":
                import lz4.frame

                data = (
                    lz4.frame.LZ4FrameDecompressor().decompress(data)
                    if partial
                    else lz4.frame.decompress(data)
                )
            elif compression:
                self.lost.append(f"a chunk with unknown compression {compression!r}")
                return
        except Exception as err:
            self.lost.append(f"a {compression} chunk that does not decompress ({err})")
            return
        messages = []
        p = 0
        while p + 9 <= len(data):
            op, length = struct.unpack_from("<BQ", data, p)
            if p + 9 + length > len(data):
                break  # a cut-off chunk (or a record running past it): the rest is lost
            try:
                item = self._record(op, data[p + 9 : p + 9 + length])
            except (struct.error, UnicodeDecodeError):
                item, self.damaged = None, self.damaged + 1
            p += 9 + length
            if item is not None:
                messages.append(item)
        messages.sort(key=lambda m: m[1])
        yield from messages


def read_summary(path: Path) -> tuple[dict[int, McapChannel], dict[int, int], int, int] | None:
    """(channels, message count per channel, start ns, end ns) from a complete file's summary
    section, or None when the file has none (or is not complete)."""
    try:
        with path.open("rb") as fh:
            size = fh.seek(0, 2)
            if size < 8 + 9 + 20 + 8:
                return None
            fh.seek(size - 8)
            if fh.read(8) != MAGIC:
                return None
            fh.seek(size - 8 - 29)
            op, length, summary_start, _, _ = struct.unpack("<BQQQI", fh.read(29))
            if op != OP_FOOTER or summary_start == 0:
                return None
            fh.seek(summary_start)
            blob = fh.read(size - 8 - 29 - summary_start)
    except (OSError, struct.error):
        return None
    scan = McapScan(path)
    counts: dict[int, int] = {}
    start = end = 0
    p, found = 0, False
    try:
        while p + 9 <= len(blob):
            op, length = struct.unpack_from("<BQ", blob, p)
            body = blob[p + 9 : p + 9 + length]
            p += 9 + length
            if op == OP_STATISTICS:
                found = True
                start, end = struct.unpack_from("<QQ", body, 26)
                (n,) = struct.unpack_from("<I", body, 42)
                for q in range(46, 46 + min(n, len(body) - 46), 10):
                    cid, count = struct.unpack_from("<HQ", body, q)
                    counts[cid] = count
            else:
                scan._record(op, body)
    except (struct.error, UnicodeDecodeError, ValueError):
        return None  # a damaged summary: the caller reads the data section instead
    if not found or set(counts) - set(scan.channels):
        # statistics without the channels they count: a valid MCAP written without repeated
        # channel records (the channels are in the data section only)
        return None
    if any(not ch.schema_name for ch in scan.channels.values()):
        return None  # channels repeated but not their schemas: the data section has them
    if not start <= end <= MAX_NS:
        return None  # a damaged time span: the data section's own times are read instead
    return scan.channels, counts, start, end


def _string(buf: bytes, pos: int) -> tuple[str, int]:
    (n,) = struct.unpack_from("<I", buf, pos)
    return buf[pos + 4 : pos + 4 + n].decode("utf-8", "replace"), pos + 4 + n
