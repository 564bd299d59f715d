"""Where a sensor frame is in the world at a bag time: TF, with a run's fallbacks.

The world frame is TF's (``map``, else ``odom``). Without any TF the first sensor frame seen is
the world and the robot sits at its origin (the leg_tracker demo bag holds nothing but scans).
A sensor frame TF does not know is taken to coincide with the robot base. Each fallback is
warned about once.
"""

from __future__ import annotations

import contextlib
import warnings

import numpy as np

from harstream.geometry.tf import TfBuffer, TfError, Transform, frame
from harstream.observation import FloatArray, IntArray

BASES = ("base_link", "base_footprint")


class Placement:
    """Sensor frames placed in the world frame by a :class:`TfBuffer`."""

    def __init__(self, tf: TfBuffer) -> None:
        self.tf = tf
        self.sensor_world: str | None = None  # the world frame when there is no TF at all
        self._warned: set[str] = set()

    def warn_once(self, key: str, text: str) -> None:
        """Warn with ``text`` the first time ``key`` comes up."""
        if key not in self._warned:
            self._warned.add(key)
            warnings.warn(text, stacklevel=3)

    @property
    def world_name(self) -> str:
        """The world frame's name ('' before anything was placed)."""
        return self.tf.world_frame() if self.tf.frames else (self.sensor_world or "")

    def world(self, sensor_frame: str) -> str:
        """The world frame (the sensor's own when there is no TF)."""
        if self.tf.frames:
            return self.tf.world_frame()
        if self.sensor_world is None:
            self.sensor_world = sensor_frame
            self.warn_once(
                "no-tf",
                f"no TF in the recording: positions stay in the {sensor_frame} frame "
                "and the robot is taken to be at its origin",
            )
        return self.sensor_world

    def base(self) -> str | None:
        """The robot's base frame in TF, if any."""
        frames = self.tf.frames
        return next((name for name in BASES if name in frames), None)

    def transform(self, sensor_frame: str, t_ns: int) -> Transform | None:
        """The sensor -> world transform at ``t_ns``, or None (warned once per frame)."""
        world = self.world(sensor_frame)
        fr = frame(sensor_frame)
        if fr == world:
            return Transform.identity()
        if fr not in self.tf.frames and self.tf.frames:
            base = self.base()
            if base is not None:
                self.warn_once(
                    f"unknown-{fr}", f"frame {fr} is not in TF: taken to coincide with {base}"
                )
                fr = base
        try:
            return self.tf.lookup(world, fr, t_ns)
        except TfError as err:
            self.warn_once(f"tf-{fr}", f"cannot place {fr} in {world} ({err}); skipped")
            return None

    def robot_xy(self, t_ns: IntArray) -> FloatArray:
        """(N, 2) the robot's world position at each stamp (NaN where TF cannot tell)."""
        return self.poses(t_ns)[:, :2]

    def poses(self, t_ns: IntArray) -> FloatArray:
        """(N, 3) the robot's world (x, y, yaw) at each stamp, one lookup per distinct stamp
        (NaN where TF cannot tell; the origin without any TF)."""
        out = np.full((len(t_ns), 3), np.nan)
        if not self.tf.frames:
            out[:] = 0.0
            return out
        base = self.base()
        if base is None:
            return out
        world = self.tf.world_frame()
        stamps, inverse = np.unique(np.asarray(t_ns, np.int64), return_inverse=True)
        at = np.full((len(stamps), 3), np.nan)
        for k, t in enumerate(stamps.tolist()):
            with contextlib.suppress(TfError):
                tr = self.tf.lookup(world, base, t)
                at[k] = (tr.translation[0], tr.translation[1], tr.yaw)
        out[:] = at[inverse.reshape(-1)]
        return out

    def pose(self, t_ns: int) -> tuple[float, float, float]:
        """The robot's (x, y, yaw) at ``t_ns`` (NaN where TF cannot tell)."""
        x, y, yaw = self.poses(np.array([t_ns], np.int64))[0].tolist()
        return x, y, yaw

    def height(self, sensor_frame: str, t_ns: int) -> float | None:
        """A sensor's height above the world frame's z = 0 (the floor), from TF; None when TF
        cannot tell or the answer is implausible for a camera on a robot (0.3-2.5 m)."""
        if not self.tf.frames or frame(sensor_frame) not in self.tf.frames:
            return None
        try:
            h = float(self.tf.lookup(self.tf.world_frame(), sensor_frame, t_ns).translation[2])
        except TfError:
            return None
        return h if 0.3 <= h <= 2.5 else None


def planar(trs: list[Transform | None]) -> tuple[FloatArray, FloatArray]:
    """The planar parts of transforms: rotations (N, 2, 2) and shifts (N, 2), NaN for None."""
    rot = np.full((len(trs), 2, 2), np.nan)
    shift = np.full((len(trs), 2), np.nan)
    for k, tr in enumerate(trs):
        if tr is not None:
            rot[k] = tr.rotation[:2, :2]
            shift[k] = tr.translation[:2]
    return rot, shift


def apply_planar(
    rot: FloatArray, shift: FloatArray, x: FloatArray, y: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Planar points (x, y) moved by rotations (..., 2, 2) and shifts (..., 2) that broadcast
    with them, elementwise: many transforms applied at once."""
    return (
        rot[..., 0, 0] * x + rot[..., 0, 1] * y + shift[..., 0],
        rot[..., 1, 0] * x + rot[..., 1, 1] * y + shift[..., 1],
    )


def apply2(tr: Transform, xy: FloatArray) -> FloatArray:
    """A 3-D transform applied to planar points (z = 0), planar result."""
    pts = np.column_stack([xy, np.zeros(len(xy))])
    return np.asarray(tr.apply(pts)[:, :2])
