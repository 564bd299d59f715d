"""The laser stage alone: which scans it uses, the seconds each stands for, the views it takes
and the scans it draws."""

from __future__ import annotations

import pytest
from rosbags.typesys import Stores, get_typestore

from harstream.geometry.placement import Placement
from harstream.geometry.tf import TfBuffer
from harstream.perception.laser_stage import VIEW_NS, LaserStage, Periods
from harstream.perception.people import LaserPeople
from harstream.presence.params import MAX_PERIOD_S
from tests.sources.factory import T0, scan


def test_periods_are_the_time_since_the_last_message_of_the_key():
    p = Periods()
    half = 500_000_000
    assert MAX_PERIOD_S > 0.5
    assert p("a", 10**9) == 0.0  # the first stands for none
    assert p("a", 10**9 + half) == 0.5 and p("b", 10**9 + half) == 0.0
    assert p("a", 10**9) == 0.0  # back in time: none
    assert p("a", 10**12) == MAX_PERIOD_S  # a gap counts at most this


def _stage(scan_every=1, log_gap_ns=None, tracked=True):
    periods = Periods()
    laser = LaserPeople(None, 0.5, False)
    return LaserStage(laser, tracked, scan_every, 5.0, True, log_gap_ns, periods), periods


def test_every_nth_scan_views_per_interval_and_drawn_scans(tmp_path):
    store = get_typestore(Stores.ROS2_HUMBLE)
    msgs = [scan(store, T0 + k * 50_000_000, k) for k in range(40)]  # 20 Hz, 2 s
    place = Placement(TfBuffer())  # no TF: the laser frame is the world (with a warning)
    stage, _ = _stage(scan_every=2, log_gap_ns=500_000_000)
    with pytest.warns(UserWarning, match="no TF in the recording"):
        got = stage(msgs[:20], place)
    again = stage(msgs[20:], place)
    assert got is not None and again is not None
    assert got.n_scans == 10 and again.n_scans == 10  # every 2nd of 20, across batches
    used = [T0 + k * 50_000_000 for k in range(0, 40, 2)]
    views = got.view_t + again.view_t
    # one view per VIEW_NS of bag time; the first stands for no time, so it is not kept
    assert views == [t for t in used if (t - T0) % VIEW_NS == 0][1:]
    assert all(s == VIEW_NS / 1e9 for s in got.view_s + again.view_s)
    drawn = got.drawn_t + again.drawn_t
    assert drawn == [T0 + k * 500_000_000 for k in range(4)]  # one scan per 0.5 s
    assert all(len(p) == 181 for p in got.drawn)  # every finite range, in the world
    nothing, _ = _stage()
    assert nothing([], place) is None
    shown, _ = _stage(log_gap_ns=None)
    assert shown(msgs[:4], place).drawn_t == []  # no sink: nothing drawn
