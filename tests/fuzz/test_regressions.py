"""What the fuzz suite found, each as a test of its own (written out, not a replayed case, so
a change to the mutations cannot hide it)."""

from __future__ import annotations

import struct
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from harstream.sources.positions import read_positions
from harstream.sources.recording import Recording
from tests.sources import factory

TOTAL = factory.N_SCANS + factory.N_TF + factory.N_PEOPLE


def _regions(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "harstream", "regions", *args],
        capture_output=True,
        text=True,
        timeout=120,
    )


def _read(path: Path) -> tuple[Recording, list, list[str]]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with Recording([path]) as rec:
            msgs = list(rec.messages())
    return rec, msgs, [str(w.message) for w in caught]


def test_a_corrupt_coordinate_without_a_robot_is_one_line_not_a_huge_grid(tmp_path):
    """edinburgh.txt:168 — one x of 1e17 pixels made the fixed observer's box 2e17 m wide:
    'array is too big' from NumPy. Now one line naming the cause."""
    f = tmp_path / "tracks.txt"
    rows = ";".join(f"[{100 + k} 200 {k}]" for k in range(30))
    f.write_text(f"TRACK.R1=[{rows};[99999999999999999 200 31]];\n")
    r = _regions(str(f))
    assert r.returncode == 1
    assert (
        r.stderr.strip()
        .splitlines()[-1]
        .startswith("harstream regions: error: positions without a robot span 2.47e+15 m")
    )
    assert "Traceback" not in r.stderr


@pytest.mark.parametrize(
    ("name", "text", "fmt", "times"),
    [
        ("a.csv", "t,x,y\n1,0,0\n-5,1,1\n1e300,2,2\ninf,3,3\n2,4,4\n", "csv", [1e9, 2e9]),
        ("e.txt", "-10 1 1 1\n10 1 2 2\n1e300 1 3 3\n", "ethucy", [0.4e9]),
        ("t.txt", "TRACK.R1=[[1 2 9];[1 2 99999999999999999999]];\n", "edinburgh", [1e9]),
    ],
)
def test_negative_and_absurd_times_are_skipped_and_counted(tmp_path, name, text, fmt, times):
    """eth.txt:467, edinburgh.txt:508 — a time of -3.7e17 s or 2e18 s overflowed int64
    nanoseconds ('invalid value encountered in cast', then an IndexError in dwell)."""
    f = tmp_path / name
    f.write_text(text)
    with pytest.warns(UserWarning, match=r"row\(s\) with a negative or absurd time skipped"):
        obs, _ = read_positions(f, fmt)
    assert obs.t_ns.tolist() == [int(t) for t in times]


