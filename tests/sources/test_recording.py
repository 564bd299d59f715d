"""Recordings of every format, damaged and growing ones, and ``harstream info``."""

from __future__ import annotations

import itertools
import json
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from harstream.errors import SourceError
from harstream.sources.mcap_raw import McapScan
from harstream.sources.recording import Recording, role_of
from harstream.sources.ros1 import Ros1Scan
from tests.conftest import shared
from tests.sources import factory

COUNTS = {"/people": factory.N_PEOPLE, "/scan": factory.N_SCANS, "/tf": factory.N_TF}
TOTAL = sum(COUNTS.values())

WRITERS = {
    "ros1": lambda d: factory.write_ros1(d / "a.bag"),
    "ros1-bz2": lambda d: factory.write_ros1(d / "a.bag", "bz2", chunk_threshold=2048),
    "ros1-lz4": lambda d: factory.write_ros1(d / "a.bag", "lz4", chunk_threshold=2048),
    "ros2-sqlite3": lambda d: factory.write_ros2(d / "bag"),
    "ros2-mcap": lambda d: factory.write_ros2(d / "bag", "mcap"),
    "mcap-ros1": lambda d: factory.write_mcap(d / "a.mcap", "ros1"),
    "mcap-cdr": lambda d: factory.write_mcap(d / "a.mcap", "cdr"),
    "mcap-ros1-unchunked": lambda d: factory.write_mcap(d / "a.mcap", "ros1", chunked=False),
}


def _read_all(paths: list[Path]) -> tuple[Recording, list]:
    with Recording(paths) as rec:
        return rec, list(rec.messages())


@pytest.mark.parametrize("kind", sorted(WRITERS))
def test_every_format_gives_exact_counts_and_decoded_messages(tmp_path, kind):
    path = WRITERS[kind](tmp_path)
    rec, msgs = _read_all([path])
    assert {t.topic: t.count for t in rec.topics} == COUNTS
    assert {t.topic: t.role for t in rec.topics} == {
        "/people": "positions",
        "/scan": "scan",
        "/tf": "tf",
    }
    assert not rec.recovered
    assert len(msgs) == TOTAL
    assert [m.t_ns for m in msgs] == sorted(m.t_ns for m in msgs)
    assert (rec.start_ns, rec.end_ns) == (msgs[0].t_ns, msgs[-1].t_ns)
    scans = [m for m in msgs if m.topic == "/scan"]
    assert scans[3].msg.header.frame_id == "laser"
    assert np.allclose(scans[3].msg.ranges, 2.03)
    people = next(m for m in msgs if m.topic == "/people")
    assert people.msg.people[0].pos.y == 2.0
    tf = [m for m in msgs if m.topic == "/tf"]
    assert tf[10].msg.transforms[0].child_frame_id == "base_link"


def test_topic_filter_decodes_only_what_is_asked(tmp_path):
    path = factory.write_ros1(tmp_path / "a.bag")
    with Recording([path]) as rec:
        assert {m.topic for m in rec.messages({"/scan"})} == {"/scan"}
        with pytest.raises(SourceError, match="unknown topic"):
            list(rec.messages({"/camera"}))


def test_several_files_are_merged_in_time_order(tmp_path):
    a = factory.write_ros1(tmp_path / "a.bag")
    b = factory.write_mcap(tmp_path / "b.mcap", "cdr")
    with pytest.warns(UserWarning, match=r"recordings overlap in time: a\.bag and b\.mcap"):
        rec, msgs = _read_all([a, b])  # the same times: a warning names them
    assert {t.topic: t.count for t in rec.topics} == {k: 2 * v for k, v in COUNTS.items()}
    assert len(msgs) == 2 * TOTAL
    assert all(x.t_ns <= y.t_ns for x, y in itertools.pairwise(msgs))


def test_the_same_file_twice_is_refused(tmp_path):
    a = factory.write_ros1(tmp_path / "a.bag")
    with pytest.raises(SourceError, match="given twice"):
        Recording([a, tmp_path / "." / "a.bag"])


