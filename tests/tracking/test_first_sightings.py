"""A standing laser's tracks keep their first sightings (``legs`` and ``eval-people`` report
what a track saw while tentative, once it is confirmed, as ``harstream run`` does); a moving
laser's do not; ``--online`` reports each scan's people as the tracker knew them then. The
scans come from the simulator's ray caster: a person walks across a bare room."""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest

from harstream.cli import main
from harstream.perception.leg_model import THRESHOLD, leg_classifier
from harstream.sim import sensors as S
from harstream.sim.world import WALKING
from harstream.tracking.laser import people_per_scan
from tests.perception.test_standing import ROOM as FURNISHED
from tests.tracking.test_still_legs import POSE, ROOM, as_scans, write_bag

HZ = 10


def walk_ranges(seconds=8.0, seed=4, pose=POSE, drive=0.0, room=ROOM):
    """10 Hz ranges of one person walking at 0.8 m/s across the laser's view, 2.5 m ahead
    of it; ``drive`` m/s moves the robot forward meanwhile."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(int(seconds * HZ)):
        t = k / HZ
        person = np.array([[pose[0] + 2.7, 1.0 + 0.8 * t]])
        robot = np.array([pose[0] + drive * t, pose[1], pose[2]])
        out.append(
            S.laser_scan(
                room, robot, person, np.array([math.pi / 2]), np.array([WALKING], np.int8), t, rng
            )
        )
    return out


def _people(scans, online: bool) -> list[list]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        clf = leg_classifier("real+sim")
    return [e["people"] for e in people_per_scan(scans, clf.scores, THRESHOLD, online=online)]


def test_a_standing_lasers_tracks_keep_their_first_sightings():
    scans = as_scans(walk_ranges())
    now, later = _people(scans, True), _people(scans, False)
    first_now = next(k for k, p in enumerate(now) if p)
    first_later = next(k for k, p in enumerate(later) if p)
    assert first_later <= first_now - 2  # confirmed on a later scan: the ones before, too
    assert {p[3] for ps in later for p in ps} == {p[3] for ps in now for p in ps} == {1}
    for k in range(first_now, len(now)):  # from the confirmation on, the same
        assert sorted(map(tuple, now[k])) == sorted(map(tuple, later[k]))
    for k in range(first_later, first_now):  # before it, where the laser saw the walker
        (x, y, _, _), *more = later[k]
        assert not more and abs(y - (1.0 + 0.8 * k / HZ - POSE[1])) < 0.3
        assert abs(x - (2.7 - S.LASER_OFFSET[0])) < 0.3


def test_a_moving_lasers_tracks_do_not():
    """(In a furnished room: driven along bare walls, a laser sees what it saw standing.)"""
    scans = as_scans(walk_ranges(drive=0.3, room=FURNISHED))
    now = _people(scans, True)
    assert sum(map(len, now)) > 10  # people were reported ...
    assert now == _people(scans, False)  # ... from their confirmation on only


@pytest.mark.parametrize("frame", [[], ["--laser-frame"]])
def test_legs_reports_first_sightings_unless_online(tmp_path, capsys, frame):
    """Through main(): the robot stands (TF) and its laser too: in the world frame as in the
    laser's, the default lists more people than --online, and every one --online lists."""
    bag = write_bag(tmp_path / "walk.bag", walk_ranges())
    got = {}
    for online in ([], ["--online"]):
        assert main(["legs", str(bag), "--json", *frame, *online]) == 0
        got[bool(online)] = json.loads(capsys.readouterr().out)
    n = {k: sum(len(e["people"]) for e in v) for k, v in got.items()}
    assert n[False] > n[True] > 0
    for a, b in zip(got[True], got[False], strict=True):
        assert {tuple(p) for p in a["people"]} <= {tuple(p) for p in b["people"]}
