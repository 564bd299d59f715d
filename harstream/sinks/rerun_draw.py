"""What each thing of a run looks like in Rerun (rerun-sdk 0.41): positions by status, HAR
outlines and labels, grid images (map, heatmaps), and the statics every file starts with. The
colours and sizes are in :mod:`style`, the entity paths in :mod:`entities`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt
import rerun as rr

from harstream.clustering.hars import Har
from harstream.engine.store import STATUS_CODE, STATUS_NAMES
from harstream.observation import FloatArray, IntArray
from harstream.sinks import entities as E
from harstream.sinks.blueprint import view_side
from harstream.sinks.labels import place_labels
from harstream.sinks.style import (
    ARROW_PT,
    DECIDED,
    HAR_COLOR,
    HAR_LINE_PT,
    LABEL_CHAR_PX,
    LABEL_LINE_PX,
    MAP_VIEW_PX,
    PATH_PT,
    POSITION_PATHS,
    POSITION_PT,
    ROBOT_COLOR,
    SCAN_COLOR,
    SCAN_PT,
    STATUS_COLORS,
)

BLOCK = 1000  # rows per send_columns


def time_column(t_ns: IntArray) -> rr.TimeColumn:
    return rr.TimeColumn(E.TIMELINE, timestamp=np.asarray(t_ns, np.int64).astype("datetime64[ns]"))


def at_time(rec: rr.RecordingStream, t_ns: int) -> None:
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
        rec.log(path, rr.Points3D.from_fields(radii=[POSITION_PT], show_labels=False), static=True)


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
                indexes=[time_column(t_ns[block])],
                columns=rr.Points3D.columns(
                    positions=xyz, class_ids=codes[block].astype(np.uint16)
                ).partition(np.ones(len(block), int)),
            )


def send_har_rates(
    rec: rr.RecordingStream,
    har_id: int,
    f: Any,
    t_ns: int,
    since_ns: int | None = None,
    done_ns: int | None = None,
) -> int | None:
    """A HAR's rate per time bin on the bag timeline, each at its bin's end (the last one at
    ``t_ns``, the update's time): the one observed (dwell / observed seconds, where it was
    watched) and FreMEn's expected rate — for the bins that end after ``done_ns`` (those
    already drawn) and at or after ``since_ns`` (a segment's start), every bin begun by
    ``t_ns``. Returns the last bin end drawn (``done_ns`` if none)."""
    step = int(f.bin_ns)
    at = np.minimum(f.starts_ns + step, t_ns)
    keep = (at >= (since_ns if since_ns is not None else at.min(initial=0))) & (f.starts_ns < t_ns)
    if done_ns is not None:
        keep &= at > done_ns
    if not keep.any():
        return done_ns
    seen = keep & np.isfinite(f.observed_s) & (np.nan_to_num(f.observed_s) > 0)
    observed = np.nan_to_num(f.dwell_s[seen]) / f.observed_s[seen]
    for path, t, v, style in (
        (f"{E.HAR_RATES}/{har_id}/observed", at[seen], observed, rr.SeriesPoints),
        (f"{E.HAR_RATES}/{har_id}/forecast", at[keep], f.rate[keep], rr.SeriesLines),
    ):
        if done_ns is None:
            rec.log(path, style(names=f"HAR {har_id} {path.rsplit('/', 1)[1]}"), static=True)
        for s in range(0, len(t), BLOCK):
            rec.send_columns(
                path,
                indexes=[time_column(t[s : s + BLOCK])],
                columns=rr.Scalars.columns(scalars=np.asarray(v[s : s + BLOCK], np.float64)),
            )
    return int(at[keep].max())


def har_label(h: Har) -> str:
    """The one label a HAR's outline carries: ``HAR 3 · 1.8 m² · 41 min`` (minutes of dwell;
    the thesis method, which has none, gives its number of positions instead)."""
    return label_text(h.id, h.area_m2, h.dwell_s, h.n_positions)


def label_text(har_id: int, area_m2: float, dwell_s: float, n_positions: int) -> str:
    """:func:`har_label` from the HAR's fields (NaN dwell: the thesis method)."""
    minutes = dwell_s / 60
    what = (
        f"{n_positions} positions"
        if not math.isfinite(minutes)
        else f"{minutes:.1f} min"
        if minutes < 9.95
        else f"{minutes:.0f} min"
    )
    return f"HAR {har_id} · {area_m2:.1f} m² · {what}"


