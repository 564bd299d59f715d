"""The presence parameters' bounds, at and just past each limit (mutation survivors)."""

from __future__ import annotations

import math

import pytest

from harstream.errors import ParameterError
from harstream.presence.params import PresenceParams

OK = [
    {"rate": 0.0},
    {"rate": 5},
    {"credible": 0.5},
    {"outline": 1.0},
    {"outline": 1e-9},
    {"min_observed_s": 0.0},
    {"min_observed_s": 0.5},
    {"sigma": 0.1, "cell": 0.2},  # exactly half a cell
    {"view_range": 0.5},
    {"max_range": 1e-3},
    {"half_life_s": 3600.0},
    {"dwell_speed": 1e-6},
]
BAD = [
    ({"rate": -0.1}, "rate must be a number >= 0"),
    ({"rate": math.inf}, "rate must be"),
    ({"rate": "high"}, "rate must be"),
    ({"credible": 0.0}, "credible must be in"),
    ({"credible": 1.0}, "credible must be in"),
    ({"credible": 1.5}, "credible must be in"),
    ({"outline": 0.0}, "outline must be in"),
    ({"outline": 1.5}, "outline must be in"),
    ({"min_observed_s": -1.0}, "min_observed_s must be"),
    ({"min_observed_s": math.nan}, "min_observed_s must be"),
    ({"sigma": 0.099, "cell": 0.2}, "at least half a cell"),
    ({"view_range": 0.0}, "view_range must be"),
    ({"max_range": math.inf}, "max_range must be"),
    ({"half_life_s": -1.0}, "half_life_s must be"),
    ({"dwell_speed": True}, "dwell_speed must be"),
    ({"cell": math.nan}, "cell must be"),
    ({"tau_s": "2"}, "tau_s must be"),
    ({"dwell_min_s": 0}, "dwell_min_s must be"),
]


@pytest.mark.parametrize("kw", OK, ids=str)
def test_values_at_the_limits_are_accepted(kw):
    PresenceParams(**kw)


@pytest.mark.parametrize(("kw", "message"), BAD, ids=[str(k) for k, _ in BAD])
def test_values_past_the_limits_are_one_clear_error(kw, message):
    with pytest.raises(ParameterError, match=message):
        PresenceParams(**kw)
