"""A sequential reader for ROS1 bags (format 2.0) that rosbags refuses: unindexed (recording
killed), truncated (copy cut short) or still being written.

It walks the records from the start: connection records give topics and definitions, chunk
records (uncompressed, bz2 or lz4) hold the messages. Every complete message is recovered;
``lost`` says what was not. ``read_new`` resumes where the last call stopped, for growing files.
"""

from __future__ import annotations

import bz2
import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from harstream.errors import SourceError

MAGIC = b"#ROSBAG V2.0\n"
OP_MSG, OP_BAG_HEADER, OP_INDEX, OP_CHUNK, OP_CHUNK_INFO, OP_CONNECTION = 2, 3, 4, 5, 6, 7


@dataclass(frozen=True)
class Ros1Connection:
    """A topic of the bag: id, topic, ROS1 type (``pkg/Type``), definition text, md5."""

    conn: int
    topic: str
    msgtype: str
    msgdef: str
    md5sum: str


@dataclass
class Ros1Scan:
    """State of a sequential scan: connections seen, where to resume, what was lost."""

    path: Path
    connections: dict[int, Ros1Connection] = field(default_factory=dict)
    offset: int = len(MAGIC)
    lost: list[str] = field(default_factory=list)
    complete: bool = False
    damaged: int = 0  # records with a header field missing or of the wrong size, skipped

    def read_new(self) -> Iterator[tuple[int, int, bytes]]:
        """(connection id, t_ns, raw message) of every complete chunk after ``offset``.

        A chunk is only consumed when it is complete, so a later call picks up a chunk that was
        still being written. At the end of a finished but truncated file, the complete messages
        of a partial last chunk are returned too, and ``lost`` names what is missing.
        """
        try:
            with self.path.open("rb") as fh:
                if self.offset == len(MAGIC) and fh.read(len(MAGIC)) != MAGIC:
                    raise SourceError(f"{self.path}: not a ROS1 bag (format 2.0)")
                size = fh.seek(0, 2)
                while True:
                    fh.seek(self.offset)
                    rec = _read_record(fh, size)
                    if rec is None:
                        break
                    header, data, end = rec
                    op = (header.get("op") or b"\x00")[0]
                    if op == OP_CONNECTION:
                        self._connection(header, data)
                    elif op == OP_CHUNK:
                        yield from self._chunk(header, data)
                    self.offset = end
        except OSError as err:
            raise SourceError(f"{self.path}: cannot read ({err.strerror or err})") from err

    def finish(self) -> Iterator[tuple[int, int, bytes]]:
        """After ``read_new``: recover the complete messages of a truncated last chunk."""
        if self.damaged:
            self.lost.append(
                f"{self.damaged:,} damaged records (a header field missing or "
                "of the wrong size), skipped"
            )
            self.damaged = 0
        try:
            with self.path.open("rb") as fh:
                size = fh.seek(0, 2)
                if self.offset >= size:
                    self.complete = True
                    return
                fh.seek(self.offset)
                head = _read_header(fh, size)
                if head is None:
                    self.lost.append(f"a partial record header at byte {self.offset} of {size}")
                    return
                header, data_len = head
                data = fh.read(data_len)
        except OSError as err:
            raise SourceError(f"{self.path}: cannot read ({err.strerror or err})") from err
        op = (header.get("op") or b"\x00")[0]
        if op != OP_CHUNK:
            self.lost.append(f"a partial record at byte {self.offset} of {size}")
            return
        count = 0
        for item in self._chunk(header, data, partial=True):
            count += 1
            yield item
        self.lost.append(
            f"the file ends inside a chunk at byte {size} ({len(data):,} of {data_len:,} bytes); "
            f"{count} messages of that chunk were recovered, the rest is lost"
        )

    def _connection(self, header: dict[str, bytes], data: bytes) -> None:
        if len(header.get("conn", b"")) != 4:
            self.damaged += 1
            return
        conn = struct.unpack("<I", header["conn"])[0]
        fields = _fields(data)
        self.connections[conn] = Ros1Connection(
            conn,
            _text(header.get("topic", fields.get("topic", b""))),
            _text(fields.get("type", b"")),
            _text(fields.get("message_definition", b"")),
            _text(fields.get("md5sum", b"")),
        )

    def _chunk(
        self, header: dict[str, bytes], data: bytes, partial: bool = False
    ) -> Iterator[tuple[int, int, bytes]]:
        compression = _text(header.get("compression", b"none"))
        try:
            if compression == "none":
                raw = data
            elif compression == "bz2":
                raw = bz2.BZ2Decompressor().decompress(data) if partial else bz2.decompress(data)
            elif compression == "lz4":
                import lz4.frame

                raw = (
                    lz4.frame.LZ4FrameDecompressor().decompress(data)
                    if partial
                    else lz4.frame.decompress(data)
                )
            else:
                self.lost.append(f"a chunk with unknown compression {compression!r}")
                return
        except (OSError, ValueError, RuntimeError, EOFError) as err:
            self.lost.append(f"a {compression} chunk that does not decompress ({err})")
            return
        pos = 0
        while pos < len(raw):
            rec = _parse_record(raw, pos)
            if rec is None:
                return
            h, d, pos = rec
            op = (h.get("op") or b"\x00")[0]
            if op == OP_CONNECTION:
                self._connection(h, d)
            elif op == OP_MSG:
                if len(h.get("time", b"")) != 8 or len(h.get("conn", b"")) != 4:
                    self.damaged += 1
                    continue
                sec, nsec = struct.unpack("<II", h["time"])
                yield struct.unpack("<I", h["conn"])[0], sec * 1_000_000_000 + nsec, d


def _text(raw: bytes) -> str:
    """A header string; bytes that are not UTF-8 become U+FFFD (a damaged topic name)."""
    return raw.decode("utf-8", "replace")


def _fields(buf: bytes) -> dict[str, bytes]:
    out = {}
    pos = 0
    while pos + 4 <= len(buf):
        (n,) = struct.unpack_from("<I", buf, pos)
        item = buf[pos + 4 : pos + 4 + n]
        pos += 4 + n
        key, _, value = item.partition(b"=")
        out[key.decode("ascii", "replace")] = value
    return out


def _parse_record(buf: bytes, pos: int) -> tuple[dict[str, bytes], bytes, int] | None:
    """One record from a buffer, or None when it is incomplete."""
    if pos + 4 > len(buf):
        return None
    (hlen,) = struct.unpack_from("<I", buf, pos)
    if pos + 8 + hlen > len(buf):
        return None
    header = _fields(buf[pos + 4 : pos + 4 + hlen])
    (dlen,) = struct.unpack_from("<I", buf, pos + 4 + hlen)
    start = pos + 8 + hlen
    if start + dlen > len(buf):
        return None
    return header, buf[start : start + dlen], start + dlen


def _read_header(fh, size: int) -> tuple[dict[str, bytes], int] | None:  # type: ignore[no-untyped-def]
    start = fh.tell()
    raw = fh.read(4)
    if len(raw) < 4:
        return None
    (hlen,) = struct.unpack("<I", raw)
    if start + 8 + hlen > size:
        return None
    header = _fields(fh.read(hlen))
    (dlen,) = struct.unpack("<I", fh.read(4))
    return header, dlen


def _read_record(fh, size: int) -> tuple[dict[str, bytes], bytes, int] | None:  # type: ignore[no-untyped-def]
    """The record at the file position, or None when it is not complete (yet)."""
    head = _read_header(fh, size)
    if head is None:
        return None
    header, dlen = head
    if fh.tell() + dlen > size:
        return None
    data = fh.read(dlen)
    return header, data, fh.tell()
