"""One pass over a recording in bag-time order: messages in, positions, density and HARs out.

Messages are routed by role. TF, camera info and the map update the state at once; sensor
messages (camera, depth, scans, given positions) wait ``latency`` seconds of bag time in a small
queue, so that the TF which places them has arrived, and are then processed in batches (scans
are segmented and classified many at a time). Every ``recluster_every`` seconds of bag time,
and at the end, the positions seen so far are filtered by density and clustered into HARs whose
ids stay stable. What the run sees goes to a :class:`Sink` (the Rerun recording) as it happens.
"""

from __future__ import annotations

import contextlib
import math
import time
import warnings
from collections import deque
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from harstream.clustering.dbscan import dbscan
from harstream.clustering.eps import knee_eps
from harstream.clustering.hars import Har, HarEvent, HarTracker
from harstream.density.bandwidth import lscv_sigma
from harstream.density.filter import density_filter
from harstream.density.grid import GridDensity
from harstream.engine.config import RunConfig
from harstream.engine.regions import RegionsResult
from harstream.engine.store import (
    FILTERED_CODE,
    KEPT_CODE,
    SOURCE_NAMES,
    STATUS_CODE,
    STATUS_NAMES,
    PositionStore,
    status_codes,
)
from harstream.errors import SourceError
from harstream.geometry.occupancy import OccupancyMap
from harstream.geometry.tf import TfBuffer, TfError, frame
from harstream.observation import FloatArray, IntArray, Observations
from harstream.perception.people import CameraPeople, LaserPeople, jpeg
from harstream.preprocess.reject import preprocess
from harstream.sources import convert
from harstream.sources.recording import Message, Recording, TopicInfo

NS = 1_000_000_000
PAIR_NS = 60_000_000  # an RGB and a depth frame this close in stamp are one frame
TICK_NS = 2 * NS  # process the queue at most this often (bag time): batches of scans
MIN_AUTO_SIGMA = 30  # positions needed before sigma=auto is chosen (LSCV)
HEATMAP_CELLS = 120  # longest side of the density heatmap, in cells
ROBOT_NS = 200_000_000  # robot pose samples for the sink: 5 per second of bag time


class Sink(Protocol):
    """Where a run's evidence goes (the Rerun recording implements it)."""

    def map(self, t_ns: int, occupancy: OccupancyMap) -> None: ...

    def image(self, t_ns: int, jpeg: bytes) -> None: ...

    def boxes(self, t_ns: int, boxes: FloatArray) -> None: ...

    def scans(self, t_ns: IntArray, points: list[FloatArray]) -> None: ...

    def robot(self, t_ns: IntArray, poses: FloatArray) -> None: ...

    def positions(self, t_ns: IntArray, xy: FloatArray, status: npt.NDArray[np.int8]) -> None: ...

    def regions(self, t_ns: int, clustering: Clustering) -> None: ...

    def close(self) -> None: ...


@dataclass(frozen=True)
class Heatmap:
    """Density on a raster: values (H, W) relative to the peak, lower-left corner, cell side."""

    values: npt.NDArray[np.float32]
    origin: tuple[float, float]
    cell: float


@dataclass(frozen=True)
class Clustering:
    """One re-clustering: the HARs, what changed, and the counts behind them."""

    t_ns: int
    hars: list[Har]
    events: list[HarEvent]
    n_positions: int
    n_valid: int
    n_kept: int
    peak: float
    heatmap: Heatmap | None
    positions_per_s: float


@dataclass
class RunStats:
    """Counters of a run (messages per role, frames and scans processed, wall time)."""

    messages: dict[str, int] = field(default_factory=dict)
    frames: int = 0
    scans: int = 0
    detections: dict[str, int] = field(default_factory=dict)
    reclusterings: int = 0
    seconds: float = 0.0
    interrupted: bool = False
    world_frame: str = ""
    leg_model: str = ""


@dataclass(frozen=True)
class RunResult:
    """The final state: every position with its status (a RegionsResult), the run's counters,
    every HAR event and the recording's time span."""

    regions: RegionsResult
    events: list[HarEvent]
    stats: RunStats
    start_ns: int
    end_ns: int
    topics: dict[str, list[str]]


@dataclass
class _Pending:
    t_bag: int
    role: str
    topic: str
    msg: Any


