"""The camera stage of a run: colour and depth frames in, the people they show placed in the
world out, with what the frame looked at (for the presence method's coverage) and the boxes
to draw.

Every ``camera_every``-th frame of the detector's stream (depth for the depth detector, colour
otherwise) is used, with the frame of the other stream nearest in stamp (within PAIR_NS). Its
intrinsics are the CameraInfo of its frame (or the only one there is). A position stands for
the seconds since the camera's previous frame.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from harstream.geometry.placement import Placement
from harstream.geometry.tf import frame
from harstream.observation import FloatArray, IntArray
from harstream.perception.laser_stage import Periods
from harstream.perception.people import CameraPeople
from harstream.presence.coverage import View, camera_view
from harstream.sources import convert

PAIR_NS = 60_000_000  # an RGB and a depth frame this close in stamp are one frame


@dataclass
class CameraFrame:
    """What a frame gave: its stamp, the boxes (N, 5: x0, y0, x1, y1, score; pixels) and the
    stamp of the colour image they are drawn on (None: no colour image), the people placed in
    the world (NaN where no depth or no transform placed them, said by ``no_depth`` /
    ``no_tf``) with the seconds each stands for, and the frame's view with its seconds."""

    stamp: int
    boxes: FloatArray
    drawn_at: int | None
    t_ns: IntArray
    xy: FloatArray
    score: FloatArray
    no_depth: np.ndarray
    no_tf: np.ndarray
    seconds: FloatArray
    view: View | None = None
    view_s: float = 0.0


class CameraStage:
    """Camera frames -> placed people, the view and the boxes to draw (see the module).

    Args:
        detector: ``depth``, ``onnx`` or ``hog``; model: the ONNX detector for ``onnx``.
        camera_every: use every n-th frame; reach: how far a camera's view counts (m).
        views: whether views are wanted; periods: the run's seconds per message.
    """

    def __init__(
        self,
        detector: str,
        model: Path | None,
        camera_every: int,
        reach: float,
        views: bool,
        periods: Periods,
    ) -> None:
        self.people = CameraPeople(detector, model)
        self.camera_every, self.reach, self.views, self.periods = (
            camera_every,
            reach,
            views,
            periods,
        )
        self._rgb: deque[tuple[int, Any]] = deque(maxlen=16)
        self._depth: deque[tuple[int, Any]] = deque(maxlen=16)
        self._info: dict[str, convert.Intrinsics] = {}
        self._seen = 0

    @property
    def primary(self) -> str:
        """The stream whose frames are used: ``depth`` for the depth detector, else ``camera``."""
        return "depth" if self.people.detector == "depth" else "camera"

    def camera_info(self, msg: Any) -> None:
        """A CameraInfo message: the intrinsics of its frame."""
        info = convert.camera_info(msg)
        self._info[info.frame] = info

    def arrived(self, role: str, msg: Any) -> None:
        """A colour (``camera``) or ``depth`` image as it arrives: a partner for the other."""
        (self._rgb if role == "camera" else self._depth).append((convert.stamp_ns(msg.header), msg))

    def _intrinsics(self, image_frame: str) -> convert.Intrinsics | None:
        if image_frame in self._info:
            return self._info[image_frame]
        if len(self._info) == 1:
            return next(iter(self._info.values()))
        return None

    def __call__(self, msg: Any, role: str, place: Placement) -> CameraFrame | None:
        """A frame of the primary stream; None when it is not used (or has no intrinsics)."""
        self._seen += 1
        if (self._seen - 1) % self.camera_every:
            return None
        stamp = convert.stamp_ns(msg.header)
        partner = _nearest(self._rgb if role == "depth" else self._depth, stamp)
        depth_msg = msg if role == "depth" else partner
        rgb_msg = msg if role == "camera" else partner
        image_frame = frame((depth_msg or msg).header.frame_id)
        info = self._intrinsics(image_frame)
        if info is None:
            place.warn_once("no-info", "no CameraInfo for the camera: its frames are skipped")
            return None
        depth = convert.depth_m(depth_msg) if depth_msg is not None else None
        height = place.height(image_frame, stamp)
        boxes = self.people.boxes(rgb_msg, depth, info.K, height)
        period = self.periods("camera", stamp)
        tr = place.transform(image_frame, stamp)
        n = len(boxes)
        xy, no_depth, no_tf = (
            self.people.place(boxes, depth, info, tr, place.warn_once)
            if n
            else (np.zeros((0, 2)), np.zeros(0, bool), np.zeros(0, bool))
        )
        out = CameraFrame(
            stamp,
            boxes,
            None if rgb_msg is None else convert.stamp_ns(rgb_msg.header),
            np.full(n, stamp, np.int64),
            xy,
            boxes[:, 4] if n else np.zeros(0),
            no_depth,
            no_tf,
            np.full(n, period),
        )
        if tr is not None and self.views and period > 0:
            width = info.width or int(2 * info.K[0, 2] + 1)
            out.view = camera_view(tr, info.K, width, depth, self.reach)
            out.view_s = period
        return out


def _nearest(items: deque[tuple[int, Any]], stamp: int) -> Any | None:
    best, best_d = None, PAIR_NS + 1
    for t, msg in items:
        d = abs(t - stamp)
        if d < best_d:
            best, best_d = msg, d
    return best
