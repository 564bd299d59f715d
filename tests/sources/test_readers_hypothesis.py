"""The readers on structured garbage (hypothesis): records that parse as records but whose
fields, lengths, ids, times and texts are anything. A reader may refuse (SourceError) or
recover; it never raises anything else, and what it yields is well-formed."""

from __future__ import annotations

import re
import struct
import tempfile
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from harstream.engine.config import KEYS, build_config, read_values
from harstream.errors import HarstreamError, SourceError
from harstream.sources import mcap_raw, ros1
from harstream.sources.positions import read_positions
from harstream.sources.recording import Recording

SETTINGS = settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
MAX_NS = (1 << 63) - 1

u32 = st.one_of(st.sampled_from([0, 1, 4, 8, 0x7FFFFFFF, 0xFFFFFFFF]), st.integers(0, 2**32 - 1))
u64 = st.one_of(
    st.sampled_from([0, 1, 2**63 - 1, 2**63, 2**64 - 1, 1_700_000_000 * 10**9]),
    st.integers(0, 2**64 - 1),
    st.integers(2**63, 2**64 - 1),
)
short_bytes = st.binary(max_size=40)
texts = st.one_of(
    st.sampled_from(["/scan", "/tf", "sensor_msgs/LaserScan", "", "\x00", "/s\udcffan"]),
    st.text(max_size=12),
).map(lambda s: s.encode("utf-8", "surrogateescape"))


def _field(name: bytes, value: bytes) -> bytes:
    item = name + b"=" + value
    return struct.pack("<I", len(item)) + item


@st.composite
def ros1_record(draw: st.DrawFn, inner: bool = False) -> bytes:
    """A ROS1 record: a header of fields (op, conn, time, topic, compression, ...) and data."""
    op = draw(st.sampled_from([2, 2, 5, 5, 7, 7, 3, 4, 6, 0, 255]))
    fields = [_field(b"op", bytes([op]))]
    if draw(st.booleans()):
        fields.append(_field(b"conn", struct.pack("<I", draw(st.integers(0, 5)))))
    if draw(st.booleans()):
        fields.append(_field(b"time", struct.pack("<II", draw(u32), draw(u32))))
    if draw(st.booleans()):
        fields.append(_field(b"time", draw(short_bytes)))  # a time of the wrong size
    if draw(st.booleans()):
        fields.append(_field(b"topic", draw(texts)))
    if op == 5 and not inner:
        fields.append(
            _field(b"compression", draw(st.sampled_from([b"none", b"bz2", b"lz4", b"x"])))
        )
        fields.append(_field(b"size", struct.pack("<I", draw(u32))))
    if op == 7 or draw(st.booleans()):
        data = b"".join(
            _field(k, draw(texts)) for k in (b"topic", b"type", b"md5sum", b"message_definition")
        )
    elif op == 5 and not inner:
        data = b"".join(draw(st.lists(ros1_record(inner=True), max_size=4)))
    else:
        data = draw(short_bytes)
    header = b"".join(fields)
    hlen = draw(u32) if draw(st.integers(0, 9)) == 0 else len(header)
    dlen = draw(u32) if draw(st.integers(0, 9)) == 0 else len(data)
    return struct.pack("<I", hlen) + header + struct.pack("<I", dlen) + data


@st.composite
def mcap_record(draw: st.DrawFn, inner: bool = False) -> bytes:
    """An MCAP record of any opcode with fields of the right or wrong sizes."""
    op = draw(st.sampled_from([5, 5, 5, 1, 2, 3, 4, 6, 6, 8, 11, 15, 0, 99]))

    def string(b: bytes) -> bytes:
        return struct.pack("<I", len(b)) + b

    if op == mcap_raw.OP_SCHEMA:
        body = struct.pack("<H", draw(st.integers(0, 3))) + string(draw(texts)) + string(b"ros1msg")
        body += string(draw(texts))
    elif op == mcap_raw.OP_CHANNEL:
        body = struct.pack("<HH", draw(st.integers(0, 3)), draw(st.integers(0, 3)))
        body += string(draw(texts)) + string(draw(st.sampled_from([b"ros1", b"cdr", b""])))
    elif op == mcap_raw.OP_MESSAGE:
        body = struct.pack("<HIQQ", draw(st.integers(0, 3)), 0, draw(u64), draw(u64))
        body += draw(short_bytes)
    elif op == mcap_raw.OP_CHUNK and not inner:
        records = b"".join(draw(st.lists(mcap_record(inner=True), max_size=4)))
        body = struct.pack("<QQQI", draw(u64), draw(u64), len(records), 0) + string(b"")
        body += struct.pack("<Q", draw(st.one_of(st.just(len(records)), u64))) + records
    elif op == mcap_raw.OP_STATISTICS:
        body = struct.pack("<QHIIIQQ", 3, 1, 1, 0, 0, draw(u64), draw(u64))
        body += struct.pack("<I", draw(u32)) + struct.pack("<HQ", draw(st.integers(0, 3)), 3)
    else:
        body = draw(short_bytes)
    if draw(st.integers(0, 9)) == 0:
        body = body[: draw(st.integers(0, len(body)))]  # too short for its fields
    length = draw(u64) if draw(st.integers(0, 9)) == 0 else len(body)
    return struct.pack("<BQ", op, length) + body


def _file(data: bytes, suffix: str) -> Path:
    d = Path(tempfile.mkdtemp(prefix="hyp-"))
    path = d / f"x{suffix}"
    path.write_bytes(data)
    return path


