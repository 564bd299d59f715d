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
