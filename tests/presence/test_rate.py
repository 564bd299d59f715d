"""The Gamma-Poisson lower bound of the rate."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import gamma

from harstream.errors import ParameterError
from harstream.presence.rate import PRIOR_LOOKS, PRIOR_SHAPE, lower_bound


def test_bound_is_the_posterior_quantile():
    d, e, tau = 90.0, 300.0, 10.0
    expected = gamma.ppf(0.05, PRIOR_SHAPE + d / tau, scale=1.0 / (PRIOR_LOOKS + e / tau))
    assert lower_bound(d, e, tau_s=tau, credible=0.95) == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize("rate", [0.1, 0.3, 0.8, 1.0])
def test_bound_grows_with_observed_time_at_a_fixed_rate(rate):
    """A cell seen for 5 s cannot outvote one seen for an hour."""
    observed = np.geomspace(5.0, 3600.0, 60)
    low = lower_bound(rate * observed, observed)
    assert np.all(np.diff(low) > 0)
    assert low[0] < 0.05 and 0.7 * rate < low[-1] < rate
    assert np.all(low < rate)


def test_nobody_seen_bound_falls_towards_zero_and_more_credibility_is_lower():
    observed = np.array([10.0, 100.0, 1000.0])
    assert np.all(np.diff(lower_bound(0.0, observed)) < 0)
    assert lower_bound(50.0, 100.0, credible=0.99) < lower_bound(50.0, 100.0, credible=0.9)


def test_bad_parameters():
    with pytest.raises(ParameterError, match="tau_s"):
        lower_bound(1.0, 1.0, tau_s=0.0)
    with pytest.raises(ParameterError, match="credible"):
        lower_bound(1.0, 1.0, credible=1.0)


def test_the_bound_at_short_times_and_the_edges_of_its_parameters():
    """A cell seen for 0.4 s with 0.3 person-s, tau_s = 0.5 (a valid value below 1 s); a
    credible level of 0 is refused like 1; negative inputs count as 0."""
    d, e, tau = 0.3, 0.4, 0.5
    want = gamma.ppf(0.1, PRIOR_SHAPE + d / tau, scale=1.0 / (PRIOR_LOOKS + e / tau))
    assert lower_bound(d, e, tau_s=tau, credible=0.9) == pytest.approx(want, rel=1e-9)
    assert lower_bound([-1.0], [-2.0]).tolist() == lower_bound([0.0], [0.0]).tolist()
    with pytest.raises(ParameterError, match=r"^credible must be in \(0, 1\), got 0.0$"):
        lower_bound(1.0, 1.0, credible=0.0)
    with pytest.raises(ParameterError, match=r"^tau_s must be a finite number > 0, got inf$"):
        lower_bound(1.0, 1.0, tau_s=float("inf"))


# ---------------------------------------------------------------- the seconds looked in all
def test_an_endless_recording_is_the_bound_without_looked_seconds():
    d, e = np.array([0.0, 5.0, 90.0, 300.0]), np.array([0.0, 5.0, 300.0, 300.0])
    assert lower_bound(d, e, looked_s=float("inf")).tolist() == lower_bound(d, e).tolist()


def test_a_place_watched_all_the_time_looked_has_its_rate_as_the_bound():
    """A fixed camera's 12 minutes: nothing unseen, nothing to infer (ETH's tram stop: 13 %
    of 722 s, whose endless bound is 0.073 < 0.08)."""
    d = np.array([0.0, 94.0, 5.0, 600.0])
    e = np.array([722.0, 722.0, 722.0, 722.0])
    assert lower_bound(d, e, looked_s=722.0).tolist() == (d / 722.0).tolist()
    assert lower_bound(94.0, 722.0) < 0.08 < lower_bound(94.0, 722.0, looked_s=722.0)


def test_the_unseen_share_is_the_gamma_of_the_negative_binomials_mean_and_variance():
    d, e, looked, tau = 60.0, 200.0, 900.0, 10.0
    a, b = PRIOR_SHAPE + d / tau, PRIOR_LOOKS + e / tau
    m = (looked - e) / tau
    mean, var = a / b, a / b**2 + a / (b * m)  # Poisson(lambda m) / m, lambda ~ Gamma(a, b)
    q = gamma.ppf(0.05, mean**2 / var, scale=var / mean)
    want = d / looked + (looked - e) / looked * q
    got = lower_bound(d, e, looked_s=looked, tau_s=tau, credible=0.95)
    assert got == pytest.approx(want, rel=1e-9)


@pytest.mark.parametrize("rate", [0.05, 0.13, 0.6])
def test_the_more_unseen_the_lower_the_bound_down_to_the_endless_one(rate):
    e = 722.0
    looked = np.geomspace(e, 1e9, 40)
    low = np.array([float(lower_bound(rate * e, e, looked_s=s)) for s in looked])
    endless = float(lower_bound(rate * e, e))
    assert low[0] == pytest.approx(rate) and np.all(np.diff(low) < 0)
    assert low[-1] == pytest.approx(endless, rel=1e-4) and np.all(low > endless)


def test_looked_seconds_below_the_observed_count_as_the_observed_and_bad_ones_are_refused():
    assert lower_bound(30.0, 100.0, looked_s=50.0) == pytest.approx(0.3)
    assert lower_bound(0.0, 0.0, looked_s=0.0) == 0.0
    for bad in (-1.0, float("nan")):
        with pytest.raises(ParameterError, match="looked_s must be a number >= 0 or None"):
            lower_bound(1.0, 1.0, looked_s=bad)
