"""A top-down picture of a run's end drawn without a viewer: the occupancy map and the last
heatmap read back from the ``.rrd``, the positions by status and the HAR outlines, labelled.

For the review report, so that it has its main picture on any machine (the viewer's snapshots
need a graphics adapter). North is up; a scale bar gives metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt
from rerun.chunk import RrdReader

from harstream.errors import SinkError
from harstream.sinks import entities as E
from harstream.sinks.labels import place_labels
from harstream.sinks.style import HAR_COLOR, STATUS_COLORS

MAX_SIDE = 1100  # pixels of the picture's longer side
MARGIN_M = 0.5
MAX_POINTS = 50_000
HEATMAP_ALPHA = 0.6
Polygon = npt.NDArray[np.float64]


@dataclass
class Layer:
    """A GridMap read back: (H, W) uint8 cells, row 0 at ``origin`` (x, y, yaw), cell side."""

    data: npt.NDArray[np.uint8]
    origin: tuple[float, float, float]
    cell: float

    def extent(self) -> tuple[float, float, float, float]:
        h, w = self.data.shape
        ox, oy, yaw = self.origin
        c, s = math.cos(yaw), math.sin(yaw)
        xs = [ox + self.cell * (c * u - s * v) for u in (0, w) for v in (0, h)]
        ys = [oy + self.cell * (s * u + c * v) for u in (0, w) for v in (0, h)]
        return min(xs), min(ys), max(xs), max(ys)


def read_layers(rrd: Path) -> dict[str, Layer]:
    """The occupancy map and the latest heatmap of each kind in a recording (those it has)."""
    wanted = {
        "/" + E.MAP: "map",
        "/" + E.RATE: "rate",
        "/" + E.DENSITY: "density",
        "/" + E.COVERAGE: "coverage",
    }
    found: dict[str, tuple[int, Layer]] = {}
    try:
        for chunk in RrdReader(str(rrd)).stream().to_chunks():
            name = wanted.get(str(chunk.entity_path))
            if name is None or chunk.num_rows == 0:
                continue
            batch = chunk.to_record_batch()
            if "GridMap:data" not in batch.schema.names:
                continue
            times = (
                batch.column(E.TIMELINE).cast("int64").to_pylist()
                if E.TIMELINE in batch.schema.names
                else [-1] * chunk.num_rows
            )
            row = int(np.argmax(times))
            if name in found and found[name][0] > times[row]:
                continue
            layer = _layer(batch, row)
            if layer is not None:
                found[name] = (times[row], layer)
    except (OSError, RuntimeError, ValueError) as err:
        raise SinkError(f"cannot read {rrd}: {err}") from err
    return {k: v for k, (_, v) in found.items()}


def _layer(batch: Any, row: int) -> Layer | None:
    def first(name: str) -> Any:
        v = batch.column(name)[row].as_py() if name in batch.schema.names else None
        return v[0] if v else None

    data, fmt = first("GridMap:data"), first("GridMap:format")
    if data is None or fmt is None or len(data) != fmt["width"] * fmt["height"]:
        return None
    tr = first("GridMap:translation") or [0.0, 0.0, 0.0]
    rot = first("GridMap:rotation_axis_angle")
    yaw = float(rot["angle"]) * (1.0 if rot["axis"][2] >= 0 else -1.0) if rot else 0.0
    # an image, top row first (see rerun_draw.grid_map): back to row 0 at the corner
    cells = np.asarray(data, np.uint8).reshape(fmt["height"], fmt["width"])[::-1]
    return Layer(cells, (float(tr[0]), float(tr[1]), yaw), float(first("GridMap:cell_size")))


def draw_plan(
    layers: dict[str, Layer],
    xy: npt.NDArray[np.float64],
    status: npt.NDArray[np.str_],
    hars: list[tuple[int, Polygon, str]],
) -> npt.NDArray[np.uint8]:
    """The picture (BGR): map, heatmap (rate, else density), positions, HARs ``(id, outline,
    label)``; the frame covers the map, or the positions and HARs when there is no map."""
    x0, y0, x1, y1 = _extent(layers, xy, hars)
    scale = MAX_SIDE / max(x1 - x0, y1 - y0)
    w, h = max(math.ceil((x1 - x0) * scale), 1), max(math.ceil((y1 - y0) * scale), 1)
    # world (x, y) -> pixel (u, v): north up
    to_px = np.array([[scale, 0.0, -x0 * scale], [0.0, -scale, y1 * scale]])
    canvas = np.full((h, w, 3), 235, np.uint8)
    if "map" in layers:
        _paste(canvas, _map_colours(layers["map"].data), None, layers["map"], to_px)
    heat = layers.get("rate") or layers.get("density")
    if heat is not None:
        colours = np.asarray(cv2.applyColorMap(heat.data, cv2.COLORMAP_VIRIDIS), np.uint8)
        _paste(canvas, colours, (heat.data > 0).astype(np.float32) * HEATMAP_ALPHA, heat, to_px)
    idx = np.flatnonzero(np.isfinite(xy).all(axis=1))
    idx = idx[:: max(1, -(-len(idx) // MAX_POINTS))]  # every k-th: at most MAX_POINTS dots
    px = (np.column_stack([xy[idx], np.ones(len(idx))]) @ to_px.T).round().astype(int)
    for name, colour in STATUS_COLORS.items():
        for u, v in px[status[idx] == name]:
            cv2.circle(canvas, (int(u), int(v)), 2, colour[::-1], -1, cv2.LINE_AA)
    for _, polygon, _ in hars:
        ring = (np.column_stack([polygon, np.ones(len(polygon))]) @ to_px.T).round()
        cv2.polylines(canvas, [ring.astype(np.int32)], True, HAR_COLOR[::-1], 3, cv2.LINE_AA)
    _labels(canvas, hars, scale, to_px, (x0, y0, x1, y1))
    _scale_bar(canvas, scale)
    return canvas


def _extent(
    layers: dict[str, Layer], xy: npt.NDArray[np.float64], hars: list[tuple[int, Polygon, str]]
) -> tuple[float, float, float, float]:
    if "map" in layers:
        return layers["map"].extent()
    pts = [xy[np.isfinite(xy).all(axis=1)]] + [p for _, p, _ in hars]
    allp = np.vstack([p for p in pts if len(p)] or [np.zeros((1, 2))])
    lo, hi = allp.min(axis=0) - MARGIN_M, allp.max(axis=0) + MARGIN_M
    return float(lo[0]), float(lo[1]), float(max(hi[0], lo[0] + 1)), float(max(hi[1], lo[1] + 1))


def _map_colours(cells: npt.NDArray[np.uint8]) -> npt.NDArray[np.uint8]:
    """RViz's look: unknown grey, free white, occupied dark (int8 cells read as uint8)."""
    occ = cells.astype(np.int16)
    occ[occ > 127] -= 256
    grey = np.where(occ < 0, 180, 255 - np.clip(occ, 0, 100) * 2.3).astype(np.uint8)
    return np.repeat(grey[:, :, None], 3, axis=2)


