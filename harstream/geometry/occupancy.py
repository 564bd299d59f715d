"""An OccupancyGrid-like map: cells of -1 (unknown) or 0..100 (occupancy %), with lookups.

Same layout as nav_msgs/OccupancyGrid: row-major, row 0 at the origin, x along columns,
``origin`` = (x, y, yaw) of cell (0, 0)'s corner in the map frame. Also reads map_server
YAML + image pairs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from harstream.errors import SourceError
from harstream.observation import FloatArray

UNKNOWN = -1
OUTSIDE = -2  # returned by lookup for points beyond the grid


@dataclass(frozen=True)
class OccupancyMap:
    """Occupancy grid.

    Attributes:
        data: (H, W) int8, -1 unknown, 0..100 occupied percent; row 0 is at the origin.
        resolution: metres per cell.
        origin: (x, y, yaw) of the grid's corner in the map frame (metres, radians).
        occupied_threshold: a cell with value >= this is occupied (map_server's 0.65).
    """

    data: npt.NDArray[np.int8]
    resolution: float
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    occupied_threshold: int = 65

    def lookup(self, xy: FloatArray) -> npt.NDArray[np.int16]:
        """(N,) cell value at each map-frame point; OUTSIDE (-2) beyond the grid."""
        pts = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        ox, oy, yaw = self.origin
        c, s = math.cos(yaw), math.sin(yaw)
        dx, dy = pts[:, 0] - ox, pts[:, 1] - oy
        gx = (c * dx + s * dy) / self.resolution
        gy = (-s * dx + c * dy) / self.resolution
        h, w = self.data.shape
        with np.errstate(invalid="ignore"):
            inside = (gx >= 0) & (gx < w) & (gy >= 0) & (gy < h)
        out = np.full(len(pts), OUTSIDE, dtype=np.int16)
        col = gx[inside].astype(np.int64)
        row = gy[inside].astype(np.int64)
        out[inside] = self.data[row, col]
        return out

    @classmethod
    def from_yaml(cls, path: str | Path) -> OccupancyMap:
        """Read a map_server map (YAML with ``image``, ``resolution``, ``origin``, thresholds)."""
        import cv2  # local: only map files need OpenCV here

        p = Path(path)
        try:
            meta = _parse_map_yaml(p.read_text())
        except FileNotFoundError as err:
            raise SourceError(f"{path}: no such file") from err
        except (OSError, UnicodeDecodeError, ValueError) as err:
            raise SourceError(f"{path}: not a map_server YAML file ({err})") from err
        image_path = p.parent / str(meta["image"])
        img = cv2.imread(str(image_path), cv2.IMREAD_GRAYSCALE)
        if img is None:
            raise SourceError(f"{path}: cannot read map image {image_path}")
        negate = int(meta.get("negate", 0))
        occ = (255 - img if not negate else img).astype(np.float64) / 255.0
        occ_t, free_t = (
            float(meta.get("occupied_thresh", 0.65)),
            float(meta.get("free_thresh", 0.196)),
        )
        data = np.full(img.shape, UNKNOWN, dtype=np.int8)
        data[occ > occ_t] = 100
        data[occ < free_t] = 0
        origin = [float(v) for v in meta.get("origin", [0.0, 0.0, 0.0])]
        # images store the top row first; the grid's row 0 is at the origin (bottom)
        return cls(
            np.ascontiguousarray(data[::-1]),
            float(meta["resolution"]),
            (origin[0], origin[1], origin[2] if len(origin) > 2 else 0.0),
        )


def _parse_map_yaml(text: str) -> dict[str, Any]:
    """The flat ``key: value`` subset of YAML that map_server writes."""
    out: dict[str, Any] = {}
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line or ":" not in line:
            continue
        key, value = (s.strip() for s in line.split(":", 1))
        if value.startswith("["):
            out[key] = [float(v) for v in value.strip("[]").split(",") if v.strip()]
        else:
            out[key] = value.strip("'\"")
    if "image" not in out or "resolution" not in out:
        raise ValueError("needs 'image' and 'resolution'")
    return out