def test_track_ids_that_are_no_integers_are_no_ids(tmp_path):
    f = tmp_path / "a.csv"
    f.write_text("t,x,y,id\n1,0,0,nan\n2,0,0,1e300\n3,0,0,7\n4,0,0,2.5\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no 'invalid value encountered in cast'
        _, track = read_positions(f)
    assert track.tolist() == [-1, -1, 7, -1]


def test_a_carriage_return_inside_a_csv_row_ends_the_row(tmp_path):
    """positions.csv:776 — '\\r' inside a row raised csv.Error ('new-line character seen in
    unquoted field')."""
    f = tmp_path / "a.csv"
    f.write_bytes(b"t,x,y\n1,2,3\r4,5,6\n7,8,9\r\n")
    obs, _ = read_positions(f)
    assert obs.t_ns.tolist() == [1e9, 4e9, 7e9]


def test_an_mcap_log_time_past_int64_is_skipped_and_counted(tmp_path):
    """ros1.mcap:845/2715 — a log time of 2^64 - 1 ns (a damaged uint64) overflowed 'C long'
    in info and in the engine."""
    path = factory.write_mcap(tmp_path / "a.mcap", "ros1", chunked=False)
    data = bytearray(path.read_bytes())
    stamp = struct.pack("<Q", factory.T0 + 10**8)  # the second scan's log and publish time
    at = data.index(stamp)
    data[at : at + 8] = struct.pack("<Q", (1 << 64) - 1)
    path.write_bytes(bytes(data))
    _, msgs, said = _read(path)
    assert len(msgs) == TOTAL - 1
    assert all(0 <= m.t_ns < 1 << 63 for m in msgs)
    assert any("1 messages with an absurd log time" in s for s in said)


def test_an_mcap_summary_with_an_absurd_span_is_not_trusted(tmp_path):
    path = factory.write_mcap(tmp_path / "a.mcap", "ros1")
    data = bytearray(path.read_bytes())
    end = struct.pack("<QQ", factory.T0, factory.T0 + 3_950_000_001)  # statistics' span
    at = data.rindex(end)
    data[at + 8 : at + 16] = struct.pack("<Q", (1 << 64) - 1)
    path.write_bytes(bytes(data))
    rec, msgs, _ = _read(path)
    assert (rec.start_ns, rec.end_ns) == (factory.T0, factory.T0 + 3_950_000_001)
    assert len(msgs) == TOTAL


@pytest.mark.parametrize("compression", ["lz4", "bz2"])
def test_a_chunk_that_does_not_decompress_mid_read_does_not_end_the_bag(tmp_path, compression):
    """ros1-lz4.bag, ros1-bz2.bag — an indexed bag with one damaged chunk was refused halfway
    ('LZ4F_decompress failed', 'Invalid data stream'); now the chunks after it are read."""
    from rosbags.rosbag1 import Reader

    path = factory.write_ros1(tmp_path / "a.bag", compression, chunk_threshold=2048)
    with Reader(path) as r:
        infos = r.chunk_infos
        middle = infos[len(infos) // 2]
        in_middle = sum(middle.connection_counts.values())
        assert len(infos) >= 5
    data = bytearray(path.read_bytes())
    body = data.index(b"\x04\x22\x4d\x18" if compression == "lz4" else b"BZh", middle.pos)
    data[body + 4 : body + 40] = bytes(range(36))
    path.write_bytes(bytes(data))
    _, msgs, said = _read(path)
    assert TOTAL - in_middle - 5 <= len(msgs) <= TOTAL - in_middle
    assert any("read on record by record" in s for s in said)
    assert any("does not decompress" in s for s in said)
    times = [m.t_ns for m in msgs]
    assert len(set(zip(times, [m.topic for m in msgs], strict=True))) == len(msgs)  # no twice


def test_ros2_sqlite_times_before_1970_are_skipped(tmp_path):
    import sqlite3

    bag = factory.write_ros2(tmp_path / "bag")
    db = next(bag.glob("*.db3"))
    with sqlite3.connect(db) as con:
        con.execute("update messages set timestamp = -5 where id = 3")
    rec, msgs, said = _read(bag)
    assert len(msgs) == TOTAL - 1
    assert rec.start_ns == factory.T0
    assert any("1 messages with a time before 1970" in s for s in said)
    assert np.all(np.diff([m.t_ns for m in msgs]) >= 0)


def test_one_image_that_does_not_decode_is_skipped_not_the_end_of_the_run(tmp_path, capsys):
    """ros1-none.bag (3,500 cases, suite seed 0) — one damaged JPEG ended the whole run
    ('compressed image ... does not decode'); now it is skipped and counted."""
    from dataclasses import replace

    from rosbags.rosbag1 import Reader, Writer

    from harstream.cli import main
    from harstream.sim.recording import simulate_recording
    from harstream.sources.types import base_store

    sim = simulate_recording(tmp_path / "sim.bag", "bag", 3.0, seed=1, sensors=("laser", "camera"))
    bag, store, damaged = tmp_path / "damaged.bag", base_store(True), 0
    with Reader(sim.path) as r, Writer(bag) as w:
        conns = {c.id: w.add_connection(c.topic, c.msgtype, typestore=store) for c in r.connections}
        for c, t, data in r.messages():
            if c.msgtype.endswith("CompressedImage") and not damaged:
                msg = store.deserialize_ros1(data, c.msgtype)
                bad = np.frombuffer(b"\xff\xd8 not a jpeg", np.uint8)
                data, damaged = store.serialize_ros1(replace(msg, data=bad), c.msgtype), 1
            w.write(conns[c.id], t, data)
    out = tmp_path / "out" / "run.rrd"
    assert main(["run", str(bag), "--out", str(out), "--quiet", "--detector", "hog"]) == 0
    assert "compressed: 1 message(s) unusable and skipped" in capsys.readouterr().err
    assert out.is_file()
