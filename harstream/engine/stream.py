"""One pass over a recording in bag-time order: messages in, positions, views and HARs out.

Messages are routed by role. TF, camera info and the map update the state at once; sensor
messages (camera, depth, scans, given positions) wait ``latency`` seconds of bag time in a small
queue, so that the TF which places them has arrived, and are then processed in batches (scans
are segmented and classified many at a time). Perception finds people in sensor frames,
:class:`Placement` puts them (and what each sensor looked at) in the world, pre-processing
rejects what cannot be a person, and the region model — the presence method or the thesis's —
learns from them. Every ``recluster_every`` seconds of bag time, and at the end, the model
updates its HARs. What the run sees goes to a :class:`Sink` (the Rerun recording) as it happens.
The engine routes; the algorithms live in their stages.
"""

from __future__ import annotations

import time
import warnings
from collections import deque
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from harstream.clustering.hars import HarEvent, RegionUpdate
from harstream.engine.config import RunConfig
from harstream.engine.contracts import Clustering, MessageSource, RunResult, RunStats, Sink
from harstream.engine.plan import plan_topics
from harstream.engine.regions import RegionsResult
from harstream.engine.store import KEPT_CODE, SOURCE_NAMES, STATUS_CODE, PositionStore, status_codes
from harstream.engine.thesis import ThesisStream
from harstream.errors import SourceError
from harstream.geometry.occupancy import OccupancyMap
from harstream.geometry.placement import Placement
from harstream.geometry.tf import TfBuffer
from harstream.observation import FloatArray, IntArray, Observations
from harstream.perception.camera_stage import CameraStage
from harstream.perception.given import place_given
from harstream.perception.laser_stage import LaserStage, Periods
from harstream.perception.people import LaserPeople, jpeg
from harstream.preprocess.reject import preprocess
from harstream.presence.model import PresenceModel
from harstream.presence.result import PresenceResult
from harstream.sources import convert
from harstream.sources.recording import Message, Recording

NS = 1_000_000_000
TICK_NS = 2 * NS  # process the queue at most this often (bag time): batches of scans
SCAN_TICK_NS = 6 * NS  # without images, once the leg model is chosen: batches of 6 s (what a
# batch costs whatever its size was a quarter of a laser run at 2 s; images are too big to queue
# for long, and the automatic leg model chooses on the first batches of 2 s)
ROBOT_NS = 200_000_000  # robot pose samples for the sink: 5 per second of bag time
ROBOT_GAP_NS = 60 * 1_000_000_000  # more bag time than this between samples: start afresh
MAX_IDLE_RECLUSTERS = 1000  # empty re-clusterings run in a row before a jump is skipped


@dataclass
class _Pending:
    t_bag: int
    role: str
    topic: str
    msg: Any


