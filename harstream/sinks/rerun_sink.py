"""Runs and regions to a Rerun ``.rrd`` keyed by bag time (rerun-sdk 0.41).

One explicit RecordingStream, no wall-clock timeline and no start-time property, so the same
input gives the same file content. Bulk rows (positions, scans, robot samples) go by
``send_columns`` in blocks of about 1,000 rows; the entity paths live in :mod:`entities`.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import numpy.typing as npt
import rerun as rr
import rerun.blueprint as rrb

from harstream.clustering.hars import Har
from harstream.engine.regions import RegionsResult
from harstream.engine.store import STATUS_CODE, STATUS_NAMES
from harstream.engine.stream import Clustering
from harstream.errors import SinkError
from harstream.geometry.occupancy import OccupancyMap
from harstream.observation import FloatArray, IntArray
from harstream.sinks import entities as E
from harstream.sinks.files import free_space, put_in_place, side_name

BLOCK = 1000
STATUS_COLORS = {
    "kept": (40, 170, 70),
    "filtered": (230, 150, 30),
    "non_finite": (120, 120, 120),
    "out_of_range": (150, 150, 150),
    "outside_map": (110, 110, 140),
    "occupied": (140, 110, 110),
    "no_depth": (90, 90, 90),
    "no_tf": (90, 90, 90),
    "dwell": (40, 170, 70),
    "transit": (70, 140, 230),
}
HEATMAPS = {"density": E.DENSITY, "coverage": E.COVERAGE, "rate": E.RATE}
HEATMAP_OPACITY = {"density": 0.55, "coverage": 0.35, "rate": 0.55}
HEATMAP_Z = {"density": 0.0, "coverage": -0.005, "rate": 0.005}  # coverage under, rate on top
DECIDED = {
    "kept": E.POSITIONS_KEPT,
    "filtered": E.POSITIONS_FILTERED,
    "dwell": E.POSITIONS_DWELL,
    "transit": E.POSITIONS_TRANSIT,
}
POSITION_PATHS = (*DECIDED.values(), E.POSITIONS_REJECTED)
HAR_COLOR = (220, 40, 40)
PARTIAL = ".partial"  # an .rrd being written: NAME.rrd.partial, renamed at the end
SCAN_COLOR = (60, 120, 230)


def open_recording(
    path: str | Path, recording_id: str, blueprint: rrb.Blueprint | None = None
) -> rr.RecordingStream:
    """A RecordingStream saving to ``path``, with bag time as its only timeline."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    rec = rr.RecordingStream("harstream", recording_id=recording_id, send_properties=False)
    rec.set_log_time_enabled(False)
    rec.save(str(path), default_blueprint=blueprint)
    return rec


def _time(t_ns: IntArray) -> rr.TimeColumn:
    return rr.TimeColumn(E.TIMELINE, timestamp=np.asarray(t_ns, np.int64).astype("datetime64[ns]"))


def _at(rec: rr.RecordingStream, t_ns: int) -> None:
    rec.set_time(E.TIMELINE, timestamp=np.datetime64(int(t_ns), "ns"))


def log_status_context(rec: rr.RecordingStream) -> None:
    """Class id -> label and colour of every position status (static, on world/positions)."""
    rec.log(
        E.POSITIONS,
        rr.AnnotationContext(
            [
                rr.AnnotationInfo(id=k, label=name, color=STATUS_COLORS[name])
                for k, name in enumerate(STATUS_NAMES)
            ]
        ),
        static=True,
    )
    for path in POSITION_PATHS:  # the annotation context is the legend: no text per point
        rec.log(path, rr.Points3D.from_fields(radii=[0.05], show_labels=False), static=True)


