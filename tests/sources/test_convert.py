"""Message adapters on messages built with rosbags' ROS1 and ROS2 types."""

from __future__ import annotations

import math

import numpy as np
import pytest

from harstream.errors import SourceError
from harstream.sources import convert
from harstream.sources.types import base_store

R1, R2 = base_store(True), base_store(False)


def header(store, t=1_500_000_000_123, fr="/cam"):
    T = store.types
    stamp = T["builtin_interfaces/msg/Time"](sec=t // 10**9, nanosec=t % 10**9)
    h = T["std_msgs/msg/Header"]
    return (
        h(seq=0, stamp=stamp, frame_id=fr)
        if "seq" in h.__dataclass_fields__
        else h(stamp=stamp, frame_id=fr)
    )


def img(store, enc, arr, step_pad=0, big=False):
    a = np.ascontiguousarray(arr)
    if big:
        a = a.astype(a.dtype.newbyteorder(">"))
    h, w = a.shape[:2]
    row = a.reshape(h, -1).view(np.uint8)
    data = np.concatenate([row, np.zeros((h, step_pad), np.uint8)], axis=1).ravel()
    return store.types["sensor_msgs/msg/Image"](
        header=header(store),
        height=h,
        width=w,
        encoding=enc,
        is_bigendian=int(big),
        step=row.shape[1] + step_pad,
        data=data,
    )


@pytest.mark.parametrize("store", [R1, R2])
def test_images_honour_step_endianness_and_colour_order(store, rng):
    rgb = rng.integers(0, 255, (4, 5, 3), dtype=np.uint8)
    assert np.array_equal(convert.image(img(store, "rgb8", rgb, step_pad=3)), rgb)
    assert np.array_equal(convert.image(img(store, "bgr8", rgb[..., ::-1])), rgb)
    mono = rng.integers(0, 255, (3, 7), dtype=np.uint8)
    assert np.array_equal(convert.image(img(store, "mono8", mono, step_pad=1)), mono)
    mm = np.array([[0, 1000], [2500, 65535]], dtype=np.uint16)
    for big in (False, True):
        out = convert.depth_m(img(store, "16UC1", mm, step_pad=2, big=big))
        assert np.isnan(out[0, 0]) and out[0, 1] == pytest.approx(1.0) and out[1, 0] == 2.5
    f = np.array([[1.5, np.nan], [0.0, 3.25]], dtype=np.float32)
    out = convert.depth_m(img(store, "32FC1", f))
    assert out[0, 0] == 1.5 and np.isnan(out[0, 1]) and np.isnan(out[1, 0]) and out[1, 1] == 3.25
    with pytest.raises(SourceError, match="not supported"):
        convert.image(img(store, "yuv422", mono))


def test_compressed_image_round_trip(rng):
    import cv2

    rgb = np.zeros((16, 16, 3), np.uint8)
    rgb[:, :8] = (255, 0, 0)
    _ok, png = cv2.imencode(".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    msg = R2.types["sensor_msgs/msg/CompressedImage"](
        header=header(R2), format="png", data=png.ravel()
    )
    assert np.array_equal(convert.compressed_image(msg), rgb)
    bad = R2.types["sensor_msgs/msg/CompressedImage"](
        header=header(R2), format="jpeg", data=np.zeros(5, np.uint8)
    )
    with pytest.raises(SourceError):
        convert.compressed_image(bad)


@pytest.mark.parametrize("store", [R1, R2])
def test_camera_info_k_or_K(store):
    T = store.types["sensor_msgs/msg/CameraInfo"]
    fields = T.__dataclass_fields__
    k = np.array([500.0, 0, 320, 0, 500, 240, 0, 0, 1])
    names = {n.lower(): n for n in fields}
    roi = store.types["sensor_msgs/msg/RegionOfInterest"](
        x_offset=0, y_offset=0, height=0, width=0, do_rectify=False
    )
    kwargs = {
        names["header"]: header(store, fr="camera_optical"),
        "height": 480,
        "width": 640,
        "distortion_model": "plumb_bob",
        names["d"]: np.zeros(5),
        names["k"]: k,
        names["r"]: np.eye(3).ravel(),
        names["p"]: np.zeros(12),
        "binning_x": 0,
        "binning_y": 0,
        "roi": roi,
    }
    info = convert.camera_info(T(**kwargs))
    assert info.K[0, 2] == 320 and info.width == 640 and info.frame == "camera_optical"


def test_laser_scan_angles_ranges_points():
    T = R1.types["sensor_msgs/msg/LaserScan"]
    msg = T(
        header=header(R1, fr="/laser"),
        angle_min=-math.pi / 2,
        angle_max=math.pi / 2,
        angle_increment=math.pi / 2,
        time_increment=0.0,
        scan_time=0.1,
        range_min=0.1,
        range_max=5.0,
        ranges=np.array([1.0, np.inf, 0.05], np.float32),
        intensities=np.zeros(0, np.float32),
    )
    s = convert.laser_scan(msg)
    assert s.frame == "laser" and s.t_ns == 1_500_000_000_123
    assert s.angles == pytest.approx([-math.pi / 2, 0, math.pi / 2])
    assert s.ranges[0] == 1.0 and np.isnan(s.ranges[1:]).all()
    assert s.points[0] == pytest.approx([0.0, -1.0])


def test_occupancy_grid_and_poses():
    T = R2.types
    q = convert.yaw_to_quat(math.pi / 2)
    pose = T["geometry_msgs/msg/Pose"](
        position=T["geometry_msgs/msg/Point"](x=1.0, y=2.0, z=0.0),
        orientation=T["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3]),
    )
    meta = T["nav_msgs/msg/MapMetaData"](
        map_load_time=header(R2).stamp, resolution=0.5, width=4, height=2, origin=pose
    )
    data = np.zeros(8, np.int8)
    data[5] = 100
    grid = convert.occupancy_grid(
        T["nav_msgs/msg/OccupancyGrid"](header=header(R2), info=meta, data=data)
    )
    # cell (row 1, col 1) centre: origin (1, 2) + rotated (0.75, 0.75) -> (0.25, 2.75)
    assert grid.lookup(np.array([[0.25, 2.75]])).tolist() == [100]
    ps = T["geometry_msgs/msg/PoseStamped"](header=header(R2, fr="/map"), pose=pose)
    p2 = convert.pose(ps)
    assert (p2.frame, p2.x, p2.y) == ("map", 1.0, 2.0) and p2.yaw == pytest.approx(math.pi / 2)
    cov = T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36))
    amcl = T["geometry_msgs/msg/PoseWithCovarianceStamped"](header=header(R2, fr="map"), pose=cov)
    assert convert.pose(amcl).x == 1.0
    arr = T["geometry_msgs/msg/PoseArray"](header=header(R2, fr="laser"), poses=[pose, pose])
    _t, fr, xyz = convert.pose_array(arr)
    assert fr == "laser" and xyz.shape == (2, 3) and xyz[1, 1] == 2.0


