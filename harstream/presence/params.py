"""The presence method's parameters, their defaults and what they mean.

Defaults were chosen on simulated floors (``harstream eval --worlds``, tuning seeds 1000 and up;
the README's figures come from other seeds) and checked on the independent office recordings.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from harstream.errors import ParameterError
from harstream.preprocess.reject import DEFAULT_MAX_RANGE
from harstream.presence import dwell as _dwell
from harstream.presence import rate as _rate

SIGMA = 0.5  # metres: the size of a place (a person at a desk, a table's seats together)
CELL = 0.2  # metres: grid cell side
RATE = 0.05  # person-seconds per observed second the lower bound must exceed (issue 27: 0.08
# before the dwell-share rule of presence/regions.py; 0.05 chosen on tuning seeds 1000-1001)
CREDIBLE = 0.95
MIN_OBSERVED_S = 10.0
OUTLINE = 0.25  # a region's outline: cells at this share of its peak rate
MAX_PERIOD_S = 1.0  # the most time one detection (or one view) can stand for
# position noise of each source (metres): sigma=auto never goes below it
NOISE = {"laser": 0.05, "camera": 0.15, "positions": 0.1}


@dataclass(frozen=True)
class PresenceParams:
    """Parameters of the presence method.

    Attributes:
        sigma: kernel width (m) of the rate, or ``auto``: LSCV on the dwell positions thinned to
            one per track per ``tau_s``, never below the sources' position noise or the cell.
        cell: grid cell side (m).
        rate: a cell is in a HAR when the lower credible bound of its rate (person-seconds of
            dwell per observed second) exceeds this ...
        credible: ... at this credible level ...
        min_observed_s: ... and it was observed at least this long.
        tau_s: decorrelation time: seconds of one independent look (the posterior's unit).
        outline: the region's outline is where the rate is at least this share of its peak.
        dwell_speed: m/s; slower detections are someone staying ...
        dwell_min_s: ... when it lasts this long (seconds).
        view_range: metres a sensor observes (coverage); None = the pre-processing max_range.
        max_range: pre-processing range limit (None: off), or ``auto``: each sensor's own
            reach (:mod:`harstream.presence.reach`: a laser's from its beams and range_max, a
            given detector's from where it reports people, a camera's 5 m), for coverage and
            rejection alike, unless view_range is given.
        half_life_s: bag-time half-life of everything learnt (None: no forgetting).
    """

    sigma: float | str = SIGMA
    cell: float = CELL
    rate: float = RATE
    credible: float = CREDIBLE
    min_observed_s: float = MIN_OBSERVED_S
    tau_s: float = _rate.TAU_S
    outline: float = OUTLINE
    dwell_speed: float = _dwell.SPEED
    dwell_min_s: float = _dwell.MIN_S
    view_range: float | None = None
    max_range: float | str | None = "auto"
    half_life_s: float | None = None

    def __post_init__(self) -> None:
        if self.sigma != "auto" and not _positive(self.sigma):
            raise ParameterError(f"sigma must be a number > 0 or 'auto', got {self.sigma!r}")
        for name in ("cell", "tau_s", "dwell_min_s"):
            if not _positive(getattr(self, name)):
                raise ParameterError(
                    f"{name} must be a finite number > 0, got {getattr(self, name)!r}"
                )
        if not _positive(self.dwell_speed):
            raise ParameterError(
                f"dwell_speed must be a finite number > 0, got {self.dwell_speed!r}"
            )
        if not (isinstance(self.rate, int | float) and 0.0 <= self.rate < math.inf):
            raise ParameterError(f"rate must be a number >= 0, got {self.rate!r}")
        if not 0.0 < self.credible < 1.0:
            raise ParameterError(f"credible must be in (0, 1), got {self.credible!r}")
        if not (0.0 < self.outline <= 1.0):
            raise ParameterError(f"outline must be in (0, 1], got {self.outline!r}")
        if not (math.isfinite(self.min_observed_s) and self.min_observed_s >= 0):
            raise ParameterError(f"min_observed_s must be >= 0, got {self.min_observed_s!r}")
        for name in ("view_range", "max_range", "half_life_s"):
            v = getattr(self, name)
            if name == "max_range" and v == "auto":
                continue
            if v is not None and not _positive(v):
                raise ParameterError(f"{name} must be a finite number > 0, got {v!r}")
        if self.sigma != "auto" and float(self.sigma) < self.cell / 2:
            raise ParameterError(
                f"sigma ({self.sigma:g} m) must be at least half a cell ({self.cell:g} m)"
            )

    @property
    def sensor_reach(self) -> bool:
        """Whether each sensor's reach comes from the sensor (max_range auto, no view_range)."""
        return self.max_range == "auto" and self.view_range is None

    @property
    def range_limit(self) -> float | None:
        """The pre-processing range limit when one holds for every sensor: max_range, or with
        ``auto`` the view_range given (None: no limit, or each sensor's own)."""
        if self.max_range == "auto":
            return self.view_range
        return self.max_range  # type: ignore[return-value]

    @property
    def reach(self) -> float:
        """Metres a sensor observes when not its own: view_range, else max_range, else 5 m."""
        return float(self.view_range or self.range_limit or DEFAULT_MAX_RANGE)

    @property
    def half_life_ns(self) -> int | None:
        return None if self.half_life_s is None else round(self.half_life_s * 1e9)


def _positive(v: object) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) and v > 0