def send_positions(
    rec: rr.RecordingStream, t_ns: IntArray, xy: FloatArray, codes: npt.NDArray[np.int8]
) -> None:
    """Each drawable position at its own bag time, under kept / filtered (thesis), dwell /
    transit (presence) or rejected, with its status as class id (rejected positions with no
    coordinates cannot be drawn)."""
    finite = np.isfinite(xy).all(axis=1)
    groups = {path: codes == STATUS_CODE[name] for name, path in DECIDED.items()}
    groups[E.POSITIONS_REJECTED] = ~np.isin(codes, [STATUS_CODE[k] for k in DECIDED])
    for path, mask in groups.items():
        idx = np.flatnonzero(mask & finite)
        for s in range(0, len(idx), BLOCK):
            block = idx[s : s + BLOCK]
            xyz = np.column_stack([xy[block], np.zeros(len(block))])
            rec.send_columns(
                path,
                indexes=[_time(t_ns[block])],
                columns=rr.Points3D.columns(
                    positions=xyz, class_ids=codes[block].astype(np.uint16)
                ).partition(np.ones(len(block), int)),
            )


def har_label(h: Har) -> str:
    """The one label a HAR's outline carries: ``HAR 3 · 1.8 m² · 41 min`` (minutes of dwell;
    the thesis method, which has none, gives its number of positions instead)."""
    what = f"{h.dwell_s / 60:.0f} min" if math.isfinite(h.dwell_s) else f"{h.n_positions} positions"
    return f"HAR {h.id} · {h.area_m2:.1f} m² · {what}"


def log_hars(rec: rr.RecordingStream, hars: list[Har], t_ns: int) -> None:
    """HAR outlines (closed, at z = 0) labelled once each (:func:`har_label`), and a markdown
    table, at bag time ``t_ns`` (an empty list clears the outlines)."""
    _at(rec, t_ns)
    strips = [
        np.column_stack([np.vstack([h.polygon, h.polygon[:1]]), np.full(len(h.polygon) + 1, 0.02)])
        for h in hars
    ]
    rec.log(
        E.HARS,
        rr.LineStrips3D(
            strips, labels=[har_label(h) for h in hars], colors=[HAR_COLOR], radii=[0.06]
        ),
    )
    presence = any(math.isfinite(h.rate) for h in hars)
    head = "| id | centroid x (m) | centroid y (m) | area (m²) | positions |"
    line = "|---:|---:|---:|---:|---:|"
    if presence:
        head += " dwell (min) | observed (min) | rate | rate ≥ (95 %) |"
        line += "---:|---:|---:|---:|"
    rows = [head + " first seen | last seen |", line + "---|---|"]
    for h in hars:
        row = (
            f"| {h.id} | {h.centroid[0]:.2f} | {h.centroid[1]:.2f} | {h.area_m2:.2f} | "
            f"{h.n_positions} |"
        )
        if presence:
            row += (
                f" {h.dwell_s / 60:.1f} | {h.observed_s / 60:.1f} | {h.rate:.2f} | "
                f"{h.rate_low:.2f} |"
            )
        rows.append(row + f" {_iso(h.first_seen_ns)} | {_iso(h.last_seen_ns)} |")
    rec.log(
        E.HAR_TABLE,
        rr.TextDocument(
            f"### {len(hars)} HARs at {_iso(t_ns)}\n\n" + "\n".join(rows),
            media_type=rr.MediaType.MARKDOWN,
        ),
    )


def _iso(t_ns: int) -> str:
    return str(np.datetime64(int(t_ns), "ns").astype("datetime64[ms]")).replace("T", " ")


