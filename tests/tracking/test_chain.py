"""Track chaining: nearest neighbour within a gate that grows with the time between detections."""

from __future__ import annotations

import numpy as np
import pytest

from harstream.errors import ParameterError
from harstream.tracking.chain import TrackChainer, chain_tracks

NS = 1_000_000_000


def test_two_walkers_crossing_keep_their_tracks():
    t = np.arange(0, 10, 0.2)
    a = np.column_stack([t * 1.0, np.full_like(t, 0.0)])  # east at 1 m/s, y = 0
    b = np.column_stack([10 - t * 1.0, np.full_like(t, 1.0)])  # west at 1 m/s, y = 1
    ts = (np.r_[t, t] * NS).round().astype(np.int64)
    ids = chain_tracks(ts, np.vstack([a, b]))
    assert len(set(ids[: len(t)].tolist())) == 1 and len(set(ids[len(t) :].tolist())) == 1
    assert ids[0] != ids[-1]


def test_a_gap_ends_a_walking_track_but_a_still_person_is_found_again():
    chain = TrackChainer()
    first = chain.update(0, np.array([[0.0, 0.0], [5.0, 5.0]]))
    # 30 s later: someone at the first spot again (within the still gate), someone 2 m away
    later = chain.update(30 * NS, np.array([[0.1, 0.0], [7.0, 5.0]]))
    assert later[0] == first[0] and later[1] not in first.tolist()
    # beyond the still gap nobody is the same track
    assert chain.update(200 * NS, np.array([[0.1, 0.0]]))[0] not in (
        first.tolist() + later.tolist()
    )


def test_the_gate_grows_with_the_time_between_detections():
    chain = TrackChainer(gate=0.4, max_speed=2.5)
    a = chain.update(0, np.array([[0.0, 0.0]]))
    assert chain.update(NS // 10, np.array([[0.5, 0.0]]))[0] == a[0]  # seen once: 0.4 + 0.15 m
    assert chain.update(2 * NS // 10, np.array([[1.1, 0.0]]))[0] == a[0]  # then 0.4 + 0.25 m
    b = chain.update(3 * NS // 10, np.array([[2.5, 0.0]]))  # 1.4 m in 0.1 s: someone else
    assert b[0] != a[0]


def test_a_detection_seen_once_lends_its_track_only_within_a_brisk_walk():
    """A false alarm, then 1.5 s later someone coming into view 3 m from it: not its track
    (0.4 + 1.5 m/s x 1.5 s = 2.65 m); the same jump from a track seen twice is taken (2.5 m/s)."""
    chain = TrackChainer()
    ghost = chain.update(0, np.array([[0.0, 0.0]]))
    assert chain.update(3 * NS // 2, np.array([[3.0, 0.0]]))[0] != ghost[0]
    walker = TrackChainer()
    w = walker.update(0, np.array([[0.0, 0.0]]))
    walker.update(NS // 10, np.array([[0.1, 0.0]]))
    assert walker.update(NS // 10 + 3 * NS // 2, np.array([[3.1, 0.0]]))[0] == w[0]
    with pytest.raises(ParameterError, match="max_speed"):
        TrackChainer(max_speed=0.0)


def test_input_order_is_kept_and_bad_parameters_refused():
    t = np.array([2, 0, 1, 0]) * NS // 5
    xy = np.array([[0.2, 0], [0.0, 0], [0.1, 0], [5.0, 5.0]])
    ids = chain_tracks(t, xy)
    assert ids[0] == ids[1] == ids[2] != ids[3]
    with pytest.raises(ParameterError, match="gate"):
        TrackChainer(gate=0.0)


def test_the_gate_covers_a_noisy_detector_on_someone_still():
    """20 cm of noise at 10 Hz (given-noisy floors): the third detection of someone sitting
    still joins the track (with a 0.4 m gate 87 % did: the rest started new tracks on them)."""
    rng = np.random.default_rng(5)
    joined = 0
    for _ in range(2000):
        chain = TrackChainer()
        xy = rng.normal((2.0, 3.0), 0.2, (3, 2))
        ids = [int(chain.update(k * NS // 10, xy[k : k + 1])[0]) for k in range(3)]
        joined += ids[2] == ids[1]
    assert joined / 2000 > 0.98, joined
