"""Dwell vs transit on tracked detections."""

from __future__ import annotations

import numpy as np

from harstream.presence.dwell import DwellClassifier

NS = 1_000_000_000


def _track(t: np.ndarray, xy: np.ndarray, tid: int, first_key: int):
    n = len(t)
    return (
        np.arange(first_key, first_key + n),
        np.full(n, tid),
        (t * NS).round().astype(np.int64),
        xy,
        np.full(n, 0.1),
    )


def _run(*tracks, online_at=None):
    clf = DwellClassifier(speed=0.3, window_s=4.0, min_s=5.0)
    for tr in tracks:
        clf.add(*tr)
    parts = []
    if online_at is not None:
        parts.append(clf.settle(int(online_at * NS)))
    parts.append(clf.settle(None))
    key = np.concatenate([p.key for p in parts])
    dwell = np.concatenate([p.dwell for p in parts])
    return dict(zip(key.tolist(), dwell.tolist(), strict=True)), parts


def test_a_sitter_dwells_and_a_walker_passes_online_as_at_once():
    rng = np.random.default_rng(0)
    t = np.arange(0, 30, 0.5)  # a camera at 2 Hz: 20 cm jitter
    sitter = _track(t, rng.normal((3, 3), 0.2, (len(t), 2)), 1, 0)
    walker = _track(t, np.column_stack([1.1 * t, np.zeros_like(t)]), 2, 1000)
    at_once, _ = _run(sitter, walker)
    online, parts = _run(sitter, walker, online_at=15.0)
    assert at_once == online
    assert len(parts[0].key) > 0 and len(parts[0].key) < 2 * len(t)  # some wait for their future
    assert all(at_once[k] for k in range(len(t)))
    assert not any(at_once[1000 + k] for k in range(len(t)))


def test_a_short_stop_is_transit_and_a_long_one_dwell():
    t = np.arange(0, 40, 0.1)
    x = np.where(t < 10, t, np.where(t < 13, 10.0, np.where(t < 20, 10 + (t - 13), 17.0)))
    at, _ = _run(_track(t, np.column_stack([x, np.zeros_like(t)]), 1, 0))
    flags = np.array([at[k] for k in range(len(t))])
    assert not flags[(t > 10.5) & (t < 12.5)].any()  # a 3 s stop: transit
    assert flags[t > 21].all()  # 20 s still: dwell
    assert not flags[t < 9].any()


def test_a_sitter_seen_in_glimpses_is_one_run():
    """Three 2-second looks a minute apart (the track is found again where it was)."""
    t = np.concatenate([np.arange(a, a + 2, 0.1) for a in (0, 25, 50)])
    at, _ = _run(_track(t, np.tile([[4.0, 4.0]], (len(t), 1)), 7, 0))
    assert sum(at.values()) == len(t)