def default_blueprint(
    extent: tuple[float, float, float, float] | None = None, camera: bool = True
) -> rrb.Blueprint:
    """Camera view (when there is a camera), the map seen straight from above (fitted to
    ``extent``, x0, y0, x1, y1 metres, when known; positions and robot path as history), one
    plot per metric, the events and the HAR table; it opens following the end of the data."""
    history = rrb.VisibleTimeRanges(
        timeline=E.TIMELINE,
        start=rrb.TimeRangeBoundary.infinite(),
        end=rrb.TimeRangeBoundary.cursor_relative(),
    )
    eye = rrb.EyeControls3D(kind=rrb.Eye3DKind.Orbital)
    if extent is not None:
        x0, y0, x1, y1 = extent
        cx, cy, side = (x0 + x1) / 2, (y0 + y1) / 2, max(x1 - x0, y1 - y0, 1.0)
        eye = rrb.EyeControls3D(
            kind=rrb.Eye3DKind.Orbital,
            position=[cx, cy - 1e-3 * side, 1.1 * side],  # straight down, north up
            look_target=[cx, cy, 0.0],
            eye_up=[0.0, 1.0, 0.0],
        )
    world = rrb.Spatial3DView(
        origin=E.WORLD,
        name="map (top-down)",
        overrides={**dict.fromkeys(POSITION_PATHS, history), E.ROBOT_PATH: history},
        eye_controls=eye,
    )
    metrics = rrb.Vertical(
        rrb.TimeSeriesView(origin=E.METRIC_RATE, name="positions per second"),
        rrb.TimeSeriesView(origin=E.METRIC_KEPT, name="share kept or dwelling (0-1)"),
        rrb.TimeSeriesView(origin=E.METRIC_HARS, name="HARs"),
    )
    left = (
        rrb.Vertical(rrb.Spatial2DView(origin=E.CAMERA, name="camera"), metrics, row_shares=[3, 2])
        if camera
        else metrics
    )
    return rrb.Blueprint(
        rrb.Horizontal(
            left,
            rrb.Vertical(
                world,
                rrb.Horizontal(
                    rrb.TextLogView(origin=E.EVENTS, name="HAR events"),
                    rrb.TextDocumentView(origin=E.HAR_TABLE, name="HARs"),
                ),
                row_shares=[3, 1],
            ),
            column_shares=[2, 3],
        ),
        rrb.TimePanel(timeline=E.TIMELINE, play_state="following"),
        collapse_panels=False,
    )


