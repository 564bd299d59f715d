"""The presence method as a stage: what the robot looked at, who stayed there, and the regions.

``observe`` takes what each sensor message looked at (coverage), ``detect`` the valid people
positions with the seconds each stands for; detections are chained into tracks per source and
settled into dwell or transit (:mod:`harstream.presence.dwell`). ``update`` settles what it can,
smooths the grids into the rate field, finds the regions and keeps their ids stable. Everything
it holds is a sparse grid (bounded by occupied tiles), the live tracks and the detections of the
last few seconds; the grids merge by addition and decay with a half-life.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import numpy.typing as npt

from harstream.clustering.hars import Har, HarTracker, RegionUpdate
from harstream.density.bandwidth import lscv_sigma
from harstream.errors import HarstreamError
from harstream.geometry.occupancy import OccupancyMap
from harstream.geometry.polygon import area, centroid
from harstream.geometry.raster import Heatmap, from_cells
from harstream.observation import FloatArray, IntArray, Observations
from harstream.presence.coverage import DISC_RAYS, Coverage, View, footprints
from harstream.presence.dwell import WINDOW_S, DwellClassifier, Settled
from harstream.presence.fov import MIN_SEEN, FieldOfView, rays_in_view
from harstream.presence.params import NOISE, PresenceParams
from harstream.presence.reach import DetectorReach
from harstream.presence.regions import Field, outline, passes, regions, smooth
from harstream.presence.result import DWELL, TRANSIT, UNKNOWN, CellTable, PresenceResult, cell_key
from harstream.presence.tiles import TileGrid
from harstream.temporal.cells import CellBins
from harstream.temporal.forecast import PlaceForecast, forecast_place
from harstream.tracking.chain import TrackChainer

NS = 1_000_000_000
ID_FORGET_NS = 3600 * NS  # a track id not seen for an hour of bag time is a new track after
MIN_AUTO_SIGMA = 30  # thinned dwell positions needed before sigma=auto is chosen
DISC_VIEW_NS = 500_000_000  # given positions: messages this close share one view
RATES_LAG_S = 60  # a drawing run gets a bin's rates this long after it ended


class PresenceModel:
    """Coverage, dwell and transit grids, tracks and HARs (see the module docstring).

    Args:
        params: the presence method's parameters.
        heatmap: build the coverage, rate and dwell heatmaps at each update.
    """

    wants_views = True

    def __init__(self, params: PresenceParams, heatmap: bool = False) -> None:
        self.params = params
        self.heatmap = heatmap
        cell, hl = params.cell, params.half_life_ns
        self.bins = CellBins(cell)  # when: observed and dwell seconds per cell per 15 min
        self.coverage = Coverage(TileGrid(cell, half_life_ns=hl), bins=self.bins)
        self.dwell = TileGrid(cell, half_life_ns=hl)
        self.transit = TileGrid(cell, half_life_ns=hl)
        self.count = TileGrid(cell, half_life_ns=hl)  # dwell detections
        self.first = TileGrid(cell, reduce="min")  # first and last dwell, per cell
        self.last = TileGrid(cell, reduce="max")
        self.motion = DwellClassifier(params.dwell_speed, WINDOW_S, params.dwell_min_s)
        self.tracker = HarTracker()
        self.sigma = math.nan if params.sigma == "auto" else float(params.sigma)
        self.sigma_note = "given" if params.sigma != "auto" else "auto: not chosen yet"
        self.sources: set[str] = set()
        self.field: Field | None = None
        self.observer = "sensors"
        self.fov = FieldOfView()
        self.detector_reach = DetectorReach()  # a given detector's, when the sensor says
        self._sectors: npt.NDArray[np.bool_] | None = None
        self._chains: dict[str, TrackChainer] = {}
        # the run's track id of each (source, chained or given, id there), with the bag time
        # it was last seen; ids not seen for ID_FORGET_NS are let go (a watch of weeks)
        self._ids: dict[tuple[str, str, int], list[int]] = {}
        self._next_id = 1
        self._thin_t: dict[int, int] = {}
        self._thin_xy: list[tuple[float, float]] = []
        self.keep_thinned = False  # a run merged later (batch): LSCV is done on the merge
        self._regions: list[IntArray] = []
        self._hars: list[Har] = []
        self._n_valid = 0
        self._n_dwell = 0
        self._rates_bin = -1  # the last time bin a drawing run was given each HAR's fit up to

    # ------------------------------------------------------------------------- learn
    def observe(self, views: list[View], seconds: FloatArray, t_ns: IntArray) -> None:
        """Each view (a polygon or a union of them, map-frame metres) was looked at for its
        seconds, at its bag time."""
        self.coverage.add(views, seconds, t_ns)

    def observe_discs(
        self,
        poses: FloatArray,
        seconds: FloatArray,
        t_ns: IntArray,
        occupancy: OccupancyMap | None,
        seen: list[FloatArray],
    ) -> None:
        """Given positions: the robot at each pose (N, 3: x, y, yaw; yaw NaN when unknown) saw
        what the map's walls let it see within view_range, over the field of view learnt from
        where the detector saw people (:mod:`harstream.presence.fov`; the whole disc until it
        is known, or without a heading), and wherever it saw someone (``seen``: (M, 2) per
        message)."""
        poses = np.asarray(poses, np.float64).reshape(-1, 3)
        for (x, y, yaw), pts in zip(poses.tolist(), seen, strict=True):
            if len(pts) and math.isfinite(yaw):
                self.fov.add(np.arctan2(pts[:, 1] - y, pts[:, 0] - x) - yaw)
            if len(pts) and self.params.sensor_reach:
                self.detector_reach.add(np.hypot(pts[:, 0] - x, pts[:, 1] - y))
        reach = self.given_reach
        if self._sectors is None and self.fov.seen >= MIN_SEEN:
            self._sectors = self.fov.sectors()
        # messages within DISC_VIEW_NS of each other share one view (the robot barely moved)
        t = np.asarray(t_ns, np.int64)
        if len(t) == 0:
            return
        window = (t - t[0]) // DISC_VIEW_NS
        cut = np.flatnonzero(np.diff(window)) + 1
        groups = np.split(np.arange(len(t)), cut)
        poses = np.array([poses[g[0]] for g in groups]).reshape(-1, 3)
        seconds = np.array([float(np.sum(np.asarray(seconds)[g])) for g in groups])
        seen = [np.vstack([seen[k] for k in g]) for g in groups]
        t_ns = np.array([t[g[-1]] for g in groups], np.int64)
        views: list[View] = []
        secs: list[float] = []
        times: list[int] = []
        alone: dict[
            tuple[int, int, int | None, int], int
        ] = {}  # messages that saw nobody share a view
        cells = self.coverage.grid.cell_of(np.nan_to_num(poses[:, :2], nan=0.0))
        step = 2 * math.pi / DISC_RAYS
        for k, (pose, s, stamp) in enumerate(
            zip(poses, seconds.tolist(), t_ns.tolist(), strict=True)
        ):
            if s <= 0 or not np.isfinite(pose[:2]).all():
                continue
            sectors = self._sectors if math.isfinite(pose[2]) else None
            key = (  # (and one time bin: a series keeps when it was watched)
                int(cells[k, 0]),
                int(cells[k, 1]),
                None if sectors is None else round(pose[2] / step),
                stamp // self.bins.bin_ns,
            )
            if len(seen[k]) == 0 and key in alone:
                secs[alone[key]] += s
                times[alone[key]] = stamp
                continue
            rays = None if sectors is None else rays_in_view(sectors, float(pose[2]), DISC_RAYS)
            disc = self.coverage.disc(pose[:2], reach, occupancy, rays)
            if len(seen[k]) == 0:
                alone[key] = len(views)
                views.append(disc)
            else:
                views.append([disc, *footprints(seen[k])])
            secs.append(s)
            times.append(stamp)
        if views:
            self.coverage.add(views, np.array(secs), np.array(times, np.int64))

    @property
    def given_reach(self) -> float:
        """Metres the given positions' detector observes (:mod:`harstream.presence.reach`)."""
        return self.detector_reach.value if self.params.sensor_reach else self.params.reach

    @property
    def field_of_view_deg(self) -> float:
        """The given-positions detector's field of view (degrees; 360 until it is known)."""
        if self._sectors is None:
            return 360.0
        return float(self._sectors.sum()) * 360.0 / len(self._sectors)

    def observe_everything(self, lo: FloatArray, hi: FloatArray, seconds: float, t_ns: int) -> None:
        """A fixed observer: every cell of the box lo..hi (metres) seen for ``seconds``."""
        c = self.coverage.grid.cell
        i0, j0 = np.floor(np.asarray(lo) / c).astype(np.int64).tolist()
        i1, j1 = np.floor(np.asarray(hi) / c).astype(np.int64).tolist()
        self.coverage.grid.add_raster(i0, j0, np.full((i1 - i0 + 1, j1 - j0 + 1), seconds), t_ns)
        self.bins.add_span(lo, hi, t_ns - round(seconds * NS), t_ns)
        self.coverage.look(np.array([seconds]), t_ns)
        self.observer = "fixed"

    def detect(
        self,
        source: str,
        rows: IntArray,
        t_ns: IntArray,
        xy: FloatArray,
        seconds: FloatArray,
        known: IntArray | None = None,
    ) -> None:
        """Valid positions of one source (time order), each standing for its seconds.

        ``known``: track ids the input already has (a position file's; -1 where none): those
        positions are not chained."""
        if len(rows) == 0:
            return
        self.sources.add(source)
        self._n_valid += len(rows)
        chain = self._chains.setdefault(source, TrackChainer())
        t = np.asarray(t_ns, np.int64)
        local = np.zeros(len(t), np.int64)
        given = np.zeros(len(t), bool) if known is None else np.asarray(known) >= 0
        free = np.flatnonzero(~given)
        for idx in np.split(free, np.flatnonzero(np.diff(t[free])) + 1) if len(free) else []:
            local[idx] = chain.update(int(t[idx[0]]), xy[idx])
        # each (chained or given, id) once, in the order first seen: the run's id for it
        ids = local if known is None else np.where(given, np.asarray(known, np.int64), local)
        keys, first, inverse = np.unique(ids * 2 + given, return_index=True, return_inverse=True)
        last = np.zeros(len(keys), np.int64)
        np.maximum.at(last, inverse.reshape(-1), np.arange(len(t)))
        run_id = np.empty(len(keys), np.int64)
        for u in np.argsort(first, kind="stable").tolist():
            k = int(keys[u])
            name = (source, "given" if k & 1 else "chained", k >> 1)
            entry = self._ids.get(name)
            if entry is None:
                entry = self._ids[name] = [self._next_id, 0]
                self._next_id += 1
            entry[1] = int(t[last[u]])  # when it was last seen
            run_id[u] = entry[0]
        self.motion.add(rows, run_id[inverse.reshape(-1)], t, xy, seconds)

    def _settle(self, now_ns: int | None) -> Settled:
        s = self.motion.settle(now_ns)
        if len(s.key) == 0:
            return s
        w = np.nan_to_num(s.weight, nan=0.0)  # unknown: neither dwell nor transit
        some = w > 0
        if some.any():  # each detection's seconds times the share of it that is dwell
            self.dwell.add_points(s.xy[some], s.seconds[some] * w[some], s.t_ns[some])
            self.bins.add_dwell(s.xy[some], s.seconds[some] * w[some], s.t_ns[some])
        d = s.dwell
        if d.any():  # the positions labelled dwell (at least half of it): a HAR's count
            xy, t = s.xy[d], s.t_ns[d]
            self.count.add_points(xy, np.ones(len(xy)), t)
            self.first.add_points(xy, t)
            self.last.add_points(xy, t)
            self._n_dwell += int(d.sum())
            if math.isnan(self.sigma):
                self._thin(s.track[d], t, xy)
        moving = s.known & (w < 1)
        if moving.any():
            self.transit.add_points(
                s.xy[moving], s.seconds[moving] * (1 - w[moving]), s.t_ns[moving]
            )
        return s

    def _thin(self, track: IntArray, t: IntArray, xy: FloatArray) -> None:
        """One dwell position per track per tau_s, for sigma=auto."""
        gap = self.params.tau_s * NS
        for k, tt, (x, y) in zip(track.tolist(), t.tolist(), xy.tolist(), strict=True):
            if tt - self._thin_t.get(k, -(1 << 62)) >= gap:
                self._thin_t[k] = tt
                self._thin_xy.append((x, y))

    def _resolve_sigma(self, final: bool) -> float:
        """sigma=auto: LSCV on the thinned dwell positions, floored (chosen once)."""
        floor = max([self.params.cell, *(NOISE.get(s, 0.1) for s in self.sources)])
        if not math.isnan(self.sigma):
            return self.sigma
        pts = np.asarray(self._thin_xy, np.float64).reshape(-1, 2)
        if len(pts) < MIN_AUTO_SIGMA and not final:
            return floor
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:  # fewer than 2 positions, or all at one spot: no LSCV, the floor
                lscv = lscv_sigma(pts)
            except HarstreamError:
                lscv = math.nan
        self.sigma = max(floor, lscv) if math.isfinite(lscv) else floor
        self.sigma_note = (
            f"auto: LSCV on {len(pts)} dwell positions (one per track per "
            f"{self.params.tau_s:g} s) gave {lscv:.3g} m; floor {floor:.3g} m (position noise "
            "of the sources, cell)"
        )
        if not self.keep_thinned:
            self._thin_xy, self._thin_t = [], {}
        return self.sigma

    # ------------------------------------------------------------------------ regions
    def update(self, t_ns: int, final: bool = False) -> RegionUpdate:
        """Settle what is known at bag time ``t_ns`` (everything when final), then find HARs."""
        settled = self._settle(None if final else t_ns)
        old = [k for k, (_, last) in self._ids.items() if t_ns - last > ID_FORGET_NS]
        for k in old:
            del self._ids[k]
        cov = self.coverage
        for g in (cov.grid, cov.looked, self.dwell, self.transit, self.count):
            g.decay_to(t_ns)
        p = self.params
        sigma = self._resolve_sigma(final)
        # a fixed observer watched all its time: the bound knows that (presence.rate); moving
        # sensors keep the endless-recording bound, lower by about f (rate - bound), f their
        # share of the looking, on which the defaults were tuned
        looked = cov.looked_s if self.observer == "fixed" else None
        f = smooth(
            cov.grid,
            self.dwell,
            sigma,
            tau_s=p.tau_s,
            credible=p.credible,
            looked_s=looked,
            transit=self.transit,
        )
        regs = regions(f, rate_min=p.rate, min_observed_s=p.min_observed_s, outline=p.outline)
        fresh = [self._har(f, idx, k) for k, idx in enumerate(regs)]
        members = np.concatenate(regs) if regs else np.zeros(0, np.int64)
        labels = np.repeat(np.arange(len(regs)), [len(r) for r in regs]).astype(np.int64)
        hars, events = self.tracker.update(
            f.centres(members), np.zeros(len(members), np.int64), labels, t_ns, fresh
        )
        self.field, self._regions, self._hars = f, regs, hars
        status = np.where(settled.dwell, DWELL, np.where(settled.known, TRANSIT, UNKNOWN))
        return RegionUpdate(
            t_ns,
            hars,
            events,
            settled.key,
            status,
            self._n_dwell,
            self._n_valid,
            self._heatmaps(f) if self.heatmap else {},
            settled.track,
            self._forecasts(hars, t_ns, final) if self.heatmap else {},
        )

    def _forecasts(self, hars: list[Har], t_ns: int, final: bool) -> dict[int, PlaceForecast]:
        """Each HAR's series and FreMEn's fit of all of it, up to ``t_ns`` (for the pictures):
        at the final update, and once a bin has ended RATES_LAG_S ago (its stays decided), so
        a long run or a watch draws each bin's rates as its time passes, once."""
        done = (t_ns - RATES_LAG_S * NS) // self.bins.bin_ns
        if not final and done <= self._rates_bin:
            return {}
        if self._rates_bin < 0 and not final:  # a run's first update: nothing has ended yet
            self._rates_bin = done
            return {}
        self._rates_bin = max(self._rates_bin, done)
        out = {}
        for h in hars:
            fit = forecast_place(self.bins.series(h.polygon), t_ns, t_ns, compare=False)
            if not final:  # the bins that ended by then, no more
                fit = fit.first_bins(int(np.searchsorted(fit.starts_ns, done * self.bins.bin_ns)))
            out[h.id] = fit
        return out

    def _har(self, f: Field, idx: IntArray, label: int) -> Har:
        """The provisional HAR of one region of cells."""
        p = self.params
        poly = outline(f.ij[idx], f.cell)
        passing = idx[passes(f, p.rate, p.min_observed_s)[idx]]
        peak = passing[int(np.argmax(f.rate[passing]))]
        cells = f.ij[idx]
        first = self.first.values_at(cells)
        last = self.last.values_at(cells)
        seen = last > np.iinfo(np.int64).min
        return Har(
            id=label + 1,
            polygon=poly,
            centroid=centroid(poly),
            area_m2=area(poly),
            n_positions=round(float(self.count.values_at(cells).sum())),
            first_seen_ns=int(first[seen].min()) if seen.any() else 0,
            last_seen_ns=int(last[seen].max()) if seen.any() else 0,
            dwell_s=float(self.dwell.values_at(cells).sum()),
            observed_s=float(f.observed[peak]),
            rate=float(f.rate[peak]),
            rate_low=float(f.low[peak]),
        )

    def _heatmaps(self, f: Field) -> dict[str, Heatmap]:
        out: dict[str, Heatmap] = {}
        for name, values, unit, top in (
            ("coverage", f.observed, "seconds observed", None),
            ("rate", f.rate, "person-s per observed s", 1.0),
            ("density", f.dwell, "dwell person-s within sigma", None),
        ):
            h = from_cells(f.ij, values, f.cell, unit=unit, top=top)
            if h is not None:
                out[name] = h
        return out

    def lookup(self, xy: FloatArray) -> tuple[FloatArray, IntArray]:
        """(N,) rate at each point's cell (NaN where not observed) and the id of the HAR whose
        cells hold it (-1: none), as of the last update."""
        return self.cell_table().lookup(xy)

    def cell_table(self) -> CellTable:
        """The rate and HAR id of every cell of the last update, to look points up in (small:
        what ``harstream batch`` sends to the workers writing each recording's table)."""
        f = self.field
        if f is None or len(f.ij) == 0:
            z = np.zeros(0, np.int64)
            return CellTable(self.params.cell, z, np.zeros(0), z)
        cell_har = np.full(len(f.ij), -1, np.int64)
        for label, cells in enumerate(self._regions):
            cell_har[cells] = self.tracker.label_ids[label]
        key = cell_key(f.ij)
        order = np.argsort(key)
        return CellTable(self.params.cell, key[order], f.rate[order], cell_har[order])

    def totals(self) -> dict[str, float]:
        """Seconds observed x area (m2 s), seconds looked, dwell and transit person-seconds,
        tiles held."""
        return {
            "observed_m2_s": self.coverage.grid.total() * self.params.cell**2,
            "looked_s": self.coverage.looked_s,
            "dwell_person_s": self.dwell.total(),
            "transit_person_s": self.transit.total(),
            "tiles": float(self.coverage.grid.n_tiles),
            "positions_field_of_view_deg": self.field_of_view_deg,
        }

    def result(self, obs: Observations, status: np.ndarray, track: IntArray) -> PresenceResult:
        """The final state, one row per position (rejected ones keep their reason)."""
        rate, har = self.cell_table().at_positions(obs.xy, status)
        return PresenceResult(
            obs,
            status.astype("<U12"),
            track,
            rate,
            har,
            self._hars,
            self.params,
            self.sigma,
            self.sigma_note,
            self.observer,
            self.totals(),
            bins=self.bins,
        )
