"""People in sensor frames, one call per sensor: what the streaming engine asks of perception.

:class:`LaserPeople` turns a batch of LaserScans into people (leg pairs) in each scan's frame;
:class:`CameraPeople` turns one camera frame (RGB and/or registered depth) into person boxes and
the optical-frame points of those boxes. Neither knows about TF, the map or the recording.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from harstream.errors import ParameterError
from harstream.geometry.tf import Transform
from harstream.observation import FloatArray
from harstream.perception.leg_model import THRESHOLD
from harstream.sources import convert

BOX_ANCHOR = 0.3  # depth is read 30 % down a full-body box: the chest


class LaserPeople:
    """Leg detection and pairing over batches of scans (thesis 4.2).

    Args:
        model: leg model: ``auto`` / None, ``real``, ``real+sim`` or an ONNX path.
        threshold: leg probability for a segment to count as a leg (a segment beside another
            one, both within PAIR_MARGIN under it, counts too: :func:`legs.leg_mask`).
        lone: unpaired legs count as people too.
    """

    def __init__(
        self, model: str | Path | None = None, threshold: float = THRESHOLD, lone: bool = False
    ) -> None:
        self.model, self.threshold, self.lone = model, threshold, lone
        self._clf: Any = None

    @property
    def name(self) -> str:
        """The leg model in use ("" before the first batch)."""
        return "" if self._clf is None else str(self._clf.name)

    @property
    def settled(self) -> bool:
        """Whether the leg model is loaded (after the first batch: the first is short, so that
        the first positions come soon)."""
        return self._clf is not None

    def __call__(self, scans: list[convert.Scan]) -> list[tuple[FloatArray, FloatArray]]:
        """Per scan: (P, 2) people in the scan's frame and their (P,) scores (lone legs too
        when ``lone``)."""
        out = []
        for people, sc, single, single_sc in self.split(scans):
            if self.lone:
                people, sc = np.vstack([people, single]), np.r_[sc, single_sc]
            out.append((people, sc))
        return out

    def split(
        self, scans: list[convert.Scan]
    ) -> list[tuple[FloatArray, FloatArray, FloatArray, FloatArray]]:
        """Per scan: leg pairs as people (P, 2) with scores (P,), and the unpaired legs (L, 2)
        with theirs (L,), in the scan's frame."""
        from harstream.perception.legs import split_pairs

        out = []
        for legs, sc, pairs, _ in self.legs(scans):
            mid, msc, lone = split_pairs(legs, sc, pairs)
            out.append((mid, msc, legs[lone], sc[lone]))
        return out

    def legs(
        self, scans: list[convert.Scan]
    ) -> list[tuple[FloatArray, FloatArray, npt.NDArray[np.int64], FloatArray]]:
        """Per scan, in its frame: the legs (L, 2), their probabilities (L,), the pairs (P, 2)
        of leg indices that make people, and the centres (K, 2) of the segments that are not
        legs (what a tracker's clutter map learns from)."""
        from harstream.perception.legs import pair_indices

        got = self.segments(scans)
        out = []
        for rows in got.rows:
            sc = got.scores[rows]
            is_leg = got.is_leg[rows]
            legs = got.centre[rows][is_leg]
            out.append((legs, sc[is_leg], pair_indices(legs), got.centre[rows][~is_leg]))
        return out

    def scores(self, features: npt.NDArray[np.float32]) -> FloatArray:
        """Leg probabilities of segment features (the model loaded on the first call)."""
        from harstream.perception.leg_model import leg_classifier

        if self._clf is None:
            self._clf = leg_classifier(self.model)
        return np.asarray(self._clf.scores(features), np.float64)

    def segments(self, scans: list[convert.Scan]) -> ScoredSegments:
        """The leg-sized segments of a batch of scans with their leg probabilities."""
        from harstream.perception.legs import MAX_LEG_WIDTH, leg_mask, segment

        seg = segment(scans, max_width=MAX_LEG_WIDTH)
        scores = self.scores(seg.features)
        return ScoredSegments(
            seg.scan,
            seg.centre,
            scores,
            leg_mask(seg.scan, seg.centre, scores, self.threshold),
            seg.of_scan(len(scans)),
        )


@dataclass(frozen=True)
class ScoredSegments:
    """Segments of a batch of scans (in scan order): the scan of each (S,), its centre (S, 2)
    in the scan's frame, leg probability (S,) and whether it is a leg (S,); each scan's rows."""

    scan: npt.NDArray[np.int64]
    centre: FloatArray
    scores: FloatArray
    is_leg: npt.NDArray[np.bool_]
    rows: list[slice]


