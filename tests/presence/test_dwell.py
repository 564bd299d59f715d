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


def test_a_glimpse_of_someone_still_is_dwell_and_a_pause_between_walks_transit():
    """A 3 s track that never moves (a robot driving past a desk) is someone staying, as
    sure as its speed is; the same 3 s still inside a walk is the pause of someone passing."""
    rng = np.random.default_rng(1)
    t = np.arange(0, 3, 0.1)
    glimpse, _ = _run(_track(t, rng.normal((2, 2), 0.05, (len(t), 2)), 1, 0))
    assert all(glimpse.values()) and len(glimpse) == len(t)
    walker, _ = _run(_track(t, np.column_stack([1.2 * t, np.zeros_like(t)]), 2, 0))
    assert not any(walker.values())
    clf = DwellClassifier(speed=0.3, window_s=4.0, min_s=5.0)  # noisy and slow-ish: unsure
    clf.add(
        *_track(
            t, np.column_stack([0.25 * t, np.zeros_like(t)]) + rng.normal(0, 0.3, (len(t), 2)), 3, 0
        )
    )
    w = clf.settle(None).weight
    assert 0.05 < w.mean() < 0.95


def test_a_sitter_seen_in_glimpses_is_one_run():
    """Three 2-second looks a minute apart (the track is found again where it was)."""
    t = np.concatenate([np.arange(a, a + 2, 0.1) for a in (0, 25, 50)])
    at, _ = _run(_track(t, np.tile([[4.0, 4.0]], (len(t), 1)), 7, 0))
    assert sum(at.values()) == len(t)


def _returns(rng, outlier: float = 1.5):
    """A sitter the robot looks at three times, 40 s apart, for under ``min_s`` each; each look
    begins with a false alarm ``outlier`` metres off taken into the track (its one-sided
    window then reads fast), as on given-noisy floors."""
    t = np.concatenate([np.round(np.arange(a, a + 4.8, 0.2), 1) for a in (0.0, 44.0, 88.0)])
    xy = rng.normal((3.0, 3.0), 0.05, (len(t), 2))
    xy[np.isin(t, (44.0, 88.0))] += outlier
    return t, xy


def test_a_sitter_between_two_looks_away_is_not_seen_walking():
    """A short slow run closed by a fast detection after a gap: what the track did while
    unseen is no motion seen, so it is a glimpse (weighted dwell), not the pause of a walk;
    the same run with the motion seen (no gap) stays transit."""
    t, xy = _returns(np.random.default_rng(2))
    at, _ = _run(_track(t, xy, 1, 0))
    labels = np.array([at[k] for k in range(len(t))])
    # the false alarm and the detections whose window holds it are fast (transit), the rest of
    # each look dwell: before, the middle look (44.8-48.6 s) was the pause of a walk
    settled = (t % 44.0 > 0.7) | (t < 44.0)
    assert labels[settled].all(), np.flatnonzero(settled & ~labels)
    # seen throughout: a walk in, a 4 s pause, a walk out (the thesis's passer-by)
    tt = np.round(np.arange(0, 12, 0.1), 1)
    x = np.where(tt < 4, tt, np.where(tt < 8, 4.0, tt - 4.0))
    walk, _ = _run(_track(tt, np.column_stack([x, 0 * x]), 2, 0))
    pause = (tt > 4.5) & (tt < 7.5)
    assert not any(walk[k] for k in np.flatnonzero(pause))


def test_a_hop_onto_someone_else_does_not_vote_in_a_sitters_speed():
    """Seed 428's track 162 (given-noisy), redrawn: two detections of a false alarm 1.1 m off,
    the sitter for 4.5 s at 10 Hz with 20 cm noise, a last hop 1.4 m off. Least squares over
    the window read the sitter's 4.5 s as fast or as a pause between two walks (transit); the
    hops vote in no speed, and the sitter's glimpse is dwell."""
    rng = np.random.default_rng(7)
    t = np.round(np.r_[0.0, 0.1, np.arange(1.0, 5.55, 0.1), 6.1], 1)
    xy = rng.normal((11.2, 3.9), 0.2, (len(t), 2))
    xy[:2] = [[10.9, 4.9], [11.4, 5.0]]
    xy[-1] = [10.8, 2.5]
    at, _ = _run(_track(t, xy, 1, 0))
    sitter = np.array([at[k] for k in range(2, len(t) - 1)])
    assert sitter.mean() > 0.9, sitter.mean()


