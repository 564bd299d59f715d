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


class _Untrimmed(DwellClassifier):
    """The reference: the same classifier with every detection kept."""

    def _trim(self, rec) -> None:
        pass


def _wanderers(seed: int, n_tracks: int = 4, n: int = 400):
    """Tracks that sit, stroll and walk in turn, sampled at 2-10 Hz with gaps (sparse
    stretches take the nearest-detections speed)."""
    rng = np.random.default_rng(seed)
    out, key = [], 0
    for tid in range(n_tracks):
        dt = rng.choice([0.1, 0.25, 0.5, 3.0], n, p=[0.4, 0.3, 0.25, 0.05])
        t = 1.0 + tid * 0.05 + np.cumsum(dt)
        speed = np.repeat(rng.choice([0.0, 0.15, 0.5, 1.2], n // 40 + 1), 40)[:n]
        heading = rng.uniform(0, 2 * np.pi, n // 40 + 1).repeat(40)[:n]
        step = (speed * dt)[:, None] * np.column_stack([np.cos(heading), np.sin(heading)])
        xy = np.cumsum(step, axis=0) + rng.normal(0, 0.03, (n, 2))
        out.append(_track(t, xy, tid, key))
        key += n
    return out


def _online(clf: DwellClassifier, tracks, every_s: float) -> tuple[dict[int, bool], int]:
    """Detections added in bag-time order, settled every ``every_s``; labels by key and the
    most detections any track held at once."""
    rows = sorted(
        (t, k, tid, x, y, s)
        for keys, tids, ts, xy, secs in tracks
        for k, tid, t, (x, y), s in zip(keys, tids, ts, xy.tolist(), secs, strict=True)
    )
    labels: dict[int, bool] = {}
    held, start = 0, 0
    next_settle = rows[0][0] + int(every_s * NS)
    for i, row in enumerate([*rows, None]):
        if row is not None and row[0] < next_settle:
            continue
        batch = rows[start:i]
        start = i
        if batch:
            t, k, tid, x, y, s = (np.array(c) for c in zip(*batch, strict=True))
            clf.add(k, tid, t, np.column_stack([x, y]), s)
        got = clf.settle(next_settle if row is not None else None)
        labels.update(zip(got.key.tolist(), got.dwell.tolist(), strict=True))
        held = max([held, *(len(r.t) for r in clf._tracks.values())])
        next_settle += int(every_s * NS)
    return labels, held


def test_forgetting_settled_detections_changes_no_label_and_bounds_memory():
    for seed, every in ((0, 0.5), (1, 2.0), (2, 7.0)):
        tracks = _wanderers(seed)
        trimmed, held = _online(DwellClassifier(), tracks, every)
        reference, held_all = _online(_Untrimmed(), tracks, every)
        assert len(trimmed) == len(reference) == 4 * 400
        assert trimmed == reference, seed
        assert 0 < sum(trimmed.values()) < len(trimmed)  # both kinds occur
        assert held < 200 < held_all, (seed, held, held_all)  # what a track keeps is bounded


def test_nothing_settled_is_empty_arrays_of_the_right_kinds():
    from harstream.presence.dwell import Settled

    e = DwellClassifier().settle(None)
    for s in (e, Settled.empty()):
        assert len(s.key) == len(s.track) == len(s.t_ns) == len(s.seconds) == 0
        assert s.key.dtype == s.track.dtype == s.t_ns.dtype == np.int64
        assert s.xy.shape == (0, 2) and s.dwell.dtype == np.bool_