def test_recordings_one_after_the_other_do_not_warn(tmp_path):
    from harstream.sim.recording import simulate_recording

    early = factory.write_ros1(tmp_path / "b.bag")  # 2023
    late = simulate_recording(tmp_path / "a.bag", "bag", 3.0, seed=1, sensors=("laser",)).path
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with Recording([late, early]) as rec:
            assert len(rec.topics) > 3


@pytest.mark.parametrize("compression", [None, "bz2", "lz4"])
def test_truncated_ros1_bag_recovers_complete_messages(tmp_path, compression):
    full = factory.write_ros1(tmp_path / "full.bag", compression, chunk_threshold=4096)
    data = full.read_bytes()
    cut = tmp_path / "cut.bag"
    cut.write_bytes(data[: len(data) // 2])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rec, msgs = _read_all([cut])
    assert rec.recovered
    assert 0.3 * TOTAL <= len(msgs) < TOTAL
    assert sum(t.count for t in rec.topics) == len(msgs)
    assert any("lost" in str(w.message) for w in caught)
    # what was recovered is exactly the beginning of the full bag
    _, every = _read_all([full])
    assert [(m.topic, m.t_ns) for m in msgs] == [(m.topic, m.t_ns) for m in every[: len(msgs)]]


@pytest.mark.parametrize(
    ("old", "new", "lost"),
    [
        (b"time=", b"tame=", "damaged records"),  # message headers without their time
        (b"topic=/scan", b"topic=/s\xffan", None),  # a topic name that is not UTF-8
        (b"op=\x02", b"op=\xff", None),  # records of no known kind
    ],
)
def test_damaged_record_headers_in_a_bag_read_record_by_record(tmp_path, old, new, lost):
    """Found by mutating bags: KeyError 'time', UnicodeDecodeError; now skipped or kept, with
    what was lost in one warning."""
    full = factory.write_ros1(tmp_path / "full.bag", chunk_threshold=4096)
    data = full.read_bytes()
    assert old in data
    cut = tmp_path / "cut.bag"
    cut.write_bytes(data[: len(data) * 3 // 4].replace(old, new))  # truncated: our reader
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rec, msgs = _read_all([cut])
    assert rec.recovered
    if lost:
        assert any(lost in str(w.message) for w in caught)
        assert len(msgs) == 0
    else:
        assert all(isinstance(m.t_ns, int) for m in msgs)
    if old.startswith(b"topic"):
        assert any("\ufffd" in t.topic for t in rec.topics)


def test_unindexed_ros1_bag_is_read_whole(tmp_path):
    full = factory.write_ros1(tmp_path / "full.bag", chunk_threshold=4096)
    data = bytearray(full.read_bytes())
    # what a killed recorder leaves: index_pos = 0 and no connection/chunk-info records at the end
    at = data.index(b"index_pos=") + len(b"index_pos=")
    index_pos = int.from_bytes(data[at : at + 8], "little")
    data[at : at + 8] = bytes(8)
    unindexed = tmp_path / "unindexed.bag"
    unindexed.write_bytes(bytes(data[:index_pos]))
    rec, msgs = _read_all([unindexed])
    assert rec.recovered
    assert len(msgs) == TOTAL
    assert {t.topic: t.count for t in rec.topics} == COUNTS


def test_truncated_mcap_recovers_complete_records(tmp_path):
    full = factory.write_mcap(tmp_path / "full.mcap", "ros1")
    data = full.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.6)])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rec, msgs = _read_all([cut])
    assert rec.recovered and 0.4 * TOTAL <= len(msgs) < TOTAL
    assert any("lost" in str(w.message) for w in caught)


@pytest.mark.parametrize("kind", ["ros1", "mcap"])
def test_growing_file_is_read_incrementally(tmp_path, kind):
    if kind == "ros1":
        full = factory.write_ros1(tmp_path / "full.bag", chunk_threshold=2048)
    else:
        full = factory.write_mcap(tmp_path / "full.mcap", "ros1", chunked=False)
    data = full.read_bytes()
    growing = tmp_path / f"growing{full.suffix}"
    growing.write_bytes(b"")
    scan = Ros1Scan(growing) if kind == "ros1" else McapScan(growing)
    seen, sizes = [], []
    step = len(data) // 7 + 1
    for end in range(step, len(data) + step, step):  # the writer appends, we read what is new
        growing.write_bytes(data[:end])
        new = list(scan.read_new())
        sizes.append(len(new))
        seen += new
    assert len(seen) == TOTAL
    assert sum(1 for s in sizes if s) >= 3  # messages arrived over several reads
    assert [t for _, t, _ in seen] == sorted(t for _, t, _ in seen)


def test_unknown_type_skips_topic_with_one_warning(tmp_path):
    from rosbags.rosbag1 import Writer

    path = tmp_path / "odd.bag"
    with Writer(path) as w:
        c = w.add_connection("/odd", "my_msgs/msg/Odd", msgdef="int32 x\n", md5sum="0" * 32)
        for k in range(5):
            w.write(c, factory.T0 + k, (k).to_bytes(4, "little"))
        s = w.add_connection("/bad", "bad_msgs/msg/Bad", msgdef="", md5sum="1" * 32)
        w.write(s, factory.T0 + 9, b"\x00")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        _rec, msgs = _read_all([path])
    assert [m.msg.x for m in msgs] == [0, 1, 2, 3, 4]  # defined in the bag: decoded
    assert [str(w.message) for w in caught] == [
        "/bad: unknown message type bad_msgs/msg/Bad; topic skipped"
    ]


def test_not_a_recording(tmp_path):
    junk = tmp_path / "junk.bag"
    junk.write_text("hello")
    with pytest.raises(SourceError, match="not a recording"), Recording([junk]):
        pass
    with pytest.raises(SourceError, match="no such file"), Recording([tmp_path / "x.bag"]):
        pass
    with pytest.raises(SourceError, match=r"metadata\.yaml"), Recording([tmp_path]):
        pass


def test_roles():
    assert role_of("/camera/depth/image_raw", "sensor_msgs/msg/Image") == "depth"
    assert role_of("/camera/rgb/image_color", "sensor_msgs/Image") == "camera"
    assert role_of("/tf_static", "tf2_msgs/msg/TFMessage") == "tf_static"
    assert role_of("/map", "nav_msgs/msg/OccupancyGrid") == "map"
    assert role_of("/amcl_pose", "geometry_msgs/msg/PoseWithCovarianceStamped") == "pose"
    assert role_of("/chatter", "std_msgs/msg/String") == "other"


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "harstream", *args], capture_output=True, text=True, timeout=120
    )


