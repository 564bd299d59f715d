"""An office recording written with rosbags' own writers, independent of harstream's simulator.

A 24 x 12 m floor: four desks in two rooms south of a corridor (y in [5, 7]), a robot driving
east along the corridor and back, TF map -> odom (a fixed offset, as localisation would publish)
-> base_link (odometry), a static base_link -> base_laser, an OccupancyGrid, and people as
people_msgs/PositionMeasurementArray in base_link: seated people at the desks (5 cm jitter)
whenever the robot is within 6 m, and walkers passing along the corridor.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from harstream.sources.types import base_store

T0 = 1_750_000_000 * 10**9
DESKS = np.array([[3.0, 2.0], [8.0, 2.5], [15.0, 2.0], [20.0, 3.0]])
CORRIDOR = np.array([[0.0, 5.0], [24.0, 5.0], [24.0, 7.0], [0.0, 7.0]])
MAP_TO_ODOM = (1.0, -0.5, 0.05)  # x, y, yaw of odom in map


def _stamp(T: Any, t: int) -> Any:
    return T["builtin_interfaces/msg/Time"](sec=t // 10**9, nanosec=t % 10**9)


def _header(T: Any, t: int, frame: str) -> Any:
    h = T["std_msgs/msg/Header"]
    if "seq" in h.__dataclass_fields__:
        return h(seq=0, stamp=_stamp(T, t), frame_id=frame)
    return h(stamp=_stamp(T, t), frame_id=frame)


def _q(T: Any, yaw: float) -> Any:
    return T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))


def _tf(T: Any, t: int, parent: str, child: str, x: float, y: float, yaw: float) -> Any:
    tr = T["geometry_msgs/msg/Transform"](
        translation=T["geometry_msgs/msg/Vector3"](x=x, y=y, z=0.0), rotation=_q(T, yaw)
    )
    return T["geometry_msgs/msg/TransformStamped"](
        header=_header(T, t, parent), child_frame_id=child, transform=tr
    )


def scan_msg(
    T: Any, t: int, frame: str, angles: np.ndarray, ranges: np.ndarray, lo: float, hi: float
) -> Any:
    """A sensor_msgs/LaserScan of ``ranges`` over evenly spaced ``angles``, 10 Hz."""
    return T["sensor_msgs/msg/LaserScan"](
        header=_header(T, t, frame),
        angle_min=float(angles[0]),
        angle_max=float(angles[-1]),
        angle_increment=float(angles[1] - angles[0]),
        time_increment=0.0,
        scan_time=0.1,
        range_min=lo,
        range_max=hi,
        ranges=np.asarray(ranges, np.float32),
        intensities=np.zeros(0, np.float32),
    )


def write_ros1(path: Path, msgs: list[tuple[str, str, int, Any]], store: Any) -> Path:
    """(topic, type, bag time, message) rows, sorted by time, to a ROS1 bag by rosbags."""
    from rosbags.rosbag1 import Writer

    with Writer(path) as w:
        conns: dict[str, Any] = {}
        for topic, typ, t, msg in sorted(msgs, key=lambda m: m[2]):
            if topic not in conns:
                conns[topic] = w.add_connection(topic, typ, typestore=store)
            w.write(conns[topic], t, store.serialize_ros1(msg, typ))
    return path


def robot_path(t_s: float, duration: float) -> tuple[float, float, float]:
    """Map pose: along the corridor (y = 6) east and back, once per half of the recording."""
    f = (t_s / duration) * 2.0
    x = 1.0 + 22.0 * (f if f <= 1 else 2 - f)
    yaw = 0.0 if f <= 1 else math.pi
    return x, 6.0, yaw


def _compose_inv(odom: tuple[float, float, float], p: tuple[float, float, float]) -> tuple:
    """Pose p (map) in the odom frame, odom being at ``odom`` in map."""
    ox, oy, oth = odom
    dx, dy = p[0] - ox, p[1] - oy
    c, s = math.cos(oth), math.sin(oth)
    return (c * dx + s * dy, -s * dx + c * dy, p[2] - oth)


def _occupancy(T: Any, t: int) -> Any:
    res = 0.1
    w, h = 240, 120
    grid = np.zeros((h, w), np.int8)
    grid[0, :] = grid[-1, :] = 100
    grid[:, 0] = grid[:, -1] = 100
    grid[50, :] = 100  # wall between rooms and corridor, with doors
    for door in (30, 110, 170, 200):
        grid[50, door - 6 : door + 6] = 0
    grid[:50, 120] = 100  # wall between the two rooms
    info = T["nav_msgs/msg/MapMetaData"](
        map_load_time=_stamp(T, t),
        resolution=res,
        width=w,
        height=h,
        origin=T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=0.0), orientation=_q(T, 0.0)
        ),
    )
    return T["nav_msgs/msg/OccupancyGrid"](
        header=_header(T, t, "map"), info=info, data=grid.reshape(-1)
    )


WALLS = np.array(
    [
        [0, 0, 24, 0],
        [24, 0, 24, 12],
        [24, 12, 0, 12],
        [0, 12, 0, 0],  # outside
        [0, 5, 2.4, 5],
        [3.6, 5, 10.4, 5],
        [11.6, 5, 16.4, 5],
        [17.6, 5, 19.4, 5],
        [20.6, 5, 24, 5],  # rooms | corridor, four doors
        [12, 0, 12, 5],  # between the two rooms
    ],
    dtype=float,
)


def _desk_edges() -> np.ndarray:
    """Each desk: a 1.2 x 0.6 m table 0.5 m south of its chair (the chair faces south)."""
    out = []
    for x, y in DESKS:
        x0, x1, y0, y1 = x - 0.6, x + 0.6, y - 1.1, y - 0.5
        out += [[x0, y0, x1, y0], [x1, y0, x1, y1], [x1, y1, x0, y1], [x0, y1, x0, y0]]
    return np.array(out)


def _cast(o: np.ndarray, ang: np.ndarray, segs: np.ndarray, legs: np.ndarray) -> np.ndarray:
    """Ranges of rays from o at angles ang against wall segments and 6 cm-radius legs."""
    d = np.column_stack([np.cos(ang), np.sin(ang)])
    p0, e = segs[:, :2], segs[:, 2:] - segs[:, :2]
    w = p0 - o
    den = d[:, None, 0] * e[None, :, 1] - d[:, None, 1] * e[None, :, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[None, :, 0] * e[None, :, 1] - w[None, :, 1] * e[None, :, 0]) / den
        u = (w[None, :, 0] * d[:, None, 1] - w[None, :, 1] * d[:, None, 0]) / den
    t = np.where(np.isfinite(t) & (t > 1e-6) & (u >= 0) & (u <= 1), t, np.inf).min(axis=1)
    if len(legs):
        oc = o - legs
        b = 2 * (d[:, None, 0] * oc[None, :, 0] + d[:, None, 1] * oc[None, :, 1])
        c = (oc * oc).sum(axis=1)[None, :] - 0.06**2
        disc = b * b - 4 * c
        with np.errstate(invalid="ignore"):
            tc = (-b - np.sqrt(disc)) / 2
        t = np.minimum(t, np.where((disc >= 0) & (tc > 1e-6), tc, np.inf).min(axis=1))
    return t


def messages(
    ros1: bool,
    duration: float = 240.0,
    seed: int = 0,
    sensor: str = "positions",
    map_every: int = 2,
) -> list[tuple[str, str, int, Any]]:
    """(topic, type, bag time, message), sorted by bag time. ``sensor``: ``positions``
    (people_msgs in base_link at 5 Hz) or ``laser`` (a 541-beam 270-degree LaserScan at 10 Hz
    from base_laser, ray-cast against the walls, the desks and everyone's legs)."""
    store = base_store(ros1)
    T = store.types
    rng = np.random.default_rng(seed)
    out: list[tuple[str, str, int, Any]] = []
    out.append(("/map", "nav_msgs/msg/OccupancyGrid", T0, _occupancy(T, T0)))
    static = _tf(T, T0, "base_link", "base_laser", 0.2, 0.0, 0.0)
    out.append(
        (
            "/tf_static",
            "tf2_msgs/msg/TFMessage",
            T0,
            T["tf2_msgs/msg/TFMessage"](transforms=[static]),
        )
    )
    n_tf = int(duration * 20)
    for k in range(n_tf):
        t = T0 + k * 50_000_000
        pose = robot_path(k * 0.05, duration)
        ox, oy, oth = _compose_inv(MAP_TO_ODOM, pose)
        msgs = [_tf(T, t, "/odom", "base_link", ox, oy, oth)]  # a ROS1-style leading slash
        if k % map_every == 0:  # map -> odom at 20 / map_every Hz
            msgs.append(_tf(T, t, "map", "odom", *MAP_TO_ODOM))
        out.append(
            (
                "/tf",
                "tf2_msgs/msg/TFMessage",
                t + 1000,
                T["tf2_msgs/msg/TFMessage"](transforms=msgs),
            )
        )
    walkers = [
        (start, rng.choice([-1.0, 1.0]), rng.uniform(5.6, 6.4))
        for start in np.arange(5.0, duration - 10, 12.0)
    ]
    PM = T["people_msgs/msg/PositionMeasurement"]
    segs = np.vstack([WALLS, _desk_edges()])
    beams = np.linspace(-3 * math.pi / 4, 3 * math.pi / 4, 541)
    rate = 5 if sensor == "positions" else 10
    for k in range(int(duration * rate)):
        t_s = k / rate
        t = T0 + round(t_s * 1e9)
        rx, ry, ryaw = robot_path(t_s, duration)
        seated = [(dx + rng.normal(0, 0.05), dy + rng.normal(0, 0.05)) for dx, dy in DESKS]
        walking = []
        for start, direction, wy in walkers:
            if start <= t_s < start + 16:  # 1.5 m/s over the whole corridor
                wx = 1.5 * (t_s - start) if direction > 0 else 24.0 - 1.5 * (t_s - start)
                walking.append((wx, wy, t_s - start))
        if sensor == "laser":
            legs = [(x + side * 0.1, y) for x, y in seated for side in (-1, 1)]
            legs += [
                (x + side * 0.2 * math.sin(2 * math.pi * 1.8 * ph), y + side * 0.1)
                for x, y, ph in walking
                for side in (-1, 1)
            ]
            lx, ly = rx + 0.2 * math.cos(ryaw), ry + 0.2 * math.sin(ryaw)
            r = _cast(np.array([lx, ly]), beams + ryaw, segs, np.array(legs).reshape(-1, 2))
            r = r + rng.normal(0, 0.01, len(r))
            r[(r > 10.0) | ~np.isfinite(r)] = np.inf
            msg = scan_msg(T, t, "base_laser", beams, r, 0.05, 10.0)
            out.append(("/base_scan", "sensor_msgs/msg/LaserScan", t + 2000, msg))
            continue
        people = [
            p for p in seated if math.hypot(p[0] - rx, p[1] - ry) < 6.0 and rng.random() < 0.6
        ]
        people += [(x, y) for x, y, _ in walking if math.hypot(x - rx, y - ry) < 6.0]
        c, s = math.cos(ryaw), math.sin(ryaw)
        pms = []
        for px, py in people:
            bx = c * (px - rx) + s * (py - ry)
            by = -s * (px - rx) + c * (py - ry)
            pms.append(
                PM(
                    header=_header(T, t, "base_link"),
                    name="person",
                    object_id=str(len(pms)),
                    pos=T["geometry_msgs/msg/Point"](x=bx, y=by, z=0.0),
                    reliability=0.8,
                    covariance=np.zeros(9),
                    initialization=0,
                )
            )
        msg = T["people_msgs/msg/PositionMeasurementArray"](
            header=_header(T, t, "base_link"), people=pms, cooccurrence=np.zeros(0, np.float32)
        )
        out.append(
            (
                "/people_tracker_measurements",
                "people_msgs/msg/PositionMeasurementArray",
                t + 2000,
                msg,
            )
        )
    return sorted(out, key=lambda m: m[2])


def write(
    path: Path,
    kind: str = "bag",
    duration: float = 240.0,
    sensor: str = "positions",
    map_every: int = 2,
) -> Path:
    """Write the recording as a ROS1 ``bag`` or a ROS2 ``mcap`` bag folder."""
    ros1 = kind == "bag"
    store = base_store(ros1)
    if ros1:
        return write_ros1(path, messages(True, duration, sensor=sensor, map_every=map_every), store)
    from rosbags.rosbag2 import StoragePlugin
    from rosbags.rosbag2 import Writer as Writer2

    with Writer2(path, version=9, storage_plugin=StoragePlugin.MCAP) as w2:
        conns2: dict[str, Any] = {}
        for topic, typ, t, msg in messages(False, duration, sensor=sensor, map_every=map_every):
            if topic not in conns2:
                conns2[topic] = w2.add_connection(topic, typ, typestore=store)
            w2.write(conns2[topic], t, store.serialize_cdr(msg, typ))
    return path