def _read_recording(path: Path) -> None:
    """Recording, topics, span and every message: SourceError or well-formed output."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            with Recording([path]) as rec:
                _ = rec.topics, rec.start_ns, rec.end_ns
                assert 0 <= rec.start_ns <= rec.end_ns <= MAX_NS
                for m in rec.messages():
                    assert isinstance(m.t_ns, int) and 0 <= m.t_ns <= MAX_NS
        except SourceError:
            pass


@SETTINGS
@given(st.lists(ros1_record(), max_size=8), st.booleans())
def test_ros1_records_of_anything(records, index_header):
    head = b""
    if index_header:  # a bag header pointing anywhere
        head = ros1_bag_header = _field(b"op", b"\x03") + _field(
            b"index_pos", struct.pack("<Q", 13)
        )
        head = struct.pack("<I", len(ros1_bag_header)) + ros1_bag_header + struct.pack("<I", 0)
    path = _file(ros1.MAGIC + head + b"".join(records), ".bag")
    scan = ros1.Ros1Scan(path)
    for part in (scan.read_new, scan.finish):
        for cid, t, data in part():
            assert isinstance(cid, int) and 0 <= t <= MAX_NS and isinstance(data, bytes)
    assert all(isinstance(line, str) for line in scan.lost)
    _read_recording(path)


@SETTINGS
@given(st.lists(mcap_record(), max_size=8), st.booleans())
def test_mcap_records_of_anything(records, footer):
    body = mcap_raw.MAGIC + b"".join(records)
    if footer:  # a footer whose summary offset points anywhere in the file
        start = len(mcap_raw.MAGIC) + len(records[0]) if records else 0
        body += struct.pack("<BQQQI", mcap_raw.OP_FOOTER, 20, start, 0, 0) + mcap_raw.MAGIC
    path = _file(body, ".mcap")
    summary = mcap_raw.read_summary(path)
    if summary is not None:
        _, _, lo, hi = summary
        assert 0 <= lo <= hi <= MAX_NS
    scan = mcap_raw.McapScan(path)
    for part in (scan.read_new, scan.finish):
        for cid, t, data in part():
            assert isinstance(cid, int) and 0 <= t <= MAX_NS and isinstance(data, bytes)
    _read_recording(path)


cells = st.one_of(
    st.sampled_from(["", " ", "1", "-1", "1e308", "-1e400", "nan", "inf", "0x10", "1,5", '"'])
    | st.floats(allow_nan=True).map(repr)
    | st.text(alphabet="0123456789.-e+ab\r\"'", max_size=8)
)


@SETTINGS
@given(
    st.lists(st.sampled_from(["robot_x", "robot_y", "id", "score", "q", "t"]), max_size=3).flatmap(
        lambda extra: st.permutations(["t", "x", "y", *extra])
    ),
    st.lists(st.lists(st.one_of(cells, st.floats(-10, 10).map(str)), max_size=8), max_size=12),
    st.sampled_from(["\n", "\r\n", "\r"]),
)
def test_csv_of_anything(header, rows, newline):
    text = newline.join([",".join(header), *(",".join(r) for r in rows)])
    path = _file(text.encode(), ".csv")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            obs, track = read_positions(path, "csv")
        except SourceError:
            return
    assert len(obs) == len(track) <= len(re.split(r"\r\n|\r|\n", text)) - 1  # rows
    assert np.all((obs.t_ns >= 0) & (obs.t_ns <= MAX_NS))


@SETTINGS
@given(
    st.lists(st.lists(cells, min_size=0, max_size=6).map(" ".join), max_size=10),
    st.sampled_from(["ethucy", "edinburgh", "auto"]),
)
def test_eth_and_edinburgh_text_of_anything(lines, fmt):
    if fmt == "edinburgh":
        lines = [f"TRACK.R{k}=[[{line}]];" for k, line in enumerate(lines)]
    path = _file("\n".join(lines).encode(), ".txt")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            obs, _ = read_positions(path, fmt)
        except SourceError:
            return
    assert np.all((obs.t_ns >= 0) & (obs.t_ns <= MAX_NS))


config_values = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(2**70), 2**70),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
    st.lists(st.integers(), max_size=3),
    st.dictionaries(st.text(max_size=5), st.integers(), max_size=2),
)
config_keys = st.sampled_from([*KEYS, "what"])


@SETTINGS
@given(st.dictionaries(config_keys, config_values, max_size=5))
@example({"model": "\n"})  # a path of a newline: "no such file: '\n'", on one line
def test_config_values_of_anything(values):
    """Any value of any option, as a config file gives it: a valid configuration or one
    HarstreamError line."""
    try:
        cfg = build_config(read_values(values))
    except HarstreamError as err:
        assert "\n" not in str(err)
        return
    assert cfg.recluster_every >= 0.1


@pytest.mark.parametrize("seed", range(3))
def test_the_strategies_make_records_the_readers_accept(seed):
    """The generators are not all garbage: well-formed records do yield messages."""
    msg = _field(b"op", b"\x02") + _field(b"conn", struct.pack("<I", 0))
    msg += _field(b"time", struct.pack("<II", 1_700_000_000 + seed, 5))
    record = struct.pack("<I", len(msg)) + msg + struct.pack("<I", 3) + b"abc"
    chunk_head = _field(b"op", b"\x05") + _field(b"compression", b"none")
    chunk_head += _field(b"size", struct.pack("<I", len(record)))
    chunk = (
        struct.pack("<I", len(chunk_head)) + chunk_head + struct.pack("<I", len(record)) + record
    )
    scan = ros1.Ros1Scan(_file(ros1.MAGIC + chunk, ".bag"))
    assert [(c, t) for c, t, _ in scan.read_new()] == [(0, (1_700_000_000 + seed) * 10**9 + 5)]
