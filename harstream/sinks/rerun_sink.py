"""Runs and regions to a Rerun ``.rrd`` keyed by bag time (rerun-sdk 0.41); its look is in
:mod:`style`, its views in :mod:`blueprint`.

One explicit RecordingStream, no wall-clock timeline and no start-time property, so the same
input gives the same file content. Bulk rows (positions, scans, robot samples) go by
``send_columns`` in blocks of about 1,000 rows; the entity paths live in :mod:`entities`.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import rerun as rr
import rerun.blueprint as rrb

from harstream.engine.contracts import Clustering
from harstream.engine.regions import RegionsResult
from harstream.engine.store import STATUS_CODE
from harstream.errors import SinkError
from harstream.geometry.occupancy import OccupancyMap
from harstream.observation import FloatArray, IntArray
from harstream.sinks import blueprint_sender as blueprints
from harstream.sinks import entities as E
from harstream.sinks.blueprint import default_blueprint, legend
from harstream.sinks.files import free_space, put_in_place, side_name
from harstream.sinks.rerun_draw import (
    BLOCK,
    at_time,
    grid_map,
    log_hars,
    log_statics,
    log_status_context,
    send_har_rates,
    send_positions,
    time_column,
)
from harstream.sinks.style import (
    ARROW_M,
    HEATMAP_OPACITY,
    HEATMAP_Z,
    HEATMAPS,
)

PARTIAL = ".partial"  # an .rrd being written: NAME.rrd.partial, renamed at the end


def open_recording(
    path: str | Path, recording_id: str, blueprint: rrb.Blueprint | None = None
) -> rr.RecordingStream:
    """A RecordingStream saving to ``path``, with bag time as its only timeline."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    rec = rr.RecordingStream("harstream", recording_id=recording_id, send_properties=False)
    rec.set_log_time_enabled(False)
    blueprints.save(rec, path, blueprint)
    return rec


LIVE_FLUSH_S = 10.0  # seconds the end of a live stream waits for its viewer