class RerunSink:
    """The streaming engine's evidence as an ``.rrd`` (see :class:`harstream.engine.stream.Sink`).

    Args:
        path: the ``.rrd`` to write.
        recording_id: fixed id (same input -> same file content).
    """

    def __init__(
        self,
        path: str | Path,
        recording_id: str = "harstream",
    ) -> None:
        self.path = Path(path)
        self.partial = side_name(self.path, PARTIAL)
        try:
            self.rec = open_recording(self.partial, recording_id, default_blueprint())
        except (OSError, RuntimeError, ValueError) as err:
            raise SinkError(f"cannot write {path}: {err}") from err
        self.counts: dict[str, int] = {}
        self._extent: tuple[float, float, float, float] | None = None
        log_status_context(self.rec)
        self.rec.log(
            E.SCAN, rr.Points3D.from_fields(colors=[SCAN_COLOR], radii=[0.02]), static=True
        )
        self.rec.log(
            E.ROBOT_PATH, rr.Points3D.from_fields(colors=[(90, 90, 200)], radii=[0.03]), static=True
        )
        self.rec.log(E.BOXES, rr.Boxes2D.from_fields(colors=[(255, 60, 60)]), static=True)
        for path_, name in (
            (E.METRIC_RATE, "positions per second (bag time)"),
            (E.METRIC_KEPT, "share of valid positions kept (thesis) or dwelling (presence)"),
            (E.METRIC_HARS, "HARs"),
        ):
            self.rec.log(path_, rr.SeriesLines(names=name), static=True)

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
        self.rec.log(
            E.MAP,
            rr.GridMap(
                data=np.ascontiguousarray(occupancy.data).view(np.uint8).tobytes(),
                format=rr.components.ImageFormat(
                    width=w, height=h, color_model="L", channel_datatype="U8"
                ),
                cell_size=occupancy.resolution,
                translation=[ox, oy, -0.01],
                rotation_axis_angle=rr.RotationAxisAngle(axis=[0, 0, 1], angle=yaw),
                colormap=rr.components.Colormap.RvizMap,
            ),
            static=True,
        )
        self._count("map")

    def image(self, t_ns: int, jpeg: bytes) -> None:
        """One camera frame as JPEG."""
        _at(self.rec, t_ns)
        self.rec.log(E.IMAGE, rr.EncodedImage(contents=jpeg, media_type="image/jpeg"))
        self._count("image")

    def boxes(self, t_ns: int, boxes: FloatArray) -> None:
        """The person boxes of a frame (pixels), scores as labels; none clears the last ones."""
        _at(self.rec, t_ns)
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
            indexes=[_time(t_ns)],
            columns=rr.Points3D.columns(positions=xyz).partition([len(p) for p in points]),
        )
        self._count("scan", len(points))

    def robot(self, t_ns: IntArray, poses: FloatArray) -> None:
        """Robot (x, y, yaw) samples: heading arrow and path."""
        p, t = poses, t_ns
        origin = np.column_stack([p[:, :2], np.zeros(len(p))])
        vec = np.column_stack([0.6 * np.cos(p[:, 2]), 0.6 * np.sin(p[:, 2]), np.zeros(len(p))])
        ones = np.ones(len(p), int)
        self.rec.send_columns(
            E.ROBOT,
            indexes=[_time(t)],
            columns=rr.Arrows3D.columns(origins=origin, vectors=vec).partition(ones),
        )
        self.rec.send_columns(
            E.ROBOT_PATH,
            indexes=[_time(t)],
            columns=rr.Points3D.columns(positions=origin).partition(ones),
        )
        self._count("robot", len(t))

    def positions(self, t_ns: IntArray, xy: FloatArray, status: npt.NDArray[np.int8]) -> None:
        """Positions with the status they had at the re-clustering that followed them."""
        send_positions(self.rec, t_ns, xy, status)
        self._count("positions", len(t_ns))

    def regions(self, t_ns: int, c: Clustering) -> None:
        """A re-clustering: outlines, table, heatmap, events and metrics at bag time ``t_ns``."""
        log_hars(self.rec, c.hars, t_ns)
        for name, h in c.heatmaps.items():
            u8 = (np.clip(h.values / h.top, 0.0, 1.0) * 255).astype(np.uint8)
            hh, ww = u8.shape
            self.rec.log(
                HEATMAPS[name],
                rr.GridMap(
                    data=u8.tobytes(),
                    format=rr.components.ImageFormat(
                        width=ww, height=hh, color_model="L", channel_datatype="U8"
                    ),
                    cell_size=h.cell,
                    translation=[h.origin[0], h.origin[1], HEATMAP_Z[name]],
                    colormap=rr.components.Colormap.Viridis,
                    opacity=HEATMAP_OPACITY[name],
                ),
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
        self._count("regions")

    def close(self, complete: bool = True) -> None:
        """Flush and close the file, written as ``NAME.rrd.partial``; ``complete`` (a run that
        ended, or was interrupted and wrote what it had) renames it to ``NAME.rrd``, else it
        stays ``.partial`` beside the earlier ``NAME.rrd``, which is left as it was."""
        try:  # the blueprint again, now that the map and the sensors are known
            self.rec.send_blueprint(default_blueprint(self._extent, "image" in self.counts))
            self.rec.flush()
            self.rec.disconnect()
        except (OSError, RuntimeError) as err:
            raise SinkError(
                f"cannot write {self.partial}: {err}{free_space(self.partial)}"
            ) from err
        if complete:
            put_in_place(self.partial, self.path)


def write_regions_rrd(
    path: str | Path, result: RegionsResult, recording_id: str = "harstream"
) -> None:
    """The positions and final HARs of a regions run, as one ``.rrd`` file."""
    partial = side_name(path, PARTIAL)
    try:
        rec = open_recording(partial, recording_id)
        log_status_context(rec)
        codes = np.array([STATUS_CODE[s] for s in result.status.tolist()], np.int8)
        send_positions(rec, result.obs.t_ns, result.obs.xy, codes)
        if len(result.obs):
            log_hars(rec, result.hars, int(result.obs.t_ns.max()))
        rec.flush()
        rec.disconnect()
    except (OSError, RuntimeError, ValueError) as err:
        raise SinkError(f"cannot write {path}: {err}") from err
    put_in_place(partial, Path(path))
