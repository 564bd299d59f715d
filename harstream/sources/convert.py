"""Decoded ROS messages to numpy: images, camera intrinsics, scans, maps, poses, people.

Works on rosbags' message objects of ROS1 and ROS2 alike (``K`` or ``k``, ``header.stamp``
with ``sec``/``nanosec``). Times are int nanoseconds, lengths metres, angles radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from harstream.errors import SourceError
from harstream.geometry.occupancy import OccupancyMap
from harstream.geometry.tf import frame, yaw_of
from harstream.observation import FloatArray

_CHANNELS = {
    "rgb8": (np.uint8, 3),
    "bgr8": (np.uint8, 3),
    "rgba8": (np.uint8, 4),
    "bgra8": (np.uint8, 4),
    "mono8": (np.uint8, 1),
    "8UC1": (np.uint8, 1),
    "8UC3": (np.uint8, 3),
    "mono16": (np.uint16, 1),
    "16UC1": (np.uint16, 1),
    "32FC1": (np.float32, 1),
}


def stamp_ns(header: Any) -> int:
    """A header's stamp in int nanoseconds."""
    st = header.stamp
    return int(st.sec) * 1_000_000_000 + int(getattr(st, "nanosec", getattr(st, "nsec", 0)))


def image(msg: Any) -> npt.NDArray[Any]:
    """sensor_msgs/Image as (H, W) or (H, W, C); colour images come back RGB.

    Honours ``step`` (row padding) and ``is_bigendian``.
    """
    enc = str(msg.encoding)
    if enc not in _CHANNELS:
        raise SourceError(f"image encoding {enc!r} is not supported")
    dtype, ch = _CHANNELS[enc]
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    dt = np.dtype(dtype).newbyteorder(">" if msg.is_bigendian else "<")
    row_bytes = w * ch * dt.itemsize
    buf = np.asarray(msg.data, dtype=np.uint8)
    if step < row_bytes or len(buf) < step * h:
        raise SourceError(f"image data too short for {w}x{h} {enc} (step {step})")
    rows = buf[: step * h].reshape(h, step)[:, :row_bytes]
    out = np.ascontiguousarray(rows).view(dt).reshape(h, w, ch).astype(dt.newbyteorder("="))
    if enc.startswith("bgr"):
        out = out[..., [2, 1, 0, *([3] if ch == 4 else [])]]
    return out[..., 0] if ch == 1 else out


def depth_m(msg: Any) -> npt.NDArray[np.float32]:
    """A depth Image in metres (float32): 16UC1/mono16 millimetres or 32FC1 metres; zero and
    non-finite values become NaN."""
    arr = image(msg)
    out = arr.astype(np.float32) / 1000.0 if arr.dtype == np.uint16 else arr.astype(np.float32)
    out[~np.isfinite(out) | (out <= 0)] = np.nan
    return out


def compressed_image(msg: Any) -> npt.NDArray[np.uint8]:
    """sensor_msgs/CompressedImage (JPEG/PNG) decoded to RGB (or grey)."""
    import cv2

    arr = cv2.imdecode(np.asarray(msg.data, dtype=np.uint8), cv2.IMREAD_UNCHANGED)
    if arr is None:
        raise SourceError(f"compressed image ({msg.format}) does not decode")
    if arr.ndim == 3:
        arr = cv2.cvtColor(arr, cv2.COLOR_BGR2RGB if arr.shape[2] == 3 else cv2.COLOR_BGRA2RGBA)
    return np.asarray(arr)


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole camera: (3, 3) K, image size and optical frame."""

    K: FloatArray
    width: int
    height: int
    frame: str


def camera_info(msg: Any) -> Intrinsics:
    """sensor_msgs/CameraInfo (``K`` in ROS1, ``k`` in ROS2)."""
    k = getattr(msg, "k", None)
    if k is None:
        k = msg.K
    return Intrinsics(
        np.asarray(k, dtype=np.float64).reshape(3, 3),
        int(msg.width),
        int(msg.height),
        frame(msg.header.frame_id),
    )


@dataclass(frozen=True)
class Scan:
    """A LaserScan: angles (N,), ranges (N,) with invalid beams NaN, points (N, 2) laser frame;
    ``no_return`` (N,) marks beams that saw nothing within range_max (+inf or beyond it)."""

    t_ns: int
    frame: str
    angles: FloatArray
    ranges: FloatArray
    no_return: npt.NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, bool))
    range_max: float = math.inf

    @property
    def points(self) -> FloatArray:
        cos, sin = directions(self.angles)
        return np.column_stack([self.ranges * cos, self.ranges * sin])


_LAYOUTS: dict[tuple[float, float, int], FloatArray] = {}  # a laser's beam angles, made once
_TRIG: dict[int, tuple[FloatArray, FloatArray, FloatArray]] = {}  # id(angles): angles, cos, sin


def beam_angles(angle_min: float, increment: float, n: int) -> FloatArray:
    """(n,) the angles of a scan's beams: one (read-only) array per beam layout, so that the
    scans of one laser share it (and its cosines, see :func:`directions`)."""
    key = (float(angle_min), float(increment), int(n))
    got = _LAYOUTS.get(key)
    if got is None:
        if len(_LAYOUTS) > 64:
            _LAYOUTS.clear()
        made: FloatArray = np.asarray(angle_min + increment * np.arange(n), np.float64)
        made.flags.writeable = False
        got = _LAYOUTS[key] = made
    return got


def directions(angles: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(cos, sin) of beam angles, computed once for an array :func:`beam_angles` made."""
    got = _TRIG.get(id(angles))
    if got is not None and got[0] is angles:
        return got[1], got[2]
    cos, sin = np.cos(angles), np.sin(angles)
    if not angles.flags.writeable:  # a shared layout: remember (the entry keeps it alive)
        if len(_TRIG) > 64:
            _TRIG.clear()
        _TRIG[id(angles)] = (angles, cos, sin)
    return cos, sin


