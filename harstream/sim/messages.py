"""ROS messages of the simulated recording, for ROS1 (Noetic) or ROS2 (Humble) typestores."""

from __future__ import annotations

from typing import Any

import numpy as np

from harstream.observation import FloatArray
from harstream.sources.convert import yaw_to_quat


class MessageFactory:
    """Builds messages with a rosbags typestore (field spellings of ROS1 or ROS2)."""

    def __init__(self, store: Any, ros1: bool) -> None:
        self.T = store.types
        self.ros1 = ros1

    def time(self, t: int) -> Any:
        return self.T["builtin_interfaces/msg/Time"](sec=t // 10**9, nanosec=t % 10**9)

    def header(self, t: int, frame: str) -> Any:
        h = self.T["std_msgs/msg/Header"]
        if self.ros1:
            return h(seq=0, stamp=self.time(t), frame_id=frame)
        return h(stamp=self.time(t), frame_id=frame)

    def _pose(self, x: float, y: float, z: float, yaw: float) -> Any:
        q = yaw_to_quat(yaw)
        return self.T["geometry_msgs/msg/Pose"](
            position=self.T["geometry_msgs/msg/Point"](x=x, y=y, z=z),
            orientation=self.T["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3]),
        )

    def transform(
        self, t: int, parent: str, child: str, xyz: tuple[float, float, float], quat: FloatArray
    ) -> Any:
        T = self.T
        tr = T["geometry_msgs/msg/Transform"](
            translation=T["geometry_msgs/msg/Vector3"](x=xyz[0], y=xyz[1], z=xyz[2]),
            rotation=T["geometry_msgs/msg/Quaternion"](x=quat[0], y=quat[1], z=quat[2], w=quat[3]),
        )
        return T["geometry_msgs/msg/TransformStamped"](
            header=self.header(t, parent), child_frame_id=child, transform=tr
        )

    def tf(self, transforms: list[Any]) -> Any:
        return self.T["tf2_msgs/msg/TFMessage"](transforms=transforms)

    def odometry(self, t: int, x: float, y: float, yaw: float, v: float, w: float) -> Any:
        T = self.T
        cov = np.diag([0.01, 0.01, 1e6, 1e6, 1e6, 0.02]).ravel()
        twist = T["geometry_msgs/msg/Twist"](
            linear=T["geometry_msgs/msg/Vector3"](x=v, y=0.0, z=0.0),
            angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=w),
        )
        return T["nav_msgs/msg/Odometry"](
            header=self.header(t, "odom"),
            child_frame_id="base_link",
            pose=T["geometry_msgs/msg/PoseWithCovariance"](
                pose=self._pose(x, y, 0.0, yaw), covariance=cov
            ),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=cov),
        )

    def localisation(self, t: int, x: float, y: float, yaw: float) -> Any:
        T = self.T
        cov = np.diag([0.05, 0.05, 0.0, 0.0, 0.0, 0.03]).ravel()
        return T["geometry_msgs/msg/PoseWithCovarianceStamped"](
            header=self.header(t, "map"),
            pose=T["geometry_msgs/msg/PoseWithCovariance"](
                pose=self._pose(x, y, 0.0, yaw), covariance=cov
            ),
        )

    def scan(
        self,
        t: int,
        ranges: FloatArray,
        fov: float,
        range_min: float,
        range_max: float,
        increment: float | None = None,
    ) -> Any:
        """sensor_msgs/LaserScan from -fov / 2, ``increment`` apart (default: the last beam at
        +fov / 2; a full circle's is fov / beams, so its last beam does not repeat its first)."""
        n = len(ranges)
        inc = fov / (n - 1) if increment is None else increment
        return self.T["sensor_msgs/msg/LaserScan"](
            header=self.header(t, "laser"),
            angle_min=-fov / 2,
            angle_max=fov / 2 if increment is None else -fov / 2 + (n - 1) * inc,
            angle_increment=inc,
            time_increment=0.0,
            scan_time=0.1,
            range_min=range_min,
            range_max=range_max,
            ranges=np.asarray(ranges, np.float32),
            intensities=np.zeros(0, np.float32),
        )

    def people(self, t: int, frame: str, xy: FloatArray, reliability: float = 0.8) -> Any:
        """people_msgs/PositionMeasurementArray: one measurement per (x, y) in ``frame``."""
        T = self.T
        pms = [
            T["people_msgs/msg/PositionMeasurement"](
                header=self.header(t, frame),
                name="person",
                object_id=str(k),
                pos=T["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=0.0),
                reliability=reliability,
                covariance=np.zeros(9),
                initialization=0,
            )
            for k, (x, y) in enumerate(np.asarray(xy, np.float64).reshape(-1, 2).tolist())
        ]
        return T["people_msgs/msg/PositionMeasurementArray"](
            header=self.header(t, frame), people=pms, cooccurrence=np.zeros(0, np.float32)
        )

    def compressed(self, t: int, frame: str, jpeg: bytes) -> Any:
        return self.T["sensor_msgs/msg/CompressedImage"](
            header=self.header(t, frame),
            format="rgb8; jpeg compressed bgr8",
            data=np.frombuffer(jpeg, dtype=np.uint8),
        )

    def depth_image(self, t: int, frame: str, mm: Any) -> Any:
        h, w = mm.shape
        return self.T["sensor_msgs/msg/Image"](
            header=self.header(t, frame),
            height=h,
            width=w,
            encoding="16UC1",
            is_bigendian=0,
            step=2 * w,
            data=np.ascontiguousarray(mm, dtype="<u2").view(np.uint8).ravel(),
        )

    def camera_info(self, t: int, frame: str, K: FloatArray, width: int, height: int) -> Any:
        T = self.T
        roi = T["sensor_msgs/msg/RegionOfInterest"](
            x_offset=0, y_offset=0, height=0, width=0, do_rectify=False
        )
        P = np.hstack([K, np.zeros((3, 1))]).ravel()
        names = ("D", "K", "R", "P") if self.ros1 else ("d", "k", "r", "p")
        values = (np.zeros(5), K.ravel(), np.eye(3).ravel(), P)
        return T["sensor_msgs/msg/CameraInfo"](
            header=self.header(t, frame),
            height=height,
            width=width,
            distortion_model="plumb_bob",
            binning_x=0,
            binning_y=0,
            roi=roi,
            **dict(zip(names, values, strict=True)),
        )

    def occupancy(
        self, t: int, data: Any, resolution: float, origin: tuple[float, float, float]
    ) -> Any:
        T = self.T
        h, w = data.shape
        meta = T["nav_msgs/msg/MapMetaData"](
            map_load_time=self.time(t),
            resolution=resolution,
            width=w,
            height=h,
            origin=self._pose(origin[0], origin[1], 0.0, origin[2]),
        )
        return T["nav_msgs/msg/OccupancyGrid"](
            header=self.header(t, "map"), info=meta, data=np.asarray(data, np.int8).ravel()
        )