class RerunSink:
    """The streaming engine's evidence as an ``.rrd`` (see :class:`harstream.engine.stream.Sink`).

    Args:
        path: the ``.rrd`` to write.
        recording_id: fixed id (same input -> same file content).
        live: Rerun sinks to stream to as well, as a recording of their own
            (``rr.GrpcSink`` to a viewer, ``rr.GrpcServerSink`` for viewers to connect to).
    """

    def __init__(
        self,
        path: str | Path,
        recording_id: str = "harstream",
        live: list[Any] | None = None,
    ) -> None:
        self.counts: dict[str, int] = {}
        self._extent: tuple[float, float, float, float] | None = None  # the map's
        self._seen = np.array([np.inf, np.inf, -np.inf, -np.inf])  # robot and positions
        self._map: Any = None  # the last map's GridMap, for every new file
        self._occupancy: OccupancyMap | None = None  # and the map it was made of
        self._live: rr.RecordingStream | None = None
        self._robot: list[tuple[IntArray, FloatArray]] = []  # samples not sent yet
        if live:  # a stream of its own: files may come and go (segments), it goes on
            self._live = rr.RecordingStream(
                "harstream", recording_id=recording_id, send_properties=False
            )
            self._live.set_log_time_enabled(False)
            self._live.set_sinks(*live, default_blueprint=default_blueprint())
            log_statics(self._live)
        self._open(Path(path), recording_id)

    def _next_file(self, path: Path) -> None:
        """Go on in the file ``path`` (a segment): the same stream moves to it (rerun 0.41
        keeps megabytes of every stream made, after it is closed: a stream per hour's file
        grew a watch by ~3 MB an hour), and the file it leaves is put in place."""
        done_partial, done = self.partial, self.path
        self._end_file()
        self._open(path, "")
        put_in_place(done_partial, done)

    def _open(self, path: Path, recording_id: str) -> None:
        """Start writing the file ``path`` (as ``NAME.rrd.partial``), its statics first."""
        self._rates_done: dict[int, int | None] = {}  # HAR id -> the last bin end drawn here
        self.path = path
        self.partial = side_name(path, PARTIAL)
        camera = "image" in self.counts or not self.counts  # unknown yet: room for one
        blueprint = default_blueprint(self.extent(), camera)
        try:
            if not hasattr(self, "_file"):
                self._file = open_recording(self.partial, recording_id, blueprint)
            else:  # the next file of the same stream (the last one closes as it moves on)
                blueprints.save(self._file, self.partial, blueprint)
        except (OSError, RuntimeError, ValueError) as err:
            raise SinkError(f"cannot write {path}: {err}") from err
        log_statics(self._file)
        if self._map is not None:
            self._file.log(E.MAP, self._map, static=True)
        self.rec: Any = self._file if self._live is None else _Tee(self._file, self._live)

    def _count(self, what: str, n: int = 1) -> None:
        self.counts[what] = self.counts.get(what, 0) + n

    def map(self, t_ns: int, occupancy: OccupancyMap) -> None:
        """The occupancy grid, static (a newer map replaces it)."""
        h, w = occupancy.data.shape
        ox, oy, yaw = occupancy.origin
        c, s, r = math.cos(yaw), math.sin(yaw), occupancy.resolution
        xs = [ox + r * (c * u - s * v) for u in (0, w) for v in (0, h)]
        ys = [oy + r * (s * u + c * v) for u in (0, w) for v in (0, h)]
        self._extent = (min(xs), min(ys), max(xs), max(ys))  # for the top-down view
        cells = np.ascontiguousarray(occupancy.data).view(np.uint8)
        self._map = grid_map(cells, r, (ox, oy, -0.01), yaw, rr.components.Colormap.RvizMap)
        self._occupancy = occupancy
        self.rec.log(E.MAP, self._map, static=True)
        self._count("map")

    def state(self) -> dict[str, Any]:
        """What a pass saved at a checkpoint keeps of the sink (data; see :meth:`resume`)."""
        return {
            "counts": dict(self.counts),
            "seen": self._seen.copy(),
            "occupancy": self._occupancy,
            "robot": list(self._robot),
        }

    def resume(self, state: dict[str, Any]) -> None:
        """Go on from a saved :meth:`state` in the file now open (the map logged in it)."""
        if state["occupancy"] is not None:
            self.map(0, state["occupancy"])
        self.counts, self._seen = dict(state["counts"]), np.array(state["seen"])
        self._robot = list(state["robot"])

    def image(self, t_ns: int, jpeg: bytes) -> None:
        """One camera frame as JPEG."""
        at_time(self.rec, t_ns)
        self.rec.log(E.IMAGE, rr.EncodedImage(contents=jpeg, media_type="image/jpeg"))
        self._count("image")

    def boxes(self, t_ns: int, boxes: FloatArray) -> None:
        """The person boxes of a frame (pixels), scores as labels; none clears the last ones."""
        at_time(self.rec, t_ns)
        b = np.asarray(boxes, dtype=np.float64).reshape(-1, 5)
        self.rec.log(
            E.BOXES,
            rr.Boxes2D(
                array=b[:, :4],
                array_format=rr.Box2DFormat.XYXY,
                labels=[f"{s:.2f}" for s in b[:, 4].tolist()],
            ),
        )
        self._count("boxes")

    def scans(self, t_ns: IntArray, points: list[FloatArray]) -> None:
        """Scans as world-frame points (the engine decimates them)."""
        if not points:
            return
        xyz = np.concatenate([np.column_stack([p, np.full(len(p), 0.3)]) for p in points])
        self.rec.send_columns(
            E.SCAN,
            indexes=[time_column(t_ns)],
            columns=rr.Points3D.columns(positions=xyz).partition([len(p) for p in points]),
        )
        self._count("scan", len(points))

    def robot(self, t_ns: IntArray, poses: FloatArray) -> None:
        """Robot (x, y, yaw) samples: heading arrow and path. They are sent in blocks (at
        each re-clustering, or every BLOCK samples): every send is a chunk, and the file's
        footer keeps a few kilobytes per chunk in memory until the file is closed."""
        self._see(poses[:, :2])
        self._robot.append((np.asarray(t_ns, np.int64), np.asarray(poses, np.float64)))
        self._count("robot", len(t_ns))
        if sum(len(t) for t, _ in self._robot) >= BLOCK:
            self._send_robot()

    def _send_robot(self) -> None:
        if not self._robot:
            return
        t = np.concatenate([a for a, _ in self._robot])
        p = np.concatenate([b for _, b in self._robot])
        self._robot = []
        origin = np.column_stack([p[:, :2], np.zeros(len(p))])
        vec = np.column_stack(
            [ARROW_M * np.cos(p[:, 2]), ARROW_M * np.sin(p[:, 2]), np.zeros(len(p))]
        )
        ones = np.ones(len(p), int)
        self.rec.send_columns(
            E.ROBOT,
            indexes=[time_column(t)],
            columns=rr.Arrows3D.columns(origins=origin, vectors=vec).partition(ones),
        )
        self.rec.send_columns(
            E.ROBOT_PATH,
            indexes=[time_column(t)],
            columns=rr.Points3D.columns(positions=origin).partition(ones),
        )

    def positions(self, t_ns: IntArray, xy: FloatArray, status: npt.NDArray[np.int8]) -> None:
        """Positions with the status they had at the re-clustering that followed them."""
        self._see(xy)
        send_positions(self.rec, t_ns, xy, status)
        self._count("positions", len(t_ns))

    def regions(self, t_ns: int, c: Clustering) -> None:
        """A re-clustering: outlines, table, heatmap, events and metrics at bag time ``t_ns``."""
        self._send_robot()
        log_hars(self.rec, c.hars, t_ns, self.extent())
        for name, h in c.heatmaps.items():
            u8 = (np.clip(h.values / h.top, 0.0, 1.0) * 255).astype(np.uint8)
            xyz = (h.origin[0], h.origin[1], HEATMAP_Z[name])
            viridis = rr.components.Colormap.Viridis
            self.rec.log(
                HEATMAPS[name], grid_map(u8, h.cell, xyz, 0.0, viridis, HEATMAP_OPACITY[name])
            )
        self.rec.log(
            E.LEGEND, rr.TextDocument(legend(c.heatmaps), media_type=rr.MediaType.MARKDOWN)
        )
        for ev in c.events:
            self.rec.log(E.EVENTS, rr.TextLog(ev.describe(), level=rr.TextLogLevel.INFO))
        used = "kept" if c.method == "thesis" else "dwell"
        self.rec.log(
            E.EVENTS,
            rr.TextLog(
                f"re-clustered: {len(c.hars)} HARs, {c.n_kept:,} of {c.n_valid:,} valid "
                f"positions {used}",
                level=rr.TextLogLevel.DEBUG,
            ),
        )
        self.rec.log(E.METRIC_RATE, rr.Scalars(c.positions_per_s))
        frac = c.n_kept / c.n_valid if c.n_valid else math.nan
        self.rec.log(E.METRIC_KEPT, rr.Scalars(frac))
        self.rec.log(E.METRIC_HARS, rr.Scalars(float(len(c.hars))))
        for har_id, f in c.forecasts.items():  # each bin once, as its time passes
            done = self._rates_done.get(har_id)
            self._rates_done[har_id] = send_har_rates(
                self.rec, har_id, f, t_ns, self._series_since(), done
            )
        self._count("regions")

    def _series_since(self) -> int | None:
        """The earliest bag time this file takes HARs' rates at (None: any)."""
        return None

    def _see(self, xy: FloatArray) -> None:
        ok = xy[np.isfinite(xy).all(axis=1)]
        if len(ok):
            lo, hi = ok.min(axis=0), ok.max(axis=0)
            self._seen = np.concatenate(
                [np.minimum(self._seen[:2], lo), np.maximum(self._seen[2:], hi)]
            )

    def extent(self) -> tuple[float, float, float, float] | None:
        """What the top-down view is fitted to: the map, else where the robot and the
        positions were (a metre around them), else None (nothing seen yet)."""
        if self._extent is not None:
            return self._extent
        if not np.isfinite(self._seen).all():
            return None
        x0, y0, x1, y1 = self._seen.tolist()
        return (x0 - 1.0, y0 - 1.0, x1 + 1.0, y1 + 1.0)

    def close(self, complete: bool = True) -> None:
        """Flush and close the file, written as ``NAME.rrd.partial``; ``complete`` (a run that
        ended, or was interrupted and wrote what it had) renames it to ``NAME.rrd``, else it
        stays ``.partial`` beside the earlier ``NAME.rrd``, which is left as it was."""
        self._close_file(complete)
        if self._live is not None:
            try:
                camera = "image" in self.counts
                blueprints.send(self._live, default_blueprint(self.extent(), camera))
                self._live.flush(timeout_sec=LIVE_FLUSH_S)  # a viewer gone: not forever
                self._live.disconnect()
            except (OSError, RuntimeError) as err:  # a viewer gone is no reason to fail
                warnings.warn(f"the live stream ended badly: {err}", stacklevel=2)

    def _close_file(self, complete: bool) -> None:
        self._end_file()
        try:
            self._file.disconnect()
        except (OSError, RuntimeError) as err:
            raise SinkError(
                f"cannot write {self.partial}: {err}{free_space(self.partial)}"
            ) from err
        if complete:
            put_in_place(self.partial, self.path)

    def _end_file(self) -> None:
        """What the file still needs, written out: the robot samples held, and the blueprint
        again, now that the map and the sensors are known."""
        try:
            self._send_robot()
            blueprints.send(self._file, default_blueprint(self.extent(), "image" in self.counts))
            self._file.flush()
        except (OSError, RuntimeError) as err:
            raise SinkError(
                f"cannot write {self.partial}: {err}{free_space(self.partial)}"
            ) from err