class CameraPeople:
    """Person boxes in a camera frame, and where their depth puts them (thesis 4.1).

    Args:
        detector: ``depth`` (head and shoulders in the depth image), ``onnx`` or ``hog``.
        model: the ONNX detector for ``onnx``.
    """

    def __init__(self, detector: str, model: Path | None = None) -> None:
        self.detector, self.model = detector, model
        self._image: Any = None

    def __getstate__(self) -> dict[str, Any]:
        """A run's saved state holds the detector's name, not its model (made again)."""
        return {"detector": self.detector, "model": self.model, "_image": None}

    def boxes(
        self,
        rgb_msg: Any | None,
        depth: npt.NDArray[np.float32] | None,
        K: FloatArray,
        camera_height: float | None = None,
    ) -> FloatArray:
        """(N, 5) boxes (x0, y0, x1, y1, score), pixels."""
        if self.detector == "depth":
            from harstream.perception.depth import DepthDetector

            if depth is None:
                return np.empty((0, 5))
            return np.asarray(DepthDetector(K, camera_height).detect_depth(depth))
        if rgb_msg is None:
            return np.empty((0, 5))
        if self._image is None:
            from harstream.perception.image import HogDetector, OnnxDetector

            if self.detector == "onnx":
                if self.model is None:
                    raise ParameterError("the onnx detector needs --model")
                self._image = OnnxDetector(self.model)
            else:
                self._image = HogDetector()
        return np.asarray(self._image.detect(decode_rgb(rgb_msg)))

    @staticmethod
    def points(
        boxes: FloatArray, depth: npt.NDArray[np.float32], K: FloatArray
    ) -> tuple[FloatArray, npt.NDArray[np.bool_]]:
        """(N, 3) optical-frame points of the boxes' chests, and which had valid depth."""
        from harstream.perception.depth import box_positions

        return box_positions(boxes, depth, K, vertical=BOX_ANCHOR)

    def place(
        self,
        boxes: FloatArray,
        depth: npt.NDArray[np.float32] | None,
        info: convert.Intrinsics,
        tr: Transform | None,
        warn: Callable[[str, str], None],
    ) -> tuple[FloatArray, npt.NDArray[np.bool_], npt.NDArray[np.bool_]]:
        """Map-frame positions (N, 2) of the boxes (NaN where none), and which had no depth and
        which no TF; ``warn(key, text)`` says once what is wrong with the camera's data."""
        n = len(boxes)
        xy = np.full((n, 2), np.nan)
        no_depth, no_tf = np.zeros(n, bool), np.zeros(n, bool)
        if depth is None:
            warn("no-depth-topic", "no depth image: camera detections get no position")
            return xy, ~no_depth, no_tf
        if depth.shape != (info.height, info.width) and info.height and info.width:
            warn(
                "depth-size",
                f"depth is {depth.shape[1]}x{depth.shape[0]} but CameraInfo says "
                f"{info.width}x{info.height}: boxes may not land on the right depth",
            )
        pts, ok = self.points(boxes, depth, info.K)
        no_depth = ~ok
        if tr is None:
            return xy, no_depth, ok
        if ok.any():
            xy[ok] = tr.apply(pts[ok])[:, :2]
        return xy, no_depth, no_tf


def jpeg(msg: Any) -> bytes:
    """A camera message as JPEG bytes (CompressedImage JPEG passes through untouched)."""
    fmt = str(getattr(msg, "format", "")).lower()
    if hasattr(msg, "format") and ("jpeg" in fmt or "jpg" in fmt):
        return bytes(np.asarray(msg.data, np.uint8).tobytes())
    import cv2

    rgb = decode_rgb(msg)
    ok, buf = cv2.imencode(
        ".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, 85]
    )
    if not ok:
        raise ParameterError("cannot encode a camera image as JPEG")
    return bytes(buf.tobytes())


def decode_rgb(msg: Any) -> npt.NDArray[np.uint8]:
    """An Image or CompressedImage as (H, W, 3) RGB uint8."""
    img = convert.compressed_image(msg) if hasattr(msg, "format") else convert.image(msg)
    if img.ndim == 2:
        img = np.repeat(img[:, :, None], 3, axis=2)
    return np.ascontiguousarray(img[:, :, :3]).astype(np.uint8)