class Engine:
    """Streams recordings through perception and a region model into a sink.

    Args:
        config: what to run.
        sink: where the evidence goes (None: nowhere, only the result).
        progress: called with (bag time ns, start ns, end ns, positions so far) now and then.
        checkpoint: called with the engine after the re-clusterings of the pass (and once,
            with True, at the end of its messages, before the last one): a moment
            :meth:`state` may be saved; a pass given it again (``run_source(source,
            resume=state)``, the source giving the messages after it) goes on from there
            exactly as the pass would have.
        spill_to: the file the positions decided go to beyond memory (default: a temporary
            one; a saved state needs a named one).
    """

    EXTERNAL = ("cfg", "sink", "progress", "checkpoint", "spill_to")  # live, not the state

    def __init__(
        self,
        config: RunConfig,
        sink: Sink | None = None,
        progress: Callable[[int, int, int, int], None] | None = None,
        checkpoint: Callable[[Engine, bool], None] | None = None,
        spill_to: Path | None = None,
    ) -> None:
        self.cfg = config
        self.sink = sink
        self.progress = progress
        self.checkpoint = checkpoint
        self.spill_to = spill_to  # given again on resuming: the state folder may have moved
        self.tf = TfBuffer()
        self.place = Placement(self.tf)
        self.stats = RunStats()
        self.events: list[HarEvent] = []
        heat = config.heatmap and sink is not None
        self.model: ThesisStream | PresenceModel = (
            ThesisStream(config.regions, heat)
            if config.method == "thesis"
            else PresenceModel(config.presence, heat)
        )
        # the presence method decides each position once: decided rows may go to disk
        self.store = PositionStore(spill=isinstance(self.model, PresenceModel), path=spill_to)
        self.occupancy: OccupancyMap | None = (
            OccupancyMap.from_yaml(config.map_file) if config.map_file else None
        )
        self._logged = 0  # store rows [0, _logged) went to the sink
        self._pending: deque[_Pending] = deque()
        self._period = Periods()  # seconds each message stands for, per sensor
        self._images_seen = 0
        self._next_robot: int | None = None
        self._laser = LaserPeople(config.leg_model, config.leg_threshold, config.lone_legs)
        # presence with max_range auto: each sensor's reach is its own (presence/reach.py)
        self._sensor_reach = isinstance(self.model, PresenceModel) and config.presence.sensor_reach
        gap = int(NS / config.scan_log_hz) if config.scan_log_hz > 0 else 1 << 62
        self._laser_stage = LaserStage(
            self._laser,
            tracked=isinstance(self.model, PresenceModel),
            scan_every=config.scan_every,
            reach=None if self._sensor_reach else config.presence.reach,
            views=self.model.wants_views,
            log_gap_ns=gap if sink is not None else None,
            periods=self._period,
            lone_legs=config.lone_legs,
        )
        self._camera: CameraStage | None = None
        # where the pass stands (bag time ns): its start, the message last read, the next
        # processing of the queue and the next re-clustering
        self._start = self._now = self._next_drain = self._next_cluster = 0
        self._last_recluster_t = 0
        self._last_recluster_n = 0
        self.topics: dict[str, list[str]] = {}
        self._unusable: dict[str, tuple[int, str]] = {}  # topic: (images skipped, first reason)

    # -- setup ---------------------------------------------------------------------------

    def _image_detector(self) -> str:
        if self.cfg.detector:
            return self.cfg.detector
        if self.cfg.model is not None:
            return "onnx"
        return "depth" if "depth" in self.topics else "hog"

    # -- the pass ------------------------------------------------------------------------

    def run(self, paths: Iterable[str | Path]) -> RunResult:
        """Stream the recordings once and return the final state."""
        with Recording(paths) as rec:
            return self.run_source(rec)

    def run_source(self, rec: MessageSource, resume: dict[str, Any] | None = None) -> RunResult:
        """Stream a source of messages (finished recordings, or ones being written) to its
        end and return the final state; ``resume``: a :meth:`state` saved at a checkpoint,
        the source giving the messages after it."""
        wall = time.perf_counter()
        if resume is None:
            self._begin(rec)
        else:
            self.__dict__.update(resume)
        role_of = {t: role for role, ts in self.topics.items() for t in ts}
        start, end = self._start, rec.end_ns
        every = int(self.cfg.recluster_every * NS)
        latency = int(self.cfg.latency * NS)
        try:
            for m in rec.messages(set(role_of)):
                self._now = now = m.t_ns
                self._on_message(m, role_of[m.topic])
                if now >= self._next_drain:
                    self._drain(now - latency)
                    self._next_drain = now + self._tick()
                    if self.progress:
                        self.progress(now, start, max(end, rec.end_ns), self.store.n)
                if now < self._next_cluster + latency:
                    continue
                while now >= self._next_cluster + latency:
                    self._drain(self._next_cluster)
                    self._recluster(self._next_cluster)
                    self._next_cluster += every
                    idle = (now - latency - self._next_cluster) // every
                    if idle > MAX_IDLE_RECLUSTERS:  # a jump in bag time: no message in
                        self._next_cluster += idle * every  # between, nothing to re-cluster
                if self.checkpoint:
                    self.checkpoint(self, False)
        except KeyboardInterrupt:
            self.stats.interrupted = True
        else:
            if self.checkpoint:  # every message read: a watch started again goes on from here
                self.checkpoint(self, True)
        now = self._now
        # the last messages wait for no newer TF: the newest transforms serve for them
        self.tf.tolerance_ns = max(self.tf.tolerance_ns, latency)
        self._drain(None)
        for topic, (n, first) in self._unusable.items():
            warnings.warn(f"{topic}: {n:,} message(s) unusable and skipped ({first})", stacklevel=2)
        end_t = max(now, start)
        self._recluster(end_t, final=True)
        self.stats.leg_model = self._laser.name
        self.stats.world_frame = self.place.world_name
        self.stats.reach_m = self._reach_used()
        if self.progress:
            self.progress(end_t, start, max(end, rec.end_ns), self.store.n)
        self.stats.seconds = time.perf_counter() - wall
        end = max(end, rec.end_ns)
        result = self._result()
        self.store.close()
        return RunResult(result, self.events, self.stats, start, end, self.topics)

    def _begin(self, rec: MessageSource) -> None:
        """The plan of a new pass: the topics it reads and its first bag time."""
        self.topics = plan_topics(rec.topics, self.cfg, with_map=self.occupancy is None)
        if not any(r in self.topics for r in ("camera", "depth", "scan", "positions")):
            raise SourceError(
                f"nothing to detect people in: no {'/'.join(self.cfg.sources)} topic "
                "(see harstream info)"
            )
        if "camera" in self.topics or "depth" in self.topics:
            detector = self._image_detector()
            if detector == "depth" and "depth" not in self.topics:
                raise SourceError("the depth detector needs a depth image topic")
            self._camera = CameraStage(
                detector,
                self.cfg.model,
                self.cfg.camera_every,
                self.cfg.presence.reach,
                self.model.wants_views,
                self._period,
            )
        self._start = self._now = start = int(rec.start_ns or 0)
        self._next_cluster = start + int(self.cfg.recluster_every * NS)
        self._last_recluster_t = start
        self._next_robot = start
        self._next_drain = start + TICK_NS

    @property
    def bag_time(self) -> int:
        """The bag time (ns) of the message last read."""
        return self._now

    def state(self) -> dict[str, Any]:
        """What the pass has learnt and where it stands, as data to save (see
        :mod:`harstream.engine.checkpoint`; the live parts are :meth:`externals`)."""
        return {k: v for k, v in self.__dict__.items() if k not in self.EXTERNAL}

    def externals(self) -> dict[str, Any]:
        """The live parts a saved state refers to and is given again on reading (the position
        file's path among them: a state folder may have moved)."""
        return {k: getattr(self, k) for k in self.EXTERNAL if getattr(self, k) is not None}

    def _on_message(self, m: Message, role: str) -> None:
        self.stats.messages[role] = self.stats.messages.get(role, 0) + 1
        if role in ("tf", "tf_static"):
            self.tf.add_message(m.msg, static=role == "tf_static")
        elif role == "camera_info":
            if self._camera is not None:
                self._camera.camera_info(m.msg)
        elif role == "map":
            self.occupancy = convert.occupancy_grid(m.msg)
            if self.sink:
                self.sink.map(m.t_ns, self.occupancy)
        else:
            if role in ("camera", "depth") and self._camera is not None:
                self._camera.arrived(role, m.msg)
            self._pending.append(_Pending(m.t_ns, role, m.topic, m.msg))

    def _tick(self) -> int:
        """Bag time to the next processing of the queue."""
        return SCAN_TICK_NS if self._camera is None and self._laser.settled else TICK_NS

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
        primary = "camera" if self._camera is None else self._camera.primary
        for p in batch:
            try:
                if p.role == "camera":
                    self._on_rgb(p.msg)
                if p.role == primary:
                    self._on_frame(p.msg, p.role)
            except SourceError as err:  # one damaged image does not end a long run
                n, first = self._unusable.get(p.topic, (0, str(err)))
                self._unusable[p.topic] = (n + 1, first)
        given = [p for p in batch if p.role == "positions"]
        if given:
            self._on_given(given)

    def _add(
        self,
        source: str,
        t_ns: IntArray,
        xy: FloatArray,
        score: FloatArray,
        reason: Any,
        seconds: FloatArray,
        robot: FloatArray | None = None,
        known: IntArray | None = None,
        limit: FloatArray | None = None,
    ) -> npt.NDArray[np.bool_]:
        """Pre-process a batch of world positions (the robot's place at each: TF's when not
        given), store it, give the valid ones to the model (with their track ids, when
        ``known``); returns which were valid. ``limit``: each one's range limit where the
        sensor sets it."""
        if len(t_ns) == 0:
            return np.zeros(0, bool)
        if robot is None:
            robot = self.place.robot_xy(t_ns)
        obs = Observations.create(t_ns, xy, source, robot, score)
        status = preprocess(
            obs,
            max_range=self._range_limit(source, limit),
            occupancy=self.occupancy if self.cfg.map_limit else None,
        )
        codes = status_codes(status)
        if reason is not None:
            codes = np.where(reason >= 0, reason, codes).astype(np.int8)
        first = self.store.n
        self.store.append(obs, SOURCE_NAMES.index(source), codes)
        self.stats.detections[source] = self.stats.detections.get(source, 0) + len(t_ns)
        valid = np.asarray(codes == KEPT_CODE, bool)
        ok = np.flatnonzero(valid)
        if len(ok):
            self.model.detect(
                source,
                first + ok,
                obs.t_ns[ok],
                obs.xy[ok],
                seconds[ok],
                None if known is None else np.asarray(known)[ok],
            )
        return valid

    # -- perception -------------------------------------------------------------------------

    def _on_scans(self, msgs: list[Any]) -> None:
        """A batch of scans: the laser stage's people, views and scans to draw, routed."""
        got = self._laser_stage(msgs, self.place)
        if got is None:
            return
        self.stats.scans += got.n_scans
        if got.views:
            self.model.observe(got.views, np.array(got.view_s), np.array(got.view_t, np.int64))
        if len(got.t_ns):
            reason = np.where(got.unplaced, STATUS_CODE["no_tf"], -1).astype(np.int8)
            self._add(
                "laser",
                got.t_ns,
                got.xy,
                got.score,
                reason,
                got.seconds,
                known=got.track,
                limit=got.reach,
            )
        if self.sink and got.drawn_t:
            self.sink.scans(np.array(got.drawn_t, np.int64), got.drawn)

    def _range_limit(self, source: str, limit: FloatArray | None) -> Any:
        """The range limit of a batch of positions: the method's, or each sensor's own (a
        laser's reach per scan, none for a detector harstream does not run, 5 m for a
        camera)."""
        if not isinstance(self.model, PresenceModel):
            return self.cfg.regions.max_range
        if not self._sensor_reach:
            return self.cfg.presence.range_limit
        if source == "laser" and limit is not None and len(limit):
            return limit
        return None if source == "positions" else self.cfg.presence.reach

    def _reach_used(self) -> dict[str, float]:
        """Per sensor, the metres it was taken to observe (presence): each laser's (by frame),
        the given detector's, the camera's."""
        if not isinstance(self.model, PresenceModel):
            return {}
        out = {f"laser {f}": round(m, 2) for f, m in self._laser_stage.reach_by_frame.items()}
        if "positions" in self.topics:
            out["positions"] = round(float(self.model.given_reach), 2)
        if self._camera is not None:
            out["camera"] = round(float(self.cfg.presence.reach), 2)
        return out

    def _sample_robot(self, until: int) -> None:
        """Robot poses from TF every ROBOT_NS of bag time up to ``until``, to the sink."""
        if self.sink is None or not self.tf.frames or self.place.base() is None:
            return
        if self._next_robot is None or until - self._next_robot > ROBOT_GAP_NS:
            self._next_robot = until  # a jump in bag time (a gap, or a stamp from 1970)
        times = np.arange(self._next_robot, until + 1, ROBOT_NS, dtype=np.int64)
        if len(times) == 0:
            return
        self._next_robot = int(times[-1]) + ROBOT_NS
        poses = self.place.poses(times)
        ok = np.isfinite(poses).all(axis=1)
        if ok.any():
            self.sink.robot(times[ok], poses[ok])

    def _on_rgb(self, msg: Any) -> None:
        self._images_seen += 1
        every = self.cfg.image_every
        if self.sink is None or every == 0 or (self._images_seen - 1) % every:
            return
        self.sink.image(convert.stamp_ns(msg.header), jpeg(msg))

    def _on_frame(self, msg: Any, role: str) -> None:
        """One camera frame: the camera stage's people, view and boxes, routed."""
        assert self._camera is not None
        got = self._camera(msg, role, self.place)
        if got is None:
            return
        self.stats.frames += 1
        if got.view is not None:
            self.model.observe([got.view], np.array([got.view_s]), np.array([got.stamp]))
        if self.sink is not None and got.drawn_at is not None:
            self.sink.boxes(got.drawn_at, got.boxes)
        if len(got.t_ns) == 0:
            return
        reason = np.full(len(got.t_ns), -1, np.int8)
        reason[got.no_depth] = STATUS_CODE["no_depth"]
        reason[got.no_tf] = STATUS_CODE["no_tf"]
        self._add("camera", got.t_ns, got.xy, got.score, reason, got.seconds)

    def _on_given(self, batch: list[_Pending]) -> None:
        """Positions already in the recording; for the presence method, each message also saw
        what the map lets the robot see round it."""
        g = place_given(batch, self.place, self._period)
        poses = self.place.poses(g.stamps)  # the robot at every message, once
        valid = np.zeros(0, bool)
        if len(g.t_ns):
            reason = np.where(g.no_tf, STATUS_CODE["no_tf"], -1).astype(np.int8)
            robot = poses[np.repeat(np.arange(len(g.spans)), [b - a for a, b in g.spans]), :2]
            valid = self._add("positions", g.t_ns, g.xy, g.score, reason, g.seconds, robot)
        if isinstance(self.model, PresenceModel) and g.spans:
            seen = [g.xy[a:b][valid[a:b]] if b > a else np.zeros((0, 2)) for a, b in g.spans]
            self.model.observe_discs(poses, g.periods, g.stamps, self.occupancy, seen)

    # -- regions ---------------------------------------------------------------------------------

    def _recluster(self, t_ns: int, final: bool = False) -> None:
        """The region model's update at bag time t: statuses, HARs, evidence."""
        up: RegionUpdate = self.model.update(t_ns, final)
        store = self.store
        if len(up.rows):
            store.decide(up.rows, up.status, up.track)
        self.events += up.events
        self.stats.reclusterings += 1
        if self.sink is None:
            store.spill_upto(store.decided_upto(store.base))
            return
        n = store.n
        k = store.decided_upto(self._logged)
        self.sink.positions(*store.rows(slice(self._logged, k)))
        self._logged = k
        store.spill_upto(k)
        span = (t_ns - self._last_recluster_t) / NS if self._last_recluster_t else 0.0
        rate = (n - self._last_recluster_n) / span if span > 0 else 0.0
        self._last_recluster_t, self._last_recluster_n = t_ns, n
        method = "thesis" if isinstance(self.model, ThesisStream) else "presence"
        self.sink.regions(
            t_ns,
            Clustering(
                t_ns,
                up.hars,
                up.events,
                n,
                up.n_valid,
                up.n_used,
                up.heatmaps,
                rate,
                method,
                up.forecasts,
            ),
        )

    def _result(self) -> RegionsResult | PresenceResult:
        obs = self.store.observations()
        status = self.store.names()
        if isinstance(self.model, ThesisStream):
            out: RegionsResult | PresenceResult = self.model.result(obs, status)
        else:
            out = self.model.result(obs, status, self.store.tracks())
        out.seconds = {"run": self.stats.seconds}
        return out
