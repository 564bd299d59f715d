"""Positions in, Human Activity Regions out: pre-processing, density filter, DBSCAN, HARs.

The batch form of the pipeline (``harstream regions``): every stage once over a whole set of
positions. Data flows one way; each stage is a function of the previous stage's output.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from harstream.clustering.dbscan import check_params, dbscan
from harstream.clustering.eps import knee_eps
from harstream.clustering.hars import Har, HarTracker
from harstream.density.bandwidth import lscv_sigma
from harstream.density.filter import check_theta, density_filter
from harstream.density.grid import GridDensity
from harstream.errors import ParameterError
from harstream.geometry.occupancy import OccupancyMap
from harstream.observation import FloatArray, IntArray, Observations
from harstream.preprocess.reject import DEFAULT_MAX_RANGE, KEPT, preprocess

FILTERED = "filtered"


@dataclass(frozen=True)
class RegionParams:
    """Parameters of the data-handling pipeline (thesis defaults).

    ``sigma`` and ``eps`` may be ``"auto"`` (LSCV; k-distance knee). ``peak_quantile`` < 1 takes
    the filter's reference peak at that quantile of the densities instead of their maximum, so
    one very busy spot cannot suppress every other region.
    """

    sigma: float | str = "auto"
    theta: float = 0.4
    eps: float | str = 1.4
    min_pts: int = 3
    max_range: float | None = DEFAULT_MAX_RANGE
    tol: float = 1e-6
    peak_quantile: float = 1.0

    def __post_init__(self) -> None:
        if self.sigma != "auto" and not (
            isinstance(self.sigma, int | float) and np.isfinite(self.sigma) and self.sigma > 0
        ):
            raise ParameterError(f"sigma must be a number > 0 or 'auto', got {self.sigma!r}")
        check_theta(self.theta)
        check_params(1.0 if self.eps == "auto" else self.eps, self.min_pts)  # type: ignore[arg-type]
        if not 0.0 < self.peak_quantile <= 1.0:
            raise ParameterError(f"peak_quantile must be in (0, 1], got {self.peak_quantile!r}")


@dataclass
class RegionsResult:
    """Everything the pipeline found, one row per input observation.

    Attributes:
        obs: the input observations, in input order.
        status: (N,) ``kept``, ``filtered`` (density below the threshold) or a rejection reason.
        density: (N,) leave-one-out density; NaN for rejected positions.
        density_bound: (N,) absolute error bound of ``density``; NaN for rejected positions.
        cluster: (N,) DBSCAN label among the kept positions; -1 when not kept or noise.
        hars: the regions, ids 1.. in cluster order.
        params: the parameters asked for.
        sigma, eps: the values used (resolved when ``auto``).
        peak: the reference peak density; threshold = theta * peak.
        seconds: wall time per stage.
    """

    obs: Observations
    status: npt.NDArray[np.str_]
    density: FloatArray
    density_bound: FloatArray
    cluster: IntArray
    hars: list[Har]
    params: RegionParams
    sigma: float
    eps: float
    peak: float
    seconds: dict[str, float] = field(default_factory=dict)

    @property
    def kept(self) -> npt.NDArray[np.bool_]:
        """(N,) positions that passed pre-processing and the density filter."""
        return np.asarray(self.status == KEPT)


def find_regions(
    obs: Observations, params: RegionParams, occupancy: OccupancyMap | None = None
) -> RegionsResult:
    """Run pre-processing, the grid density filter, DBSCAN and HAR building on ``obs``."""
    clock = _Clock()
    status = preprocess(obs, max_range=params.max_range, occupancy=occupancy)
    valid = np.flatnonzero(status == KEPT)
    pts = obs.xy[valid]
    clock.lap("preprocess")

    n = len(obs)
    density = np.full(n, np.nan)
    bound = np.full(n, np.nan)
    cluster = np.full(n, -1, dtype=np.int64)
    if len(pts) == 0:
        sigma = float(params.sigma) if params.sigma != "auto" else float("nan")
        eps = float(params.eps) if params.eps != "auto" else float("nan")
        return RegionsResult(
            obs, status, density, bound, cluster, [], params, sigma, eps, 0.0, clock.laps
        )
    sigma = lscv_sigma(pts) if params.sigma == "auto" else float(params.sigma)
    clock.lap("sigma")
    grid = GridDensity(sigma, tol=params.tol)
    grid.add(pts)
    est = grid.density(pts, exclude_self=True)
    density[valid], bound[valid] = est.values, est.bound
    clock.lap("density")

    peak = float(np.quantile(est.values, params.peak_quantile))
    keep = density_filter(est.values, params.theta, peak=peak)
    status[valid[~keep]] = FILTERED
    kept = valid[keep]
    clock.lap("filter")

    if params.eps == "auto":
        eps = knee_eps(obs.xy[kept], params.min_pts) if len(kept) > params.min_pts else 1.4
    else:
        eps = float(params.eps)
    labels = dbscan(obs.xy[kept], eps, params.min_pts).labels
    cluster[kept] = labels
    clock.lap("dbscan")
    hars, _ = HarTracker().update(obs.xy[kept], obs.t_ns[kept], labels, int(obs.t_ns.max()))
    clock.lap("hars")
    return RegionsResult(
        obs, status, density, bound, cluster, hars, params, sigma, eps, peak, clock.laps
    )


class _Clock:
    def __init__(self) -> None:
        self.laps: dict[str, float] = {}
        self._t = time.perf_counter()

    def lap(self, name: str) -> None:
        now = time.perf_counter()
        self.laps[name] = now - self._t
        self._t = now
