"""The TF buffer against hand-computed transforms."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from harstream.geometry.tf import ExtrapolationError, TfBuffer, TfError, slerp


def q_yaw(yaw: float) -> np.ndarray:
    return np.array([0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)])


def test_chain_through_common_ancestor_static_and_dynamic():
    tf = TfBuffer()
    tf.add("map", "odom", 0, [1.0, 0, 0], q_yaw(0), static=True)
    tf.add("/odom", "base_link", 0, [0.0, 0, 0], q_yaw(0))
    tf.add("odom", "/base_link", 10, [2.0, 0, 0], q_yaw(math.pi / 2))
    tf.add("base_link", "laser", 0, [0.5, 0, 0.2], q_yaw(0), static=True)
    tr = tf.lookup("map", "laser", 10)
    # laser origin: map <- odom (+1, 0) <- base (2, 0, yaw 90) <- laser (0.5 forward = +y)
    assert tr.apply(np.zeros((1, 3)))[0] == pytest.approx([3.0, 0.5, 0.2])
    assert tr.yaw == pytest.approx(math.pi / 2)
    back = tf.lookup("laser", "map", 10).apply(tr.apply(np.array([[1.0, 2.0, 3.0]])))
    assert back[0] == pytest.approx([1.0, 2.0, 3.0])
    # sibling frames: from laser to a camera also hanging off base_link
    tf.add("base_link", "camera", 0, [0.0, 0.3, 0.0], q_yaw(0), static=True)
    assert tf.lookup("camera", "laser", 5).apply(np.zeros((1, 3)))[0] == pytest.approx(
        [0.5, -0.3, 0.2]
    )


def test_interpolation_is_linear_and_slerp():
    tf = TfBuffer()
    tf.add("odom", "base_link", 0, [0.0, 0, 0], q_yaw(0.0))
    tf.add("odom", "base_link", 100, [10.0, 0, 0], q_yaw(1.0))
    tr = tf.lookup("odom", "base_link", 25)
    assert tr.translation[0] == pytest.approx(2.5)
    assert tr.yaw == pytest.approx(0.25)
    assert slerp(q_yaw(0), q_yaw(2.0), 0.5) == pytest.approx(q_yaw(1.0))


def test_extrapolation_has_a_small_tolerance():
    tf = TfBuffer(tolerance_ns=10)
    tf.add("odom", "base_link", 100, [1.0, 0, 0], q_yaw(0))
    tf.add("odom", "base_link", 200, [2.0, 0, 0], q_yaw(0))
    assert tf.lookup("odom", "base_link", 205).translation[0] == pytest.approx(2.0)
    with pytest.raises(ExtrapolationError, match="outside the history"):
        tf.lookup("odom", "base_link", 300)
    with pytest.raises(ExtrapolationError):
        tf.lookup("odom", "base_link", 50)


def test_unconnected_frames_and_odom_fallback():
    tf = TfBuffer()
    tf.add("odom", "base_link", 0, [1.0, 2.0, 0], q_yaw(0.5))
    with pytest.raises(TfError, match="no TF chain"):
        tf.lookup("map", "camera", 0)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert tf.robot_pose(0) == pytest.approx((1.0, 2.0, 0.5))
        tf.robot_pose(0)
    assert len(caught) == 1 and "odom serves as the world frame" in str(caught[0].message)


def test_history_is_bounded():
    tf = TfBuffer(cache_ns=1000)
    for t in range(0, 100_000, 10):
        tf.add("odom", "base_link", t, [t / 1000, 0, 0], q_yaw(0))
    assert len(tf._edges["base_link"].times) <= 102
    assert tf.lookup("odom", "base_link", 99_985).translation[0] == pytest.approx(99.985)


def test_out_of_order_inserts():
    tf = TfBuffer()
    for t in (30, 10, 20, 0):
        tf.add("odom", "base_link", t, [float(t), 0, 0], q_yaw(0))
    assert tf.lookup("odom", "base_link", 15).translation[0] == pytest.approx(15.0)


def test_lookups_are_remembered_until_a_transform_arrives():
    """A lookup asked again gives the same transform (remembered); a transform added in
    between changes it (interpolation from the new one), as does a re-parented frame; with
    static transforms only, what is remembered stays bounded."""
    import harstream.geometry.tf as T

    tf = TfBuffer()
    tf.add("map", "odom", 0, [0.0, 0, 0], q_yaw(0), static=True)
    tf.add("odom", "base_link", 0, [0.0, 0, 0], q_yaw(0))
    tf.add("odom", "base_link", 100, [10.0, 0, 0], q_yaw(0))
    first = tf.lookup("map", "base_link", 50)
    assert first.translation[0] == pytest.approx(5.0)
    assert tf.lookup("map", "/base_link", 50) is first
    tf.add("odom", "base_link", 60, [0.0, 0, 0], q_yaw(0))  # in between: 50 now lies in [0, 60]
    assert tf.lookup("map", "base_link", 50).translation[0] == pytest.approx(0.0)
    tf.add("map", "odom", 0, [1.0, 0, 0], q_yaw(0), static=True)  # the static one, changed
    assert tf.lookup("map", "base_link", 50).translation[0] == pytest.approx(1.0)
    tf.add("world", "odom", 0, [0.0, 2.0, 0], q_yaw(0), static=True)  # odom re-parented
    assert tf.lookup("world", "base_link", 50).translation[1] == pytest.approx(2.0)
    assert tf.frames == {"world", "odom", "base_link"}  # map is no frame of the tree now
    with pytest.raises(TfError):
        tf.lookup("map", "base_link", 50)
    still = TfBuffer()
    still.add("base_link", "laser", 0, [0.5, 0, 0], q_yaw(0), static=True)
    for t in range(3 * T.MEMO):
        still.lookup("base_link", "laser", t)
    assert len(still._looked) <= T.MEMO


def test_a_saved_buffer_forgets_what_it_derived():
    """The state of a buffer holds its edges only; one read back looks up as the original."""
    from harstream.engine.checkpoint import dumps, loads

    tf = TfBuffer()
    tf.add("map", "odom", 0, [1.0, 0, 0], q_yaw(0.3), static=True)
    tf.add("odom", "base_link", 0, [0.0, 0, 0], q_yaw(0))
    tf.add("odom", "base_link", 100, [10.0, 0, 0], q_yaw(1.0))
    want = tf.lookup("map", "base_link", 30)
    state = tf.__getstate__()
    assert set(state) == {"cache_ns", "tolerance_ns", "_edges", "_warned_odom"}
    back = loads(dumps({"tf": tf}, {}), {})["tf"]
    got = back.lookup("map", "base_link", 30)
    assert np.array_equal(got.rotation, want.rotation)
    assert np.array_equal(got.translation, want.translation)