def log_hars(
    rec: rr.RecordingStream,
    hars: list[Har],
    t_ns: int,
    extent: tuple[float, float, float, float] | None = None,
) -> None:
    """HAR outlines (closed, at z = 0), each labelled once (:func:`har_label`) beside it where
    no other label covers it in the default view of ``extent``, and a markdown table, at bag
    time ``t_ns`` (an empty list clears them)."""
    at_time(rec, t_ns)
    strips = [
        np.column_stack([np.vstack([h.polygon, h.polygon[:1]]), np.full(len(h.polygon) + 1, 0.02)])
        for h in hars
    ]
    rec.log(E.HARS, rr.LineStrips3D(strips, colors=[HAR_COLOR], radii=[HAR_LINE_PT]))
    texts = [har_label(h) for h in hars]
    rings = [np.asarray(h.polygon, np.float64) for h in hars]
    m_px = view_side(extent or _bounds(rings)) / MAP_VIEW_PX  # metres per pixel on screen
    sizes = [(LABEL_CHAR_PX * len(t) * m_px, LABEL_LINE_PX * m_px) for t in texts]
    anchors = [
        at or (float(r[:, 0].mean()), float(r[:, 1].max()) + size[1])
        for at, r, size in zip(place_labels(rings, sizes), rings, sizes, strict=True)
    ]
    rec.log(
        E.HAR_LABELS,
        rr.Points3D(
            [(x, y, 0.05) for x, y in anchors] if anchors else np.zeros((0, 3)),
            labels=texts,
            colors=[HAR_COLOR],
            radii=[0.01],
            show_labels=True,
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


def _bounds(rings: list[npt.NDArray[np.float64]]) -> tuple[float, float, float, float]:
    if not rings:
        return (0.0, 0.0, 1.0, 1.0)
    pts = np.vstack(rings)
    return (*pts.min(axis=0).tolist(), *pts.max(axis=0).tolist())


def _iso(t_ns: int) -> str:
    return str(np.datetime64(int(t_ns), "ns").astype("datetime64[ms]")).replace("T", " ")


def grid_map(
    cells: npt.NDArray[np.uint8],
    cell: float,
    corner: tuple[float, float, float],
    yaw: float,
    colormap: rr.components.Colormap,
    opacity: float | None = None,
) -> rr.GridMap:
    """Cells (H, W) with row 0 at ``corner`` (the OccupancyGrid layout) as a GridMap. Rerun
    reads the buffer as an image, top row first, and puts its *lower*-left corner at the
    translation: the rows go in reversed."""
    h, w = cells.shape
    return rr.GridMap(
        data=np.ascontiguousarray(cells[::-1]).tobytes(),
        format=rr.components.ImageFormat(width=w, height=h, color_model="L", channel_datatype="U8"),
        cell_size=cell,
        translation=list(corner),
        rotation_axis_angle=rr.RotationAxisAngle(axis=[0, 0, 1], angle=yaw),
        colormap=colormap,
        opacity=opacity,
    )


def log_statics(rec: rr.RecordingStream) -> None:
    """What every file starts with: the status legend and the styles of scans, robot, boxes
    and metric series."""
    log_status_context(rec)
    rec.log(E.SCAN, rr.Points3D.from_fields(colors=[SCAN_COLOR], radii=[SCAN_PT]), static=True)
    rec.log(
        E.ROBOT_PATH, rr.Points3D.from_fields(colors=[ROBOT_COLOR], radii=[PATH_PT]), static=True
    )
    rec.log(E.ROBOT, rr.Arrows3D.from_fields(colors=[ROBOT_COLOR], radii=[ARROW_PT]), static=True)
    rec.log(E.BOXES, rr.Boxes2D.from_fields(colors=[(255, 60, 60)]), static=True)
    for path_, name in (
        (E.METRIC_RATE, "positions per second (bag time)"),
        (E.METRIC_KEPT, "share of valid positions kept (thesis) or dwelling (presence)"),
        (E.METRIC_HARS, "number of HARs"),
    ):
        rec.log(path_, rr.SeriesLines(names=name), static=True)
