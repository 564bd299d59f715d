"""The thesis method as a streaming stage: Algorithm 1 + 2 over every valid position so far.

Each update adds the new valid positions to the grid density (O(1) each), takes every valid
position's leave-one-out density, keeps those above theta times the peak, clusters them with
DBSCAN and matches the clusters to the previous HARs. ``sigma=auto`` is chosen once, by LSCV on
the valid positions of the first update that has ``MIN_AUTO_SIGMA`` of them. Exactly as before
the presence method existed (``--method thesis``).
"""

from __future__ import annotations

import numpy as np

from harstream.clustering.dbscan import dbscan
from harstream.clustering.eps import knee_eps
from harstream.clustering.hars import Har, HarEvent, HarTracker, RegionUpdate
from harstream.density.bandwidth import lscv_sigma
from harstream.density.filter import density_filter
from harstream.density.grid import GridDensity
from harstream.engine.regions import FILTERED, RegionParams, RegionsResult
from harstream.geometry.raster import Heatmap
from harstream.observation import FloatArray, IntArray, Observations
from harstream.preprocess.reject import KEPT
from harstream.presence.coverage import View

MIN_AUTO_SIGMA = 30  # positions needed before sigma=auto is chosen (LSCV)
HEATMAP_CELLS = 120  # longest side of the density heatmap, in cells


class ThesisStream:
    """Density filter + DBSCAN over the valid positions seen so far (see the module).

    Args:
        params: the thesis's parameters.
        heatmap: compute the density heatmap at each update (for the evidence).
    """

    wants_views = False

    def __init__(self, params: RegionParams, heatmap: bool = False) -> None:
        self.params = params
        self.heatmap = heatmap
        self.tracker = HarTracker()
        self.grid: GridDensity | None = None
        self.sigma = float("nan")
        self.eps = float("nan")
        self.peak = 0.0
        self._rows = np.zeros(0, np.int64)  # store rows of the valid positions, in order
        self._xy = np.zeros((0, 2))
        self._t = np.zeros(0, np.int64)
        self._gridded = 0
        self._density = np.zeros(0)
        self._cluster = np.zeros(0, np.int64)
        self._filtered = np.zeros(0, bool)
        self._hars: list[Har] = []

    def detect(
        self,
        source: str,
        rows: IntArray,
        t_ns: IntArray,
        xy: FloatArray,
        seconds: FloatArray,
        known: IntArray | None = None,
    ) -> None:
        """New valid positions (store rows, bag times, map-frame metres; track ids play no
        part in the thesis method)."""
        self._rows = np.r_[self._rows, rows]
        self._xy = np.vstack([self._xy, xy])
        self._t = np.r_[self._t, t_ns]

    def observe(self, views: list[View], seconds: FloatArray, t_ns: IntArray) -> None:
        """Views play no part in the thesis method."""

    def update(self, t_ns: int, final: bool = False) -> RegionUpdate:
        """Filter every valid position by density and cluster the kept ones (at bag time t)."""
        p = self.params
        n = len(self._rows)
        if self.grid is None and n >= (MIN_AUTO_SIGMA if p.sigma == "auto" else 1):
            self.sigma = lscv_sigma(self._xy) if p.sigma == "auto" else float(p.sigma)
            self.grid = GridDensity(self.sigma, tol=p.tol)
        events: list[HarEvent] = []
        heat: dict[str, Heatmap] = {}
        density = np.full(n, np.nan)
        cluster = np.full(n, -1, np.int64)
        filtered = np.zeros(n, bool)
        n_kept = 0
        hars = self._hars
        if self.grid is not None and n:
            if n > self._gridded:
                self.grid.add(self._xy[self._gridded :])
            self._gridded = n
            est = self.grid.density(self._xy, exclude_self=True)
            density = est.values
            self.peak = float(np.quantile(density, p.peak_quantile))
            kept = density_filter(density, p.theta, peak=self.peak)
            filtered, n_kept = ~kept, int(kept.sum())
            pts = self._xy[kept]
            if p.eps == "auto":
                self.eps = knee_eps(pts, p.min_pts) if len(pts) > p.min_pts else 1.4
            else:
                self.eps = float(p.eps)
            labels = dbscan(pts, self.eps, p.min_pts).labels
            cluster[kept] = labels
            hars, events = self.tracker.update(pts, self._t[kept], labels, t_ns)
            if self.heatmap:
                h = self._heatmap()
                if h is not None:
                    heat["density"] = h
        self._density, self._cluster, self._filtered, self._hars = density, cluster, filtered, hars
        status = np.where(filtered, FILTERED, KEPT)
        return RegionUpdate(t_ns, hars, events, self._rows.copy(), status, n_kept, n, heat)

    def _heatmap(self) -> Heatmap | None:
        assert self.grid is not None
        xy = self._xy
        if len(xy) == 0 or self.peak <= 0:
            return None
        pad = 3 * self.sigma
        lo, hi = xy.min(axis=0) - pad, xy.max(axis=0) + pad
        cell = max(self.sigma / 2, float((hi - lo).max()) / HEATMAP_CELLS)
        w, h = (np.ceil((hi - lo) / cell).astype(int) + 1).tolist()
        gx = lo[0] + (np.arange(w) + 0.5) * cell
        gy = lo[1] + (np.arange(h) + 0.5) * cell
        q = np.column_stack([np.tile(gx, h), np.repeat(gy, w)])
        values = self.grid.density(q).values.reshape(h, w) / self.peak
        return Heatmap(values.astype(np.float32), (float(lo[0]), float(lo[1])), cell, "of peak")

    def result(self, obs: Observations, status: np.ndarray) -> RegionsResult:
        """The final state, one row per position (rejected ones keep their reason)."""
        n = len(obs)
        out_status = status.astype("<U12")
        density = np.full(n, np.nan)
        cluster = np.full(n, -1, np.int64)
        rows = self._rows
        density[rows] = self._density
        cluster[rows] = self._cluster
        out_status[rows[self._filtered]] = FILTERED
        return RegionsResult(
            obs,
            out_status,
            density,
            np.full(n, np.nan),
            cluster,
            self._hars,
            self.params,
            self.sigma,
            self.eps,
            self.peak,
            {},
        )