class _Tee:
    """Two recording streams as one: what is logged goes to both (a file and a live one)."""

    def __init__(self, *recs: rr.RecordingStream) -> None:
        self.recs = recs

    def __getattr__(self, name: str) -> Any:
        def each(*args: Any, **kwargs: Any) -> None:
            for r in self.recs:
                getattr(r, name)(*args, **kwargs)

        return each


def write_regions_rrd(
    path: str | Path, result: RegionsResult, recording_id: str = "harstream"
) -> None:
    """The positions and final HARs of a regions run, as one ``.rrd`` file."""
    partial = side_name(path, PARTIAL)
    try:
        xy = result.obs.xy[np.isfinite(result.obs.xy).all(axis=1)]
        extent = (*xy.min(axis=0).tolist(), *xy.max(axis=0).tolist()) if len(xy) else None
        rec = open_recording(partial, recording_id, default_blueprint(extent, False, False))
        log_status_context(rec)
        codes = np.array([STATUS_CODE[s] for s in result.status.tolist()], np.int8)
        send_positions(rec, result.obs.t_ns, result.obs.xy, codes)
        if len(result.obs):
            log_hars(rec, result.hars, int(result.obs.t_ns.max()), extent)
        rec.flush()
        rec.disconnect()
    except (OSError, RuntimeError, ValueError) as err:
        raise SinkError(f"cannot write {path}: {err}") from err
    put_in_place(partial, Path(path))