def _paste(
    canvas: npt.NDArray[np.uint8],
    colours: npt.NDArray[np.uint8],
    alpha: npt.NDArray[np.float32] | None,
    layer: Layer,
    to_px: npt.NDArray[np.float64],
) -> None:
    """Draw a layer's cells (column i, row j) where they lie: one affine warp."""
    ox, oy, yaw = layer.origin
    c, s, r = math.cos(yaw), math.sin(yaw), layer.cell
    grid_to_world = np.array([[r * c, -r * s, ox], [r * s, r * c, oy], [0, 0, 1]])
    m = to_px @ grid_to_world
    h, w = canvas.shape[:2]
    flags = cv2.INTER_NEAREST
    warped = cv2.warpAffine(colours, m, (w, h), flags=flags)
    a = np.ones(colours.shape[:2], np.float32) if alpha is None else alpha
    weight = cv2.warpAffine(a, m, (w, h), flags=flags)[:, :, None]
    canvas[:] = (canvas * (1 - weight) + warped * weight).round().astype(np.uint8)


FONT, FONT_SIZE = cv2.FONT_HERSHEY_SIMPLEX, 0.5


def _labels(
    canvas: npt.NDArray[np.uint8],
    hars: list[tuple[int, Polygon, str]],
    scale: float,
    to_px: npt.NDArray[np.float64],
    bounds: tuple[float, float, float, float],
) -> None:
    """Each label beside its outline, clear of the others (:func:`place_labels`; ASCII, for
    the Hershey fonts); where no place is clear, only the HAR's name, above it."""
    texts = [t.replace("·", "-").replace("²", "2") for _, _, t in hars]
    px = [cv2.getTextSize(t, FONT, FONT_SIZE, 1)[0] for t in texts]
    sizes = [((tw + 6) / scale, (th + 8) / scale) for tw, th in px]
    where = place_labels([p for _, p, _ in hars], sizes, bounds)
    for (hid, polygon, _), text, at in zip(hars, texts, where, strict=True):
        if at is None:
            text = f"HAR {hid}"
            at = (float(polygon[:, 0].mean()), float(polygon[:, 1].max()) + 14 / scale)
        (tw, th), _ = cv2.getTextSize(text, FONT, FONT_SIZE, 1)
        u, v = (to_px @ [at[0], at[1], 1.0]).round().astype(int)
        box = (u - tw // 2 - 3, v - th // 2 - 4), (u + tw // 2 + 3, v + th // 2 + 4)
        cv2.rectangle(canvas, box[0], box[1], (255, 255, 255), -1)
        org = (int(u - tw // 2), int(v + th // 2))
        cv2.putText(canvas, text, org, FONT, FONT_SIZE, HAR_COLOR[::-1], 1, cv2.LINE_AA)


def _scale_bar(canvas: npt.NDArray[np.uint8], scale: float) -> None:
    h = canvas.shape[0]
    metres = next(m for m in (1, 2, 5, 10, 20, 50, 100, 200, 500, 1000) if m * scale >= 60)
    u0, v = 12, h - 14
    cv2.line(canvas, (u0, v), (u0 + int(metres * scale), v), (0, 0, 0), 3)
    cv2.putText(canvas, f"{metres} m", (u0, v - 8), FONT, FONT_SIZE, (0, 0, 0), 1)