class Engine:
    """Streams recordings through perception, density and clustering into a sink.

    Args:
        config: what to run.
        sink: where the evidence goes (None: nowhere, only the result).
        progress: called with (bag time ns, start ns, end ns, positions so far) now and then.
    """

    def __init__(
        self,
        config: RunConfig,
        sink: Sink | None = None,
        progress: Callable[[int, int, int, int], None] | None = None,
    ) -> None:
        self.cfg = config
        self.sink = sink
        self.progress = progress
        self.tf = TfBuffer()
        self.store = PositionStore()
        self.stats = RunStats()
        self.tracker = HarTracker()
        self.events: list[HarEvent] = []
        self.occupancy: OccupancyMap | None = (
            OccupancyMap.from_yaml(config.map_file) if config.map_file else None
        )
        self._map_from_file = self.occupancy is not None
        self.grid: GridDensity | None = None
        self._gridded = 0  # store rows [0, _gridded) are in the grid (valid ones)
        self._logged = 0  # store rows [0, _logged) went to the sink
        self.sigma = float("nan")
        self.eps = float("nan")
        self.peak = 0.0
        self._filtered = np.zeros(0, bool)
        self._density = np.zeros(0)
        self._cluster = np.zeros(0, np.int64)
        self._valid = np.zeros(0, np.int64)
        self._hars: list[Har] = []
        self._pending: deque[_Pending] = deque()
        self._rgb: deque[tuple[int, Any]] = deque(maxlen=16)
        self._depth: deque[tuple[int, Any]] = deque(maxlen=16)
        self._info: dict[str, convert.Intrinsics] = {}
        self._frames_seen = 0
        self._images_seen = 0
        self._scans_seen = 0
        self._next_robot: int | None = None
        self._next_scan_log = -(1 << 62)
        self._scan_log_gap = int(NS / config.scan_log_hz) if config.scan_log_hz > 0 else 1 << 62
        self._sensor_world: str | None = None
        self._warned: set[str] = set()
        self._laser = LaserPeople(config.leg_model, config.leg_threshold, config.lone_legs)
        self._camera: CameraPeople | None = None
        self._last_recluster_t = 0
        self._last_recluster_n = 0
        self.topics: dict[str, list[str]] = {}

    # -- setup ---------------------------------------------------------------------------

    def _plan(self, topics: list[TopicInfo]) -> dict[str, list[str]]:
        """Role -> topics this run reads (flags/config first, else by type)."""
        by_role: dict[str, list[TopicInfo]] = {}
        for t in topics:
            by_role.setdefault(t.role, []).append(t)
        names = {t.topic for t in topics}
        plan: dict[str, list[str]] = {"tf": [], "tf_static": []}
        plan["tf"] = [t.topic for t in by_role.get("tf", [])]
        plan["tf_static"] = [t.topic for t in by_role.get("tf_static", [])]
        for role, topic in self.cfg.topics.items():
            if topic not in names:
                raise SourceError(
                    f"unknown topic {topic} for {role} (the recording has: "
                    f"{', '.join(sorted(names)) or 'none'})"
                )
        src = set(self.cfg.sources)

        def pick(role: str, many: bool = False) -> list[str]:
            if role in self.cfg.topics:
                return [self.cfg.topics[role]]
            found = sorted(by_role.get(role, []), key=_preference)
            return [t.topic for t in found] if many else [t.topic for t in found[:1]]

        plan["map"] = pick("map") if self.occupancy is None else []
        plan["camera_info"] = pick("camera_info", many=True) if "camera" in src else []
        plan["camera"] = pick("camera") if "camera" in src else []
        plan["depth"] = pick("depth") if "camera" in src else []
        plan["scan"] = pick("scan", many=True) if "laser" in src else []
        plan["positions"] = pick("positions", many=True) if "positions" in src else []
        return {k: v for k, v in plan.items() if v}

    def _image_detector(self) -> str:
        if self.cfg.detector:
            return self.cfg.detector
        if self.cfg.model is not None:
            return "onnx"
        return "depth" if "depth" in self.topics else "hog"

    # -- the pass ------------------------------------------------------------------------

    def run(self, paths: Iterable[str | Path]) -> RunResult:
        """Stream the recordings once and return the final state."""
        wall = time.perf_counter()
        with Recording(paths) as rec:
            self.topics = self._plan(rec.topics)
            role_of = {t: role for role, ts in self.topics.items() for t in ts}
            if not any(r in self.topics for r in ("camera", "depth", "scan", "positions")):
                raise SourceError(
                    f"nothing to detect people in: no {'/'.join(self.cfg.sources)} topic "
                    "(see harstream info)"
                )
            if "camera" in self.topics or "depth" in self.topics:
                detector = self._image_detector()
                if detector == "depth" and "depth" not in self.topics:
                    raise SourceError("the depth detector needs a depth image topic")
                self._camera = CameraPeople(detector, self.cfg.model)
            start, end = rec.start_ns, rec.end_ns
            every = int(self.cfg.recluster_every * NS)
            latency = int(self.cfg.latency * NS)
            next_cluster = start + every
            self._last_recluster_t = start
            self._next_robot = start
            next_drain = start + TICK_NS
            now = start
            try:
                for m in rec.messages(set(role_of)):
                    now = m.t_ns
                    self._on_message(m, role_of[m.topic])
                    if now >= next_drain:
                        self._drain(now - latency)
                        next_drain = now + TICK_NS
                        if self.progress:
                            self.progress(now, start, end, self.store.n)
                    while now >= next_cluster + latency:
                        self._drain(next_cluster)
                        self._recluster(next_cluster)
                        next_cluster += every
            except KeyboardInterrupt:
                self.stats.interrupted = True
            # the last messages wait for no newer TF: the newest transforms serve for them
            self.tf.tolerance_ns = max(self.tf.tolerance_ns, latency)
            self._drain(None)
            end_t = max(now, start)
            self._recluster(end_t)
            self.stats.leg_model = self._laser.name
            self.stats.world_frame = (
                self.tf.world_frame() if self.tf.frames else (self._sensor_world or "")
            )
            if self.progress:
                self.progress(end_t, start, end, self.store.n)
        self.stats.seconds = time.perf_counter() - wall
        return RunResult(self._result(), self.events, self.stats, start, end, self.topics)

    def _on_message(self, m: Message, role: str) -> None:
        self.stats.messages[role] = self.stats.messages.get(role, 0) + 1
        if role in ("tf", "tf_static"):
            self.tf.add_message(m.msg, static=role == "tf_static")
        elif role == "camera_info":
            info = convert.camera_info(m.msg)
            self._info[info.frame] = info
        elif role == "map":
            self.occupancy = convert.occupancy_grid(m.msg)
            if self.sink:
                self.sink.map(m.t_ns, self.occupancy)
        else:
            if role == "camera":
                self._rgb.append((convert.stamp_ns(m.msg.header), m.msg))
            elif role == "depth":
                self._depth.append((convert.stamp_ns(m.msg.header), m.msg))
            self._pending.append(_Pending(m.t_ns, role, m.topic, m.msg))

    def _drain(self, until: int | None) -> None:
        """Process queued sensor messages that arrived at or before ``until`` (None: all)."""
        batch: list[_Pending] = []
        while self._pending and (until is None or self._pending[0].t_bag <= until):
            batch.append(self._pending.popleft())
        if until is not None:
            self._sample_robot(until)
        elif batch:
            self._sample_robot(max(p.t_bag for p in batch))
        if not batch:
            return
        scans = [p.msg for p in batch if p.role == "scan"]
        if scans:
            self._on_scans(scans)
        depth_first = self._camera is not None and self._camera.detector == "depth"
        primary = "depth" if depth_first else "camera"
        for p in batch:
            if p.role == "camera":
                self._on_rgb(p.msg)
            if p.role == primary:
                self._on_frame(p.msg, p.role)
            elif p.role == "positions":
                self._on_given(p.msg, p.topic, p.t_bag)

    # -- frames and transforms ---------------------------------------------------------------

    def _warn_once(self, key: str, text: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            warnings.warn(text, stacklevel=3)

    def _world(self, sensor_frame: str) -> str:
        if self.tf.frames:
            return self.tf.world_frame()
        if self._sensor_world is None:
            self._sensor_world = sensor_frame
            self._warn_once(
                "no-tf",
                f"no TF in the recording: positions stay in the {sensor_frame} frame "
                "and the robot is taken to be at its origin",
            )
        return self._sensor_world

    def _transform(self, sensor_frame: str, t_ns: int) -> Any | None:
        """The sensor -> world transform at ``t_ns``, or None (warned once per frame)."""
        world = self._world(sensor_frame)
        fr = frame(sensor_frame)
        if fr == world:
            from harstream.geometry.tf import Transform

            return Transform.identity()
        if fr not in self.tf.frames and self.tf.frames:
            base = self._base()
            if base is not None:
                self._warn_once(
                    f"unknown-{fr}",
                    f"frame {fr} is not in TF: taken to coincide with {base}",
                )
                fr = base
        try:
            return self.tf.lookup(world, fr, t_ns)
        except TfError as err:
            self._warn_once(f"tf-{fr}", f"cannot place {fr} in {world} ({err}); skipped")
            return None

    def _base(self) -> str | None:
        frames = self.tf.frames
        for name in ("base_link", "base_footprint"):
            if name in frames:
                return name
        return None

    def _robot_xy(self, t_ns: IntArray) -> FloatArray:
        out = np.full((len(t_ns), 2), np.nan)
        if not self.tf.frames:
            out[:] = 0.0
            return out
        base = self._base()
        if base is None:
            return out
        world = self.tf.world_frame()
        stamps, inverse = np.unique(t_ns, return_inverse=True)  # one lookup per stamp
        at = np.full((len(stamps), 2), np.nan)
        for k, t in enumerate(stamps.tolist()):
            with contextlib.suppress(TfError):
                at[k] = self.tf.lookup(world, base, t).translation[:2]
        out[:] = at[inverse.reshape(-1)]
        return out

    def _add(
        self, source: str, t_ns: IntArray, xy: FloatArray, score: FloatArray, reason: Any = None
    ) -> None:
        """Pre-process a batch of world positions and store it."""
        if len(t_ns) == 0:
            return
        robot = self._robot_xy(t_ns)
        obs = Observations.create(t_ns, xy, source, robot, score)
        status = preprocess(
            obs,
            max_range=self.cfg.regions.max_range,
            occupancy=self.occupancy if self.cfg.map_limit else None,
        )
        codes = status_codes(status)
        if reason is not None:
            codes = np.where(reason >= 0, reason, codes).astype(np.int8)
        self.store.append(obs, SOURCE_NAMES.index(source), codes)
        self.stats.detections[source] = self.stats.detections.get(source, 0) + len(t_ns)

    # -- perception -------------------------------------------------------------------------

    def _on_scans(self, msgs: list[Any]) -> None:
        """A batch of scans: people per scan (laser frame), placed in the world by TF."""
        scans = []
        for msg in msgs:
            self._scans_seen += 1
            if (self._scans_seen - 1) % self.cfg.scan_every == 0:
                scans.append(convert.laser_scan(msg))
        if not scans:
            return
        self.stats.scans += len(scans)
        found = self._laser(scans)
        ts, xys, scs, reasons = [], [], [], []
        log_t, log_pts = [], []
        for (people, pscore), s in zip(found, scans, strict=True):
            tr = self._transform(s.frame, s.t_ns)
            if tr is not None and self.sink is not None and s.t_ns >= self._next_scan_log:
                self._next_scan_log = s.t_ns + self._scan_log_gap
                log_t.append(s.t_ns)
                log_pts.append(_apply2(tr, s.points[np.isfinite(s.ranges)]))
            if len(people) == 0:
                continue
            ts.append(np.full(len(people), s.t_ns, np.int64))
            scs.append(pscore)
            if tr is None:
                xys.append(np.full((len(people), 2), np.nan))
                reasons.append(np.full(len(people), STATUS_CODE["no_tf"], np.int8))
            else:
                xys.append(_apply2(tr, people))
                reasons.append(np.full(len(people), -1, np.int8))
        if ts:
            self._add(
                "laser",
                np.concatenate(ts),
                np.concatenate(xys),
                np.concatenate(scs),
                np.concatenate(reasons),
            )
        if self.sink and log_t:
            self.sink.scans(np.array(log_t, np.int64), log_pts)

    def _sample_robot(self, until: int) -> None:
        """Robot poses from TF every ROBOT_NS of bag time up to ``until``, to the sink."""
        if self.sink is None or not self.tf.frames or self._base() is None:
            return
        if self._next_robot is None:
            self._next_robot = until
        times = np.arange(self._next_robot, until + 1, ROBOT_NS, dtype=np.int64)
        if len(times) == 0:
            return
        self._next_robot = int(times[-1]) + ROBOT_NS
        poses = np.array([self._pose(int(t)) for t in times]).reshape(-1, 3)
        ok = np.isfinite(poses).all(axis=1)
        if ok.any():
            self.sink.robot(times[ok], poses[ok])

    def _pose(self, t_ns: int) -> tuple[float, float, float]:
        base = self._base()
        if not self.tf.frames:
            return (0.0, 0.0, 0.0)
        if base is None:
            return (math.nan, math.nan, math.nan)
        try:
            return self.tf.robot_pose(t_ns, base)
        except TfError:
            return (math.nan, math.nan, math.nan)

    def _on_rgb(self, msg: Any) -> None:
        self._images_seen += 1
        every = self.cfg.image_every
        if self.sink is None or every == 0 or (self._images_seen - 1) % every:
            return
        self.sink.image(convert.stamp_ns(msg.header), jpeg(msg))

    def _intrinsics(self, image_frame: str) -> convert.Intrinsics | None:
        if image_frame in self._info:
            return self._info[image_frame]
        if len(self._info) == 1:
            return next(iter(self._info.values()))
        return None

    def _on_frame(self, msg: Any, role: str) -> None:
        """One camera frame: detect people, read their depth, place them in the world."""
        self._frames_seen += 1
        if (self._frames_seen - 1) % self.cfg.camera_every:
            return
        stamp = convert.stamp_ns(msg.header)
        other = self._rgb if role == "depth" else self._depth
        partner = _nearest(other, stamp)
        depth_msg = msg if role == "depth" else partner
        rgb_msg = msg if role == "camera" else partner
        image_frame = frame((depth_msg or msg).header.frame_id)
        info = self._intrinsics(image_frame)
        if info is None:
            self._warn_once("no-info", "no CameraInfo for the camera: its frames are skipped")
            return
        depth = convert.depth_m(depth_msg) if depth_msg is not None else None
        assert self._camera is not None
        height = self._camera_height(image_frame, stamp)
        boxes = self._camera.boxes(rgb_msg, depth, info.K, height)
        self.stats.frames += 1
        if self.sink is not None and rgb_msg is not None:
            self.sink.boxes(convert.stamp_ns(rgb_msg.header), boxes)
        if len(boxes) == 0:
            return
        n = len(boxes)
        reason = np.full(n, -1, np.int8)
        xy = np.full((n, 2), np.nan)
        if depth is None:
            self._warn_once("no-depth-topic", "no depth image: camera detections get no position")
            reason[:] = STATUS_CODE["no_depth"]
        else:
            if depth.shape != (info.height, info.width) and info.height and info.width:
                self._warn_once(
                    "depth-size",
                    f"depth is {depth.shape[1]}x{depth.shape[0]} but CameraInfo says "
                    f"{info.width}x{info.height}: boxes may not land on the right depth",
                )
            pts, ok = self._camera.points(boxes, depth, info.K)
            reason[~ok] = STATUS_CODE["no_depth"]
            tr = self._transform(image_frame, stamp)
            if tr is None:
                reason[ok] = STATUS_CODE["no_tf"]
            elif ok.any():
                xy[ok] = tr.apply(pts[ok])[:, :2]
        self._add("camera", np.full(n, stamp, np.int64), xy, boxes[:, 4], reason)

    def _camera_height(self, image_frame: str, t_ns: int) -> float | None:
        """The camera's height above the world frame's z = 0 (the floor), from TF; None when
        TF cannot tell or the answer is implausible (the detector then finds the floor)."""
        if not self.tf.frames or frame(image_frame) not in self.tf.frames:
            return None
        try:
            h = float(self.tf.lookup(self.tf.world_frame(), image_frame, t_ns).translation[2])
        except TfError:
            return None
        return h if 0.3 <= h <= 2.5 else None

    def _on_given(self, msg: Any, topic: str, t_bag: int) -> None:
        """people_msgs/PositionMeasurementArray or PoseArray, in whatever frame they come (an
        unset stamp takes the bag time; an empty frame id is the world frame)."""
        if hasattr(msg, "people"):
            t, fr, xyz, score = convert.position_measurements(msg)
        elif hasattr(msg, "poses"):
            t, fr, xyz = convert.pose_array(msg)
            score = np.full(len(xyz), np.nan)
        else:
            self._warn_once(f"type-{topic}", f"{topic}: not a positions message; skipped")
            return
        if len(xyz) == 0:
            return
        if t == 0:
            self._warn_once(f"stamp-{topic}", f"{topic}: header stamps are 0; bag time used")
            t = t_bag
        if not fr:
            fr = self._world("map")
            self._warn_once(f"frame-{topic}", f"{topic}: no frame id; taken to be {fr}")
        tr = self._transform(fr, t)
        reason = np.full(len(xyz), -1, np.int8)
        if tr is None:
            xy = np.full((len(xyz), 2), np.nan)
            reason[:] = STATUS_CODE["no_tf"]
        else:
            xy = tr.apply(xyz)[:, :2]
        self._add("positions", np.full(len(xyz), t, np.int64), xy, score, reason)

    # -- density and clustering -----------------------------------------------------------------

    def _recluster(self, t_ns: int) -> None:
        """Filter every valid position by density and cluster the kept ones (at bag time t)."""
        store = self.store
        n = store.n
        valid = store.valid()
        params = self.cfg.regions
        if self.grid is None and len(valid) >= (MIN_AUTO_SIGMA if params.sigma == "auto" else 1):
            self.sigma = (
                lscv_sigma(store.xy[valid]) if params.sigma == "auto" else float(params.sigma)
            )
            self.grid = GridDensity(self.sigma, tol=params.tol)
        filtered = np.zeros(n, bool)
        density = np.full(n, np.nan)
        cluster = np.full(n, -1, np.int64)
        hars: list[Har] = self._hars
        events: list[HarEvent] = []
        heat = None
        kept_n = 0
        if self.grid is not None and len(valid):
            new = valid[valid >= self._gridded]
            if len(new):
                self.grid.add(store.xy[new])
            self._gridded = n
            est = self.grid.density(store.xy[valid], exclude_self=True)
            density[valid] = est.values
            self.peak = float(np.quantile(est.values, params.peak_quantile))
            keep = density_filter(est.values, params.theta, peak=self.peak)
            filtered[valid[~keep]] = True
            kept = valid[keep]
            kept_n = len(kept)
            if params.eps == "auto":
                self.eps = (
                    knee_eps(store.xy[kept], params.min_pts) if kept_n > params.min_pts else 1.4
                )
            else:
                self.eps = float(params.eps)
            labels = dbscan(store.xy[kept], self.eps, params.min_pts).labels
            cluster[kept] = labels
            hars, events = self.tracker.update(store.xy[kept], store.t_ns[kept], labels, t_ns)
            if self.cfg.heatmap and self.sink is not None:
                heat = self._heatmap(store.xy[valid])
        self._filtered, self._density, self._cluster, self._valid = (
            filtered,
            density,
            cluster,
            valid,
        )
        self._hars = hars
        self.events += events
        self.stats.reclusterings += 1
        if self.sink is not None:
            s = slice(self._logged, n)
            codes = store.status[s].copy()
            codes[(codes == KEPT_CODE) & filtered[s]] = FILTERED_CODE
            self.sink.positions(store.t_ns[s], store.xy[s], codes)
            self._logged = n
            span = (t_ns - self._last_recluster_t) / NS if self._last_recluster_t else 0.0
            rate = (n - self._last_recluster_n) / span if span > 0 else 0.0
            self._last_recluster_t, self._last_recluster_n = t_ns, n
            self.sink.regions(
                t_ns,
                Clustering(t_ns, hars, events, n, len(valid), kept_n, self.peak, heat, rate),
            )

    def _heatmap(self, xy: FloatArray) -> Heatmap | None:
        assert self.grid is not None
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
        return Heatmap(values.astype(np.float32), (float(lo[0]), float(lo[1])), cell)

    def _result(self) -> RegionsResult:
        obs = self.store.observations()
        n = len(obs)
        names = np.asarray(STATUS_NAMES)[self.store.status[:n]]
        status = names.astype("<U12")
        status[self._filtered[:n]] = "filtered"
        bound = np.full(n, np.nan)
        return RegionsResult(
            obs,
            status,
            self._density[:n],
            bound,
            self._cluster[:n],
            self._hars,
            self.cfg.regions,
            self.sigma,
            self.eps,
            self.peak,
            {"run": self.stats.seconds},
        )


def _preference(t: TopicInfo) -> tuple[int, str]:
    """Topic order within a role: compressed colour images and 'rgb'/'color' names first."""
    name = t.topic.lower()
    score = 0 if "compressed" in t.msgtype.lower() else 1
    score += 0 if ("rgb" in name or "color" in name) else 1
    score += 2 if "compresseddepth" in name else 0
    return score, t.topic


def _nearest(items: deque[tuple[int, Any]], stamp: int) -> Any | None:
    best, best_d = None, PAIR_NS + 1
    for t, msg in items:
        d = abs(t - stamp)
        if d < best_d:
            best, best_d = msg, d
    return best


def _apply2(tr: Any, xy: FloatArray) -> FloatArray:
    """A 3-D transform applied to planar points (z = 0), planar result."""
    pts = np.column_stack([xy, np.zeros(len(xy))])
    return np.asarray(tr.apply(pts)[:, :2])