@pytest.mark.parametrize("kind", ["ros1-lz4", "ros2-mcap", "mcap-ros1"])
def test_info_json_matches_an_independent_reader(tmp_path, kind):
    path = WRITERS[kind](tmp_path)
    proc = _cli("info", str(path), "--json")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert doc["files"] == [str(path)] and doc["recovered"] is False
    got = {t["topic"]: (t["type"], t["count"]) for t in doc["topics"]}
    if kind == "mcap-ros1":  # rosbags' AnyReader cannot read ros1-encoded MCAP
        assert got == {
            "/people": ("people_msgs/msg/PositionMeasurementArray", 20),
            "/scan": ("sensor_msgs/msg/LaserScan", 40),
            "/tf": ("tf2_msgs/msg/TFMessage", 80),
        }
        return
    with AnyReader([path]) as r:
        want = {c.topic: (c.msgtype, c.msgcount) for c in r.connections}
        assert doc["start_ns"] == r.start_time and doc["end_ns"] < r.end_time
    assert got == want


def test_info_on_real_bags_and_a_cut_one(tmp_path):
    bag = shared("laser/leg_tracker/positive_1_extracted.bag")
    proc = _cli("info", str(bag), "--json")
    doc = json.loads(proc.stdout)
    with AnyReader([bag]) as r:
        assert {t["topic"]: t["count"] for t in doc["topics"]} == {
            c.topic: c.msgcount for c in r.connections
        }
    demo = shared("laser/leg_tracker/demo_stationary_simple_environment.bag").read_bytes()
    cut = tmp_path / "cut.bag"
    cut.write_bytes(demo[: len(demo) // 2])
    proc = _cli("info", str(cut), "--json")
    assert proc.returncode == 0
    doc = json.loads(proc.stdout)
    assert doc["recovered"] is True and doc["topics"][0]["count"] >= 0.4 * 1265
    assert "lost" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    table = _cli("info", str(bag))
    assert "/training_scan" in table.stdout and "scan" in table.stdout


def test_info_bad_input(tmp_path):
    (tmp_path / "x.txt").write_text("nope")
    proc = _cli("info", str(tmp_path / "x.txt"))
    assert proc.returncode == 1 and "not a recording" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_ros2_bag_without_definitions_falls_back_to_humble_and_db3_opens_alone(tmp_path):
    from rosbags.rosbag2 import StoragePlugin, Writer

    from harstream.sources.types import base_store

    store = base_store(False)
    with Writer(tmp_path / "humble", version=9, storage_plugin=StoragePlugin.SQLITE3) as w:
        c = w.add_connection(
            "/scan", "sensor_msgs/msg/LaserScan", msgdef="", rihs01="RIHS01_" + "0" * 64
        )
        for k in range(5):
            msg = factory.scan(store, factory.T0 + k, k)
            w.write(c, factory.T0 + k, bytes(store.serialize_cdr(msg, "sensor_msgs/msg/LaserScan")))
    for path in (tmp_path / "humble", next((tmp_path / "humble").glob("*.db3"))):
        _, msgs = _read_all([path])
        assert [round(float(m.msg.ranges[0]), 2) for m in msgs] == [2.0, 2.01, 2.02, 2.03, 2.04]


def test_ros2_mcap_bag_cut_inside_its_only_chunk(tmp_path):
    bag = factory.write_ros2(tmp_path / "bag", "mcap")
    mcap = next(bag.glob("*.mcap"))
    data = mcap.read_bytes()
    mcap.write_bytes(data[: int(len(data) * 0.6)])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rec, msgs = _read_all([bag])
    assert rec.recovered and 0.4 * TOTAL <= len(msgs) < TOTAL
    assert any("cut-off last chunk" in str(w.message) for w in caught)


def _layouts() -> list[dict]:
    from mcap.writer import CompressionType, IndexType

    out = []
    for chunked, rc, rs, stats, idx, offsets, comp in itertools.product(
        [True, False],
        [True, False],
        [True, False],
        [True, False],
        [IndexType.ALL, IndexType.NONE],
        [True, False],
        [CompressionType.NONE, CompressionType.LZ4, CompressionType.ZSTD],
    ):
        if chunked or comp == CompressionType.NONE:
            out.append(
                {
                    "chunked": chunked,
                    "repeat_channels": rc,
                    "repeat_schemas": rs,
                    "use_statistics": stats,
                    "index_types": idx,
                    "use_summary_offsets": offsets,
                    "compression": comp,
                }
            )
    return out


def test_every_mcap_writer_layout_gives_exact_counts_and_spans(tmp_path):
    """Valid MCAP may repeat no channel or schema in its summary (statistics then count
    channels defined only in the data section): every layout the mcap Writer makes reads the
    same."""
    bad = []
    layouts = _layouts()
    assert len(layouts) == 128
    for k, layout in enumerate(layouts):
        chunked = layout.pop("chunked")
        f = factory.write_mcap(tmp_path / f"{k}.mcap", "cdr", chunked, **layout)
        with Recording([f]) as rec:
            counts = {t.topic: t.count for t in rec.topics}
            n = len(list(rec.messages()))
            span = (rec.start_ns, rec.end_ns)
        if counts != COUNTS or n != TOTAL or span != (factory.T0, factory.T0 + 3_950_000_001):
            bad.append((chunked, layout, counts, n, span))
    assert not bad, bad


def test_a_message_of_an_undefined_channel_is_skipped_and_reported(tmp_path):
    """A damaged channel id (or a message before its channel record) is skipped and counted,
    not a KeyError."""
    from mcap.writer import Writer

    g = tmp_path / "b.mcap"
    with g.open("wb") as fh:
        w = Writer(fh, use_chunking=False, use_statistics=False)
        w.start(profile="ros2", library="tests")
        w.add_message(99, log_time=factory.T0, data=b"\x00\x01", publish_time=factory.T0)
        w.finish()
    with (
        pytest.warns(UserWarning, match="1 messages of a channel the file never defined"),
        Recording([g]) as rec,
    ):
        assert list(rec.messages()) == []


def test_damaged_records_in_an_mcap_chunk_are_skipped_and_counted(tmp_path):
    """A record too short for its fields (a channel record of 3 bytes) used to end the file's
    reading with a struct.error; the records round it are kept."""
    import struct

    from harstream.sources.mcap_raw import OP_CHANNEL, OP_MESSAGE

    def record(op: int, body: bytes) -> bytes:
        return struct.pack("<BQ", op, len(body)) + body

    def message(t: int) -> bytes:
        return record(OP_MESSAGE, struct.pack("<HIQQ", 1, 0, t, t) + b"payload")

    records = message(5) + record(OP_CHANNEL, b"\x01\x00\x00") + message(7)
    chunk = struct.pack("<QQQI", 5, 7, len(records), 0) + struct.pack("<I", 0)  # no compression
    chunk += struct.pack("<Q", len(records)) + records
    scan = McapScan(tmp_path / "x.mcap")
    got = list(scan._chunk(chunk))
    assert [(cid, t, raw) for cid, t, raw in got] == [(1, 5, b"payload"), (1, 7, b"payload")]
    assert list(scan._chunk(chunk[:10])) == [] and "header is damaged" in scan.lost[-1]
    (tmp_path / "x.mcap").write_bytes(b"")
    assert scan.damaged == 1
    list(scan.finish())
    assert any("1 damaged records" in line for line in scan.lost)


def test_files_one_after_the_other_are_open_one_at_a_time(tmp_path):
    """Recorded one after the other, bags are read in turn: each file's index is in memory
    only while the merge is inside its time span (the 24-hour patrol held 24 bag indexes,
    1.1 GB, before), and the stream is the time merge of the files, ties by file order."""
    from harstream.sim.recording import START_NS, simulate_recording

    ns = 1_000_000_000
    paths = [
        simulate_recording(
            tmp_path / f"h{h}.bag",
            "bag",
            4.0,
            10 + h,
            sensors=("people",),
            start_ns=START_NS + h * 4 * ns,
        ).path
        for h in range(3)
    ]
    alone = []
    for k, p in enumerate(paths):
        with Recording([p]) as one:
            alone += [(m.t_ns, k, m.topic) for m in one.messages()]
    with Recording(paths) as rec:
        sources = rec._sources
        assert all(s.reader is None for s in sources)  # opened for their topics and spans only
        merged, most_open = [], 0
        for m in rec.messages():
            merged.append((m.t_ns, m.topic))
            most_open = max(most_open, sum(s.reader is not None for s in sources))
        assert all(s.reader is None for s in sources)  # each let go at its end
    assert most_open == 1
    assert merged == [(t, topic) for t, _, topic in sorted(alone, key=lambda x: x[:2])]
    assert len(merged) == sum(t.count for t in rec.topics)
