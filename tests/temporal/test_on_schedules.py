"""The forecasts on the simulator's weekly schedules (harstream.sim.schedule), a patrol looking
at each place a dozen times a day: two weeks fitted, the third forecast."""

from __future__ import annotations

import numpy as np

from harstream.sim.schedule import DAY, draw_schedules
from harstream.temporal.fremen import Fremen
from harstream.temporal.profile import DayProfile
from harstream.temporal.scores import auc, brier, week_before

BIN = 900 * 1_000_000_000


def _forecast(seed: int, kind: str, patrols: int = 12):
    rng = np.random.default_rng(seed)
    (s,) = draw_schedules([kind], rng, days=21)
    n = 21 * 96
    mid = s.epoch_ns + np.arange(n, dtype=np.int64) * BIN + BIN // 2
    state = (rng.random(n) < s.probability(mid)).astype(float)
    watched = np.zeros(n, bool)
    for day in range(21):
        b = day * 96 + np.arange(96)
        watched[rng.choice(b[28:84], patrols, replace=False)] = True  # 7:00-21:00
        watched[rng.choice(np.r_[b[:28], b[84:]], 2, replace=False)] = True
    train = mid < s.epoch_ns + 14 * DAY
    test = ~train & watched
    w = watched[train].astype(float)
    y = state[test]
    mean = float(state[train & watched].mean())
    base = (
        brier(np.full(len(y), mean), y),
        brier(week_before(mid[test], mid[train & watched], state[train & watched], mean), y),
    )
    got = {}
    for name, model in (("fremen", Fremen()), ("profile", DayProfile())):
        p = model.fit(mid[train], state[train], w).predict(mid[test])
        got[name] = (brier(p, y), auc(p, y))
    return got, base


def test_desks_are_forecast_better_than_both_baselines():
    wins = {"fremen": 0, "profile": 0}
    areas = []
    for seed in range(10):
        got, base = _forecast(seed, "desk")
        for name, (b, _) in got.items():
            wins[name] += b < min(base)
        areas.append(got["fremen"][1])
    assert wins["fremen"] >= 9 and wins["profile"] >= 9, wins
    assert np.mean(areas) > 0.85, areas
