"""Recordings for tests, written with rosbags' and mcap's own writers (not harstream's)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from rosbags.typesys import Stores, get_typestore

from harstream.sources.types import base_store

T0 = 1_700_000_000_000_000_000
N_SCANS, N_TF, N_PEOPLE = 40, 80, 20


def _time(store: Any, t: int) -> Any:
    return store.types["builtin_interfaces/msg/Time"](sec=t // 10**9, nanosec=t % 10**9)


def _header(store: Any, t: int, frame: str) -> Any:
    h = store.types["std_msgs/msg/Header"]
    if "seq" in h.__dataclass_fields__:
        return h(seq=0, stamp=_time(store, t), frame_id=frame)
    return h(stamp=_time(store, t), frame_id=frame)


def scan(store: Any, t: int, k: int) -> Any:
    n = 181
    return store.types["sensor_msgs/msg/LaserScan"](
        header=_header(store, t, "laser"),
        angle_min=-np.pi / 2,
        angle_max=np.pi / 2,
        angle_increment=np.pi / (n - 1),
        time_increment=0.0,
        scan_time=0.1,
        range_min=0.05,
        range_max=10.0,
        ranges=np.full(n, 2.0 + 0.01 * k, dtype=np.float32),
        intensities=np.zeros(0, dtype=np.float32),
    )


def tf(store: Any, t: int, x: float) -> Any:
    T = store.types
    tr = T["geometry_msgs/msg/Transform"](
        translation=T["geometry_msgs/msg/Vector3"](x=x, y=0.0, z=0.0),
        rotation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
    )
    stamped = T["geometry_msgs/msg/TransformStamped"](
        header=_header(store, t, "odom"), child_frame_id="base_link", transform=tr
    )
    return T["tf2_msgs/msg/TFMessage"](transforms=[stamped])


def people(store: Any, t: int) -> Any:
    T = store.types
    pm = T["people_msgs/msg/PositionMeasurement"](
        header=_header(store, t, "base_link"),
        name="leg",
        object_id="1",
        pos=T["geometry_msgs/msg/Point"](x=1.0, y=2.0, z=0.0),
        reliability=0.9,
        covariance=np.zeros(9),
        initialization=0,
    )
    return T["people_msgs/msg/PositionMeasurementArray"](
        header=_header(store, t, "base_link"), people=[pm], cooccurrence=np.zeros(0, np.float32)
    )


def messages(store: Any) -> list[tuple[str, str, int, Any]]:
    """(topic, type, t, message) sorted by time: scans at 10 Hz, tf at 20 Hz, people at 5 Hz."""
    out = [
        ("/scan", "sensor_msgs/msg/LaserScan", T0 + k * 10**8, scan(store, T0 + k * 10**8, k))
        for k in range(N_SCANS)
    ]
    out += [
        (
            "/tf",
            "tf2_msgs/msg/TFMessage",
            T0 + k * 5 * 10**7 + 1,
            tf(store, T0 + k * 5 * 10**7, 0.01 * k),
        )
        for k in range(N_TF)
    ]
    out += [
        (
            "/people",
            "people_msgs/msg/PositionMeasurementArray",
            T0 + k * 2 * 10**8 + 2,
            people(store, T0 + k * 2 * 10**8),
        )
        for k in range(N_PEOPLE)
    ]
    return sorted(out, key=lambda m: m[2])


def write_ros1(
    path: Path,
    compression: str | None = None,
    chunk_threshold: int | None = None,
    extra: Any = None,
) -> Path:
    """The test messages as a ROS1 bag; ``extra(store)``: more (topic, type, t, message)."""
    from rosbags.rosbag1 import Writer

    store = base_store(True)
    w = Writer(path)
    if compression:
        w.set_compression(Writer.CompressionFormat[compression.upper()])
    if chunk_threshold:
        w.chunk_threshold = chunk_threshold
    with w:
        conns: dict[str, Any] = {}
        more = extra(store) if extra else []
        for topic, typ, t, msg in sorted(messages(store) + more, key=lambda m: m[2]):
            if topic not in conns:
                conns[topic] = w.add_connection(topic, typ, typestore=store)
            w.write(conns[topic], t, store.serialize_ros1(msg, typ))
    return path


def write_ros2(path: Path, storage: str = "sqlite3") -> Path:
    from rosbags.rosbag2 import StoragePlugin, Writer

    store = base_store(False)
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    with Writer(path, version=9, storage_plugin=plugin) as w:
        conns: dict[str, Any] = {}
        for topic, typ, t, msg in messages(store):
            if topic not in conns:
                conns[topic] = w.add_connection(topic, typ, typestore=store)
            w.write(conns[topic], t, store.serialize_cdr(msg, typ))
    return path


def write_mcap(path: Path, encoding: str = "ros1", chunked: bool = True, **layout: Any) -> Path:
    """A plain .mcap written with the mcap library: ros1 (ros1msg schemas) or cdr (ros2msg);
    ``layout``: more of the Writer's options (``repeat_channels=False``, ``use_statistics``,
    ``compression``, ...)."""
    from mcap.writer import CompressionType, Writer

    store = base_store(encoding == "ros1")
    plain = get_typestore(Stores.ROS1_NOETIC if encoding == "ros1" else Stores.ROS2_HUMBLE)
    with path.open("wb") as fh:
        w = Writer(
            fh,
            chunk_size=4096 if chunked else 1 << 20,
            use_chunking=chunked,
            **{
                "compression": CompressionType.LZ4 if chunked else CompressionType.NONE,
                **layout,
            },
        )
        w.start(profile="ros1" if encoding == "ros1" else "ros2", library="tests")
        channels: dict[str, int] = {}
        for topic, typ, t, msg in messages(store):
            if topic not in channels:
                src = plain if typ in plain.fielddefs else store
                text, _ = src.generate_msgdef(typ, ros_version=1 if encoding == "ros1" else 2)
                name = typ.replace("/msg/", "/") if encoding == "ros1" else typ
                sid = w.register_schema(
                    name, "ros1msg" if encoding == "ros1" else "ros2msg", text.encode()
                )
                channels[topic] = w.register_channel(topic, encoding, sid)
            data = (
                store.serialize_ros1(msg, typ)
                if encoding == "ros1"
                else store.serialize_cdr(msg, typ)
            )
            w.add_message(channels[topic], log_time=t, data=bytes(data), publish_time=t)
        w.finish()
    return path