def laser_scan(msg: Any) -> Scan:
    """sensor_msgs/LaserScan; ranges outside [range_min, range_max] or non-finite are NaN."""
    return laser_scans([msg])[0]


def laser_scans(msgs: list[Any]) -> list[Scan]:
    """:func:`laser_scan` of many messages, those of one beam layout (one laser) at once."""
    layouts: dict[tuple[Any, ...], list[int]] = {}
    for k, m in enumerate(msgs):
        key = (len(m.ranges), m.angle_min, m.angle_increment, m.range_min, m.range_max)
        layouts.setdefault(key, []).append(k)
    out: dict[int, Scan] = {}
    for (n, a0, step, lo, hi), ks in layouts.items():
        r = np.array([msgs[k].ranges for k in ks], dtype=np.float64).reshape(len(ks), n)
        angles = beam_angles(a0, step, n)
        with np.errstate(invalid="ignore"):
            bad = ~np.isfinite(r) | (r < lo) | (r > hi)
            far = np.isposinf(r) | (r > hi)
        r[bad] = np.nan
        for k, ranges, no_return in zip(ks, r, far, strict=True):
            h = msgs[k].header
            out[k] = Scan(stamp_ns(h), frame(h.frame_id), angles, ranges, no_return, float(hi))
    return [out[k] for k in range(len(msgs))]


def occupancy_grid(msg: Any) -> OccupancyMap:
    """nav_msgs/OccupancyGrid as an OccupancyMap (origin x, y and yaw from its pose)."""
    info = msg.info
    data = np.asarray(msg.data, dtype=np.int8).reshape(int(info.height), int(info.width))
    p, q = info.origin.position, info.origin.orientation
    return OccupancyMap(
        data,
        float(info.resolution),
        (float(p.x), float(p.y), yaw_of(np.array([q.x, q.y, q.z, q.w]))),
    )


@dataclass(frozen=True)
class Pose2D:
    """A planar pose: time (header stamp, ns), frame, x, y (m), yaw (rad)."""

    t_ns: int
    frame: str
    x: float
    y: float
    yaw: float


def _pose2d(t: int, fr: str, pose: Any) -> Pose2D:
    p, q = pose.position, pose.orientation
    return Pose2D(t, frame(fr), float(p.x), float(p.y), yaw_of(np.array([q.x, q.y, q.z, q.w])))


def pose(msg: Any) -> Pose2D:
    """nav_msgs/Odometry, geometry_msgs/PoseWithCovarianceStamped or PoseStamped."""
    inner = msg.pose.pose if hasattr(msg.pose, "pose") else msg.pose
    return _pose2d(stamp_ns(msg.header), msg.header.frame_id, inner)


def pose_array(msg: Any) -> tuple[int, str, FloatArray]:
    """geometry_msgs/PoseArray: (stamp ns, frame, (N, 3) positions)."""
    xyz = np.array([[p.position.x, p.position.y, p.position.z] for p in msg.poses]).reshape(-1, 3)
    return stamp_ns(msg.header), frame(msg.header.frame_id), xyz


def position_measurements(msg: Any) -> tuple[int, str, FloatArray, FloatArray]:
    """people_msgs/PositionMeasurementArray: (stamp ns, frame, (N, 3) positions, (N,) reliability).
    The frame is the array header's, or its first person's when the array's is empty."""
    people = list(msg.people)
    xyz = np.array([[p.pos.x, p.pos.y, p.pos.z] for p in people]).reshape(-1, 3)
    rel = np.array([p.reliability for p in people], dtype=np.float64)
    fr = msg.header.frame_id or (people[0].header.frame_id if people else "")
    return stamp_ns(msg.header), frame(fr), xyz, rel


def given_positions(msg: Any) -> tuple[int, str, FloatArray, FloatArray] | None:
    """A positions message (people_msgs/PositionMeasurementArray or PoseArray): (stamp ns,
    frame, (N, 3) positions, (N,) scores: reliability, NaN for poses); None for anything else."""
    if hasattr(msg, "people"):
        return position_measurements(msg)
    if hasattr(msg, "poses"):
        t, fr, xyz = pose_array(msg)
        return t, fr, xyz, np.full(len(xyz), np.nan)
    return None


def yaw_to_quat(yaw: float) -> FloatArray:
    """Quaternion (x, y, z, w) of a rotation about z."""
    return np.array([0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)])
