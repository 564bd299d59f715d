"""Position file readers and format detection."""

from __future__ import annotations

import numpy as np
import pytest

from harstream.errors import SourceError
from harstream.sources.positions import detect_format, read_positions
from tests.conftest import shared


def test_csv_with_extra_columns_and_robot(tmp_path):
    f = tmp_path / "p.csv"
    f.write_text(
        "id,t,x,y,robot_x,robot_y,source,score\n"
        "7,1700000000.123456789,1.5,-2.0,0,0,camera,0.9\n"
        "8,1700000000.5,3,4,1,1,laser,\n"
    )
    obs, track = read_positions(f)
    assert obs.t_ns.tolist() == [1_700_000_000_123_456_768, 1_700_000_000_500_000_000]
    assert obs.xy.tolist() == [[1.5, -2.0], [3.0, 4.0]]
    assert obs.robot_xy.tolist() == [[0.0, 0.0], [1.0, 1.0]]
    assert obs.source.tolist() == ["camera", "laser"]
    assert obs.score[0] == 0.9 and np.isnan(obs.score[1])
    assert track.tolist() == [7, 8]


def test_csv_without_robot_has_unknown_robot(tmp_path):
    f = tmp_path / "p.csv"
    f.write_text("t,x,y\n0,1,2\n")
    obs, _ = read_positions(f, "csv")
    assert np.isnan(obs.robot_xy).all()


def test_ethucy_times_are_frame_over_25(tmp_path):
    f = tmp_path / "e.txt"
    f.write_text("780\t1.0\t8.46\t3.59\n790\t1.0\t9.57\t3.79\n800\t2.0\t13.64\t5.8\n")
    assert detect_format(f) == "ethucy"
    obs, track = read_positions(f)
    assert obs.t_ns.tolist() == [31_200_000_000, 31_600_000_000, 32_000_000_000]
    assert track.tolist() == [1, 1, 2]
    assert obs.xy[2].tolist() == [13.64, 5.8]


def test_edinburgh_tracks(tmp_path):
    f = tmp_path / "tracks.txt"
    f.write_text(
        "% Total number of trajectories in file are  2\n\n"
        "Properties.R1=[2 95 96 1 2 3];\n TRACK.R1=[[593 42 95];[588 48 96]];\n"
        "Properties.R2=[1 9 9];\n TRACK.R2=[[100 200 900]];\n"
    )
    assert detect_format(f) == "edinburgh"
    obs, track = read_positions(f)
    assert np.allclose(obs.xy, np.array([[593, 42], [588, 48], [100, 200]]) * 0.0247)
    assert obs.t_ns.tolist() == [round(95e9 / 9), round(96e9 / 9), 100 * 10**9]
    assert track.tolist() == [1, 1, 2]


def test_real_files_are_detected_and_read():
    obs, _ = read_positions(shared("positions/eth_ucy/students001.txt"))
    assert len(obs) == 21_813
    edi, tracks = read_positions(shared("positions/edinburgh_forum/tracks.01Jul.txt"))
    assert len(edi) == 111_230
    assert len(np.unique(tracks)) == 1262


@pytest.mark.parametrize(
    ("content", "fmt", "message"),
    [
        ("", "auto", "empty"),
        ("hello world\n", "auto", "cannot tell the format"),
        ("t,x\n1,2\n", "csv", "lacks column"),
        ("t,x,y\n1,2,abc\n", "csv", "column 'y' is not a number"),
        ("t,x,y\n,2,3\n", "csv", "missing time"),
        ("1 2 3\n", "ethucy", "4 columns"),
        ("a b c d\n", "ethucy", "not ETH/UCY"),
        ("nothing here\n", "edinburgh", "no TRACK.R"),
    ],
)
def test_bad_files_raise_one_clear_error(tmp_path, content, fmt, message):
    f = tmp_path / "bad.txt"
    f.write_text(content)
    with pytest.raises(SourceError, match=message):
        read_positions(f, fmt)


def test_missing_file_and_directory(tmp_path):
    with pytest.raises(SourceError, match="no such file"):
        read_positions(tmp_path / "nope.csv")
    with pytest.raises(SourceError, match="directory"):
        read_positions(tmp_path, "csv")
