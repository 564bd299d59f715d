"""Whether a laser stands still, from its own scans: ray-cast scans of a furnished room with a
person walking through it, from a robot that stands, drives, turns or stops."""

from __future__ import annotations

import types

import numpy as np
import pytest

from harstream.perception import standing as st
from harstream.perception.standing import standing
from harstream.sim import sensors as S
from harstream.sim.world import STANDING
from harstream.sources.convert import Scan, beam_angles


def _furniture(seed: int = 3) -> np.ndarray:
    """Chairs' legs (4 cm squares, four to a chair) and a few desks' edges along the walls."""
    rng = np.random.default_rng(seed)
    segs = []
    for cx, cy in rng.uniform([1, 1], [9, 7], (12, 2)):
        for dx, dy in ((-0.2, -0.2), (0.2, -0.2), (0.2, 0.2), (-0.2, 0.2)):
            x, y, h = cx + dx, cy + dy, 0.02
            segs += [[x - h, y - h, x + h, y - h], [x + h, y - h, x + h, y + h],
                     [x + h, y + h, x - h, y + h], [x - h, y + h, x - h, y - h]]  # fmt: skip
    segs += [[0.5, 7.2, 2.5, 7.2], [9.2, 1.0, 9.2, 3.0], [4.0, 0.7, 6.0, 0.7]]
    return np.array(segs, float)


ROOM = types.SimpleNamespace(
    walls=np.array([[0, 0, 10, 0], [10, 0, 10, 8], [10, 8, 0, 8], [0, 8, 0, 0]], float),
    furniture_segments=_furniture(),
)
ANGLES = beam_angles(-S.LASER_FOV / 2, S.LASER_FOV / (S.LASER_BEAMS - 1), S.LASER_BEAMS)
HZ = 10


def scans_of(poses: list[tuple[float, float, float]], seed: int = 0, frame: str = "laser"):
    """One 10 Hz scan per robot pose, a person walking across the room at 1 m/s."""
    rng = np.random.default_rng(seed)
    out = []
    for k, pose in enumerate(poses):
        walker = np.array([[2.0 + (k / HZ) % 6, 5.0]])
        r = S.laser_scan(
            ROOM, np.array(pose), walker, np.zeros(1), np.array([STANDING], np.int8), k / HZ, rng
        ).astype(np.float64)
        far = ~np.isfinite(r)
        r[far] = np.nan
        out.append(Scan(k * 1_000_000_000 // HZ, frame, ANGLES, r, far))
    return out


def still_at(n: int, x: float = 3.0) -> list[tuple[float, float, float]]:
    return [(x, 3.0, 0.3)] * n


def driving(n: int, x0: float = 3.0, speed: float = 0.3) -> list[tuple[float, float, float]]:
    return [(x0 + speed * k / HZ, 3.0, 0.3) for k in range(n)]


def test_a_standing_laser_stands_from_its_first_scan_with_someone_walking_past():
    scans = scans_of(still_at(80))
    assert standing(scans) == [0] * 80  # still since its first scan, every scan


@pytest.mark.parametrize("speed", [0.3, 1.0])
def test_a_driving_laser_never_stands(speed):
    assert set(standing(scans_of(driving(80, 2.0, speed)))) == {None}


def test_a_laser_turning_on_the_spot_never_stands():
    turning = [(3.0, 3.0, 0.3 + 0.5 * k / HZ) for k in range(80)]  # 0.5 rad/s
    assert set(standing(scans_of(turning))) == {None}


def test_a_laser_that_stops_stands_once_it_was_still_for_stand_s():
    poses = driving(40) + still_at(60, x=3.0 + 0.3 * 40 / HZ)
    got = standing(scans_of(poses))
    stood = [k for k, v in enumerate(got) if v is not None]
    assert got[:40] == [None] * 40
    first = stood[0]  # still from about the stop on (its scan a second before moved), for 2 s
    assert 40 + st.STAND_S * HZ <= first <= 40 + (st.STAND_S + st.LAG_S) * HZ + 1
    assert stood == list(range(first, 100))  # and stands from then on
    since = {got[k] for k in stood}
    assert len(since) == 1 and 40 * 1e8 <= since.pop() <= (40 + st.LAG_S * HZ + 1) * 1e8


def test_each_laser_is_judged_by_its_own_scans():
    a = scans_of(still_at(50), frame="front")
    b = scans_of(driving(50), frame="rear")
    mixed = [s for pair in zip(a, b, strict=True) for s in pair]
    got = standing(mixed)
    assert got[0::2] == [0] * 50 and set(got[1::2]) == {None}


def test_too_few_scans_or_a_changing_beam_count_never_stand():
    assert standing(scans_of(still_at(2))) == [None, None]
    assert standing(scans_of(still_at(15))) == [0] * 15  # under two lags: still compared
    assert set(standing(scans_of(driving(15, 2.0, 1.0)))) == {None}
    scans = scans_of(still_at(30))
    short = scans[10]
    scans[10] = Scan(short.t_ns, short.frame, short.angles[:-1], short.ranges[:-1])
    assert set(standing(scans)) == {None}
    assert standing([]) == []


def test_a_scan_with_no_return_is_not_still():
    scans = scans_of(still_at(40))
    s = scans[30]
    scans[30] = Scan(s.t_ns, s.frame, s.angles, np.full(len(s.ranges), np.nan))
    got = standing(scans)
    assert got[29] == 0 and got[30] is None  # and the window after it waits STAND_S again
    assert all(v is None for v in got[30 : 30 + int(st.STAND_S * HZ)])


def test_a_crawl_is_still_and_a_slow_drive_is_not():
    """2 cm/s (furniture walks 0.2 m in 10 s, as fast as a seated person's jitter) is still
    to the tracker; 10 cm/s is not."""
    assert set(standing(scans_of(driving(60, 3.0, 0.02)))) == {0}
    assert set(standing(scans_of(driving(60, 3.0, 0.1)))) == {None}
