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

What is uncertain is what the sensors did **not** see. A HAR describes the recording (whether a
place will be busy at other times is the periodic model's question, :mod:`harstream.temporal`),
so the quantity bounded is the rate over all the time the sensors looked, ``looked_s`` seconds
(every view's seconds, summed: the recording's span for one sensor). Of it, the place was
observed for ``observed_s``: that share f = observed / looked is known, dwell and all; only the
rest, u = looked − observed, is inferred from what was seen. Its dwell, in looks of τ, is
Poisson(λ·u/τ) with λ from the posterior above: a negative binomial, taken as the Gamma of its
mean and variance (shape a·m/(m + b), rate b·m/(m + b), m = u/τ). So

    bound = dwell / looked + (1 − f) · (that Gamma's lower quantile)

which is the bound above when the place was seen for a sliver of the looking (a robot passing
by: f → 0), and the rate itself when it was watched the whole time (a fixed camera, a parked
robot: f = 1, nothing left unseen). In between, the variance shrinks by the finite-population
factor 1 − f. ``looked_s=None`` is an endless recording: the bound above.

The presence model gives ``looked_s`` for a fixed observer (position files without a robot: f = 1
on the whole extent). Moving sensors are given None: their bound is the endless one, lower than
this by about f·(rate − bound), a conservative bound on which the defaults were tuned (with
f ≈ 0.02 it moved one corridor pause of a simulated world from 0.072 to 0.080; switching it on
for robots wants a retune on the tuning worlds).

>>> round(float(lower_bound(120.0, 120.0)), 3)   # 2 minutes watched, someone there throughout
0.562
>>> round(float(lower_bound(120.0, 120.0, looked_s=3600.0)), 3)  # ... of an hour's recording
0.57
>>> round(float(lower_bound(5.0, 5.0)), 3)       # a 5 s glimpse of the same
0.034

Someone there 13 % of 12 minutes watched (ETH's tram stop: a fixed camera):

>>> round(float(lower_bound(94.0, 722.0)), 3)    # as if from looks in an endless recording
0.073
>>> round(float(lower_bound(94.0, 722.0, looked_s=7220.0)), 3)  # a tenth of 2 hours looked
0.076
>>> round(float(lower_bound(94.0, 722.0, looked_s=1444.0)), 3)  # half of 24 minutes
0.091
>>> round(float(lower_bound(94.0, 722.0, looked_s=722.0)), 3)   # all of it: the rate
0.13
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
    looked_s: float | None = None,
    tau_s: float = TAU_S,
    credible: float = 0.95,
) -> FloatArray:
    """Lower credible bound of the rate (person-seconds per observed second), elementwise,
    over ``looked_s`` seconds of looking in all (None: endless; see the module docstring)."""
    if not (np.isfinite(tau_s) and tau_s > 0):
        raise ParameterError(f"tau_s must be a finite number > 0, got {tau_s!r}")
    if not 0.0 < credible < 1.0:
        raise ParameterError(f"credible must be in (0, 1), got {credible!r}")
    if looked_s is not None and not looked_s >= 0:  # also NaN
        raise ParameterError(f"looked_s must be a number >= 0 or None, got {looked_s!r}")
    d = np.maximum(np.asarray(dwell_s, np.float64), 0.0)
    e = np.maximum(np.asarray(observed_s, np.float64), 0.0)
    d, e = np.broadcast_arrays(d, e)
    shape = PRIOR_SHAPE + d / tau_s
    rate = PRIOR_LOOKS + e / tau_s
    alpha = 1.0 - credible
    if looked_s is None or np.isinf(looked_s):
        # gammaincinv is slow, and most cells of a floor have no dwell at all: the prior's shape
        quantile = np.full(d.shape, gammaincinv(PRIOR_SHAPE, alpha))
        some = d != 0
        quantile[some] = gammaincinv(shape[some], alpha)
        return np.asarray(quantile / rate)
    looked = np.maximum(looked_s, e)  # a cell is never observed for longer than all the looking
    unseen = looked - e
    out = np.divide(d, looked, out=np.zeros(d.shape), where=looked > 0)
    part = unseen > 0
    m = unseen[part] / tau_s
    k = shape[part] * m / (m + rate[part])
    b = rate[part] * m / (m + rate[part])
    out[part] += unseen[part] / looked[part] * gammaincinv(k, alpha) / b
    return np.asarray(out)
