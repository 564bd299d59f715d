"""The logistic alternative: day and week harmonics of the log-odds, observed bins only."""

from __future__ import annotations

import numpy as np
import pytest

from harstream.errors import ParameterError
from harstream.temporal.fremen import Fremen
from harstream.temporal.glm import HarmonicLogit
from harstream.temporal.scores import auc, brier
from tests.temporal.test_fremen import MONDAY, NS, _desk


def test_a_sparse_patrol_is_forecast_better_than_the_mean_and_than_fremen():
    """Six looks a day, two weeks fitted, the third forecast: log-odds make "weekday" and
    "daytime" one term each, where FreMEn's sum needs more components than 112 bins bear."""
    got = []
    for seed in range(5):
        mid, state, watched = _desk(seed, patrols=6)
        train = mid < MONDAY + 14 * 86_400 * NS
        test = ~train & watched
        w = watched[train].astype(float)
        p = HarmonicLogit().fit(mid[train], state[train], w).predict(mid[test])
        f = Fremen().fit(mid[train], state[train], w).predict(mid[test])
        mean = np.full(test.sum(), state[train & watched].mean())
        got.append((brier(p, state[test]), brier(f, state[test]), brier(mean, state[test])))
        assert got[-1][0] < got[-1][2], (seed, got[-1])
        assert auc(p, state[test]) > 0.75, seed
    logit, fremen, _ = np.mean(got, axis=0)
    assert logit < fremen


def test_nothing_observed_and_bad_parameters():
    t = np.arange(10, dtype=np.int64) * 900 * NS
    model = HarmonicLogit().fit(t, np.ones(10), np.zeros(10))
    assert np.allclose(model.predict(t[:2]), 0.5)
    for bad in ({"day_k": -1}, {"week_k": 0.5}, {"ridge": 0.0}):
        with pytest.raises(ParameterError):
            HarmonicLogit(**bad)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="one length"):
        model.fit(t, np.ones(9), np.ones(10))
