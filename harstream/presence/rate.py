"""How often someone stays at a place while the robot looks: a rate with a Gamma–Poisson bound.

Over the time a place was observed (``observed_s`` seconds of coverage), someone dwelt there for
``dwell_s`` person-seconds: the rate λ = dwell / observed is person-seconds per observed second
(the mean number of people staying within about σ of the place while it was watched).

Seconds of one stay are not independent evidence: someone sitting for two minutes is one sitting,
not 120. So the evidence is counted in units of a decorrelation time τ: n = dwell / τ episodes over
an exposure of e = observed / τ, with a Poisson likelihood and a Gamma(a₀, b₀) prior (a₀ = 0.5:
Jeffreys' shape; b₀ = 1: one τ of pseudo-observation, so that a cell glimpsed for a moment has a
proper posterior). The posterior is Gamma(a₀ + n, b₀ + e); its lower credible bound at level
``credible`` is what a HAR must exceed. A cell seen for 5 s cannot outvote one seen for an hour:
the bound of a short look stays near zero however busy it was.

>>> round(float(lower_bound(120.0, 120.0)), 3)   # 2 minutes watched, someone there throughout
0.562
>>> round(float(lower_bound(5.0, 5.0)), 3)       # a 5 s glimpse of the same
0.034
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from scipy.special import gammaincinv

from harstream.errors import ParameterError
from harstream.observation import FloatArray

TAU_S = 10.0  # seconds: one independent look at a place
PRIOR_SHAPE = 0.5
PRIOR_LOOKS = 1.0


def lower_bound(
    dwell_s: npt.ArrayLike,
    observed_s: npt.ArrayLike,
    *,
    tau_s: float = TAU_S,
    credible: float = 0.95,
) -> FloatArray:
    """Lower credible bound of the rate (person-seconds per observed second), elementwise."""
    if not (np.isfinite(tau_s) and tau_s > 0):
        raise ParameterError(f"tau_s must be a finite number > 0, got {tau_s!r}")
    if not 0.0 < credible < 1.0:
        raise ParameterError(f"credible must be in (0, 1), got {credible!r}")
    d = np.maximum(np.asarray(dwell_s, np.float64), 0.0)
    e = np.maximum(np.asarray(observed_s, np.float64), 0.0)
    rate = PRIOR_LOOKS + e / tau_s
    # gammaincinv is slow, and most cells of a floor have no dwell at all: the prior's shape
    quantile = np.full(d.shape, gammaincinv(PRIOR_SHAPE, 1.0 - credible))
    some = d != 0
    quantile[some] = gammaincinv(PRIOR_SHAPE + d[some] / tau_s, 1.0 - credible)
    return np.asarray(quantile / rate)