def test_gaps_decide_the_same_online_as_at_once():
    """Runs at a gap are decided the same settled every 0.5-7 s as all at once (one track
    alone and several together take different paths)."""
    rng = np.random.default_rng(3)
    tracks = []
    for tid in range(3):
        t, xy = _returns(rng, outlier=float(rng.uniform(0.5, 2.0)))
        t = t + tid * 0.03 + np.repeat(rng.uniform(0, 3, 3), len(t) // 3)
        tracks.append(_track(t, xy, tid, 1000 * tid))
    tracks += _wanderers(4)
    at_once, _ = _online(DwellClassifier(), tracks, 1e6)
    for every in (0.5, 2.0, 7.0):
        online, _ = _online(DwellClassifier(), tracks, every)
        assert online == at_once, every
    assert 0 < sum(at_once.values()) < len(at_once)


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


def _reference_speeds(t: np.ndarray, xy: np.ndarray, window_s: float):
    """The module docstring's speeds, one detection at a time: the least-squares slope over
    the voting detections within window_s / 2 (3 or more, the window spanning window_s / 4),
    else over the 4 nearest in time (earlier first on ties); inf when those share one time.
    A detection votes unless it lies over OUTLIER_M off the least-squares line of its own
    window of OUTLIER_MIN or more. And their standard errors: the residual scatter (both axes,
    n - 2 degrees of freedom each, at least NOISE_FLOOR; SPARSE_SCATTER with 2 detections)
    over the root of sum (t - mean)^2."""
    from harstream.presence.speeds import NOISE_FLOOR, OUTLIER_M, OUTLIER_MIN, SPARSE_SCATTER

    half = round(window_s / 2 * NS)
    vote = np.ones(len(t), bool)
    for i in range(len(t)):
        w = np.flatnonzero(np.abs(t - t[i]) <= half)
        s = (t[w] - t[i]) / NS
        if len(w) >= OUTLIER_MIN and np.ptp(s) > 0:
            a = np.vstack([s, np.ones(len(s))]).T
            coef = np.linalg.lstsq(a, xy[w], rcond=None)[0]
            vote[i] = np.hypot(*(xy[i] - coef[1])) <= OUTLIER_M
    out, err = np.empty(len(t)), np.empty(len(t))
    for i in range(len(t)):
        near = np.abs(t - t[i]) <= half
        w = np.flatnonzero(near & vote)
        if len(w) < 3 or (t[near].max() - t[near].min()) < half / 2:
            w = np.argsort(np.abs(t - t[i]), kind="stable")[:4]
        s = (t[w] - t[i]) / NS
        if np.ptp(s) == 0:
            out[i] = err[i] = np.inf
            continue
        a = np.vstack([s, np.ones(len(s))]).T
        coef = np.linalg.lstsq(a, xy[w], rcond=None)[0]
        out[i] = np.hypot(*coef[0])
        res = xy[w] - a @ coef
        n = len(w)
        scatter = (
            max(np.sqrt((res**2).sum() / (2 * (n - 2))), NOISE_FLOOR) if n > 2 else SPARSE_SCATTER
        )
        err[i] = scatter / np.sqrt(((s - s.mean()) ** 2).sum())
    return out, err


def test_speeds_are_least_squares_slopes_over_the_window_or_the_nearest_four(rng):
    """_speeds against a direct computation, on one track with dense stretches, sparse ones,
    windows of exactly 3 detections, spans of exactly window_s / 4 and repeated times, at
    epoch-sized bag times; numpy errors raised, not hidden, outside the guarded division."""
    gaps = rng.choice([0.25, 0.5, 1.0, 3.0, 9.0, 0.0], 400, p=[0.3, 0.3, 0.2, 0.1, 0.05, 0.05])
    t = 1_700_000_000 * NS + np.cumsum(np.round(gaps * 4) * (NS // 4)).astype(np.int64)
    xy = np.cumsum(rng.normal(0, 0.2, (400, 2)), axis=0) + np.array([350.0, -80.0])
    for window_s in (4.0, 1.0):
        clf = DwellClassifier(window_s=window_s)
        with np.errstate(all="raise"):
            got, error = clf._speeds(t, xy, 0, len(t))
        want, want_error = _reference_speeds(t, xy, window_s)
        assert np.array_equal(np.isinf(got), np.isinf(want))
        fin = np.isfinite(want)
        assert np.allclose(got[fin], want[fin], rtol=1e-6, atol=1e-9)
        assert np.allclose(error[fin], want_error[fin], rtol=1e-5, atol=1e-9)
        part, part_error = clf._speeds(t, xy, 150, 170)  # a stretch: as in one pass
        assert np.allclose(part, got[150:170], rtol=1e-7, atol=1e-9)
        assert np.allclose(part_error, error[150:170], rtol=1e-4, atol=1e-9)


def test_a_detection_settles_once_a_window_of_its_future_is_known():
    """Walking at 1 m/s, 1 detection a second: at bag time 10 s the detections up to 6 s
    (10 - window_s, inclusive: its window, and the windows of those in it, which tell whether
    they vote) are settled as transit, the rest wait."""
    t = np.arange(0.0, 11.0)
    clf = DwellClassifier(window_s=4.0)
    clf.add(*_track(t, np.column_stack([t, 0 * t]), 1, 0))
    got = clf.settle(10 * NS)
    assert got.key.tolist() == list(range(7)) and not got.dwell.any()
    assert clf.n_pending == 4


def test_a_slow_run_not_yet_long_enough_waits_for_its_end():
    """Sitting for 2 s of a 5 s min_s, the track still seen: nothing of the run is settled;
    the walk before it is."""
    t = np.arange(0.0, 5.0, 0.25)  # walk at 1 m/s until 2 s, then sit
    x = np.minimum(t, 2.0)
    clf = DwellClassifier(window_s=1.0)
    clf.add(*_track(t, np.column_stack([x, 0 * x]), 1, 0))
    got = clf.settle(int(4.6 * NS))
    assert got.key.tolist() == list(range(9)) and not got.dwell.any()  # the walk, to 2.0 s
    # ended now: the 2.75 s run was not long enough, but nobody saw them leave: weighted dwell
    end = clf.settle(None)
    assert end.dwell.sum() == len(end.key) > 0 and (end.weight > 0.8).all()


def test_settling_forgets_exactly_what_no_later_speed_needs():
    """What a track keeps after settle: from the earliest of (the first detection within
    window_s before the first unsettled one, _KEEP before the first unsettled, the current
    run's first)."""
    # 1 Hz walk, 2 s window, settled to 8 s at 10 s: the window reaches back to 7 s, _KEEP
    # to 5 s -> from 5 s
    t = np.arange(0.0, 11.0)
    clf = DwellClassifier(window_s=2.0)
    clf.add(*_track(t, np.column_stack([t, 0 * t]), 1, 0))
    clf.settle(10 * NS)
    assert clf._tracks[1].t[0] == 5 * NS and clf._tracks[1].done == 4
    # 10 Hz walk settled to 6.0 s at 10 s: the window reaches back to exactly 2.1 s
    t = np.round(np.arange(0.0, 10.05, 0.1), 1)
    clf = DwellClassifier(window_s=4.0)
    clf.add(*_track(t, np.column_stack([t, 0 * t]), 1, 0))
    clf.settle(10 * NS)
    rec = clf._tracks[1]
    assert rec.t[0] == round(2.1 * NS) and rec.t[rec.done] == round(6.1 * NS)


def test_parameters_are_checked_by_name_and_zero_is_allowed_where_it_means_something():
    import pytest

    from harstream.errors import ParameterError

    DwellClassifier(speed=0.0, window_s=0.5, min_s=0.0)  # nobody slow enough; every run dwell
    for kwargs, name in (
        ({"speed": np.inf}, "speed"),
        ({"window_s": -1.0}, "window_s"),
        ({"min_s": np.nan}, "min_s"),
    ):
        with pytest.raises(ParameterError, match=f"^{name} must be a finite number >= 0, got"):
            DwellClassifier(**kwargs)
    with pytest.raises(ParameterError, match=r"^window_s must be > 0, got 0.0$"):
        DwellClassifier(window_s=0.0)


def test_exactly_the_speed_is_not_slow_and_exactly_min_s_is_dwell():
    t = np.arange(0.0, 21.0)
    walk = DwellClassifier(speed=0.5)
    walk.add(*_track(t, np.column_stack([0.5 * t, 0 * t]), 1, 0))
    assert not walk.settle(None).dwell.any()  # 0.5 m/s exactly: moving
    sit = np.arange(0.0, 5.0 + 1e-9, 0.5)  # a run of exactly min_s = 5 s, then the track ends
    clf = DwellClassifier(speed=0.3, min_s=5.0)
    clf.add(*_track(sit, np.zeros((len(sit), 2)), 1, 0))
    got = clf.settle(None)
    assert got.dwell.all() and len(got.key) == len(sit)


def test_a_track_gone_for_more_than_a_minute_is_settled_whole_and_forgotten():
    from harstream.presence.dwell import TRACK_GONE_S

    t = np.arange(0.0, 10.0)
    walk = np.column_stack([t, 0 * t])
    clf = DwellClassifier()
    clf.add(*_track(t, walk, 1, 0))
    last = int(9 * NS)
    at_limit = clf.settle(last + int(TRACK_GONE_S * NS))  # exactly a minute: still there
    assert 1 in clf._tracks and at_limit.key.tolist() == list(range(10))
    rest = clf.settle(last + int(TRACK_GONE_S * NS) + 1)
    assert len(rest.key) == 0 and clf._tracks == {}
    early = DwellClassifier()  # gone before its last detections' windows are full
    early.add(*_track(t, walk, 1, 0))
    assert early.settle(last + int(TRACK_GONE_S * NS) + 1).key.tolist() == list(range(10))


def test_the_end_of_a_track_settles_its_walk_and_its_short_stop_together():
    """Walks 4 s, then stands 4 s (shorter than min_s) until the track ends: the walk is
    transit, the stop at the track's end weighted dwell (nobody saw them walk off)."""
    t = np.arange(0.0, 8.0, 0.25)
    x = np.minimum(t, 4.0)
    clf = DwellClassifier(window_s=1.0)
    clf.add(*_track(t, np.column_stack([x, 0 * x]), 1, 0))
    got = clf.settle(None)
    assert sorted(got.key.tolist()) == list(range(len(t)))
    by_key = dict(zip(got.key.tolist(), got.dwell.tolist(), strict=True))
    assert not any(by_key[k] for k in range(len(t)) if t[k] < 3.5)
    assert all(by_key[k] for k in range(len(t)) if t[k] > 4.5)
    assert len(got.dwell) == len(got.key) == len(got.t_ns)


def test_ready_detections_with_a_wider_window():
    t = np.arange(0.0, 11.0)
    clf = DwellClassifier(window_s=6.0)
    clf.add(*_track(t, np.column_stack([t, 0 * t]), 1, 0))
    assert clf.settle(10 * NS).key.tolist() == list(range(5))  # up to 10 - 6 = 4 s


def test_speeds_of_isolated_triplets_and_of_one_instant():
    """Three detections spanning 0.75 s, alone within 2 s: under window_s / 4 = 1 s, so the
    nearest four give the speed; five detections at one instant have no speed (inf)."""
    clf = DwellClassifier(window_s=4.0)
    t = np.array([0, 250, 750, 6000, 12000, 12000, 12000, 12000, 12000], np.int64) * 10**6
    xy = np.column_stack([[0.0, 0.1, 0.3, 3.0, 5.0, 5.0, 5.0, 5.0, 5.0], np.zeros(9)])
    got, error = clf._speeds(t, xy, 0, len(t))
    want, want_error = _reference_speeds(t, xy, 4.0)
    assert np.isinf(got[4:]).all() and np.isinf(want[4:]).all() and np.isinf(error[4:]).all()
    assert np.allclose(got[:4], want[:4], rtol=1e-9)
    assert np.allclose(error[:4], want_error[:4], rtol=1e-9)
    settled = DwellClassifier(window_s=4.0)
    settled.add(np.arange(9), np.r_[[1] * 4, [2] * 5], t, xy, np.full(9, 0.1))
    s = settled.settle(None)
    assert np.isnan(s.weight[s.track == 2]).all() and not s.known[s.track == 2].any()


def test_a_pending_run_does_not_shorten_what_the_window_needs():
    """10 Hz: walking until 5 s, then standing (a run not yet min_s long). Settled to 6.0 s
    at 10 s, the track keeps from 2.1 s (a window before 6.1 s) though its run began later
    and _KEEP would allow more to go."""
    t = np.round(np.arange(0.0, 10.05, 0.1), 1)
    x = np.minimum(t, 5.0)
    clf = DwellClassifier(window_s=4.0)
    clf.add(*_track(t, np.column_stack([x, 0 * x]), 1, 0))
    clf.settle(10 * NS)
    rec = clf._tracks[1]
    assert len(rec.run) and rec.t[rec.run[0]] > round(2.1 * NS)
    assert rec.t[0] == round(2.1 * NS)


def test_tracks_settled_all_at_once_are_decided_bit_for_bit_as_one_by_one():
    """Position files are settled in one pass over every track (``_settle_fresh``): the same
    keys, order, speeds and flags as each track alone, sparse stretches and ties included."""
    kinds = set()
    for seed in range(60):
        rng = np.random.default_rng(seed)
        rows = []
        for k in range(int(rng.integers(2, 8))):
            n = int(rng.integers(1, 150))
            step = int(rng.choice([1, 4, 20]))  # 0.25 s, 1 s, 5 s apart: sparse stretches too
            t = np.sort(rng.integers(0, 400, n)) * NS // 16 * step + int(rng.integers(0, 3)) * NS
            v = rng.choice([0.0, 0.1, 0.5, 1.0], n)
            xy = np.cumsum(rng.normal(0, 1, (n, 2)) * v[:, None] * 0.25, axis=0)
            if seed % 10 == 0:  # every track walking at 3 m/s: nobody slow at all
                xy = np.column_stack([t / NS * 3.0, np.zeros(n)])
            rows += [(t[i], k * 7 + 3, xy[i, 0], xy[i, 1]) for i in range(n)]
        rows.sort(key=lambda r: r[0])
        a = np.array(rows)
        args = (np.arange(len(a)), a[:, 1].astype(np.int64), a[:, 0].astype(np.int64), a[:, 2:])
        min_s = float(rng.choice([0.0, 2.0, 5.0]))
        together, alone = DwellClassifier(min_s=min_s), DwellClassifier(min_s=min_s)
        together.add(*args, np.full(len(a), 0.5))
        alone.add(*args, np.full(len(a), 0.5))
        recs = list(together._tracks.values())
        laid = together._speeds_of(recs)
        assert laid is not None
        each = [alone._speeds(r.t, r.xy, 0, len(r.t)) for r in recs]
        assert np.array_equal(laid[0], np.concatenate([e[0] for e in each]), equal_nan=True)
        assert np.array_equal(laid[1], np.concatenate([e[1] for e in each]), equal_nan=True)
        alone._settle_fresh = dict  # type: ignore[method-assign]  # track by track
        got, want = together.settle(None), alone.settle(None)
        for name in ("key", "track", "t_ns", "xy", "seconds", "weight"):
            assert np.array_equal(getattr(got, name), getattr(want, name), equal_nan=True), (
                seed,
                name,
            )
        kinds |= set(got.dwell.tolist())
    assert kinds == {True, False}  # both dwell and transit were decided