def test_position_measurements():
    from tests.sources.factory import people

    t, fr, xyz, rel = convert.position_measurements(people(R1, 5 * 10**9))
    assert t == 5 * 10**9 and fr == "base_link" and xyz.tolist() == [[1.0, 2.0, 0.0]]
    assert rel.tolist() == [0.9]


def test_scans_of_a_batch_are_each_scan_converted_and_share_their_layout():
    """laser_scans() of a batch mixing two lasers (two beam layouts, one with other range
    limits) and stamps: each scan as laser_scan() makes it, in the batch's order; the scans of
    one layout share one read-only angles array, and its cosines are computed once."""
    T = R1.types["sensor_msgs/msg/LaserScan"]
    rng = np.random.default_rng(3)

    def msg(k: int, n: int, lo: float) -> object:
        r = rng.uniform(0.0, 6.0, n).astype(np.float32)
        r[rng.integers(0, n, 5)] = np.inf
        r[rng.integers(0, n, 3)] = np.nan
        return T(
            header=header(R1, t=10**9 + k, fr="/laser" if n == 9 else "rear"),
            angle_min=-1.0,
            angle_max=1.0,
            angle_increment=2.0 / (n - 1),
            time_increment=0.0,
            scan_time=0.1,
            range_min=lo,
            range_max=5.0,
            ranges=r,
            intensities=np.zeros(0, np.float32),
        )

    msgs = [msg(k, 9 if k % 3 else 5, 0.1 if k % 2 else 0.3) for k in range(12)]
    got = convert.laser_scans(msgs)
    for m, g in zip(msgs, got, strict=True):
        want = convert.laser_scan(m)
        assert (g.t_ns, g.frame) == (want.t_ns, want.frame)
        for a, b in ((g.angles, want.angles), (g.ranges, want.ranges)):
            assert np.array_equal(a, b, equal_nan=True)
        assert np.array_equal(g.no_return, want.no_return)
        assert np.array_equal(g.points, want.points, equal_nan=True)
    assert got[1].angles is got[2].angles and not got[1].angles.flags.writeable
    assert convert.directions(got[1].angles)[0] is convert.directions(got[2].angles)[0]
    assert got[0].angles is not got[1].angles  # another layout
    assert convert.laser_scans([]) == []
