"""The camera stage alone: which frames it uses and pairs, the seconds each stands for, the
views it takes, and frames without intrinsics skipped with one warning."""

from __future__ import annotations

import numpy as np
import pytest

from harstream.geometry.placement import Placement
from harstream.geometry.tf import TfBuffer
from harstream.perception.camera_stage import CameraStage
from harstream.perception.laser_stage import Periods
from harstream.sim.recording import simulate_recording
from harstream.sources.recording import Recording


@pytest.fixture(scope="module")
def frames(tmp_path_factory):
    """Ten seconds of the office's camera (2 Hz), every message in order."""
    bag = simulate_recording(
        tmp_path_factory.mktemp("cam") / "c.bag", "bag", 10.0, 2, sensors=("camera",)
    ).path
    with Recording([bag]) as rec:
        return [(m.topic, m.msgtype, m.msg) for m in rec.messages()]


def _run(frames, every, with_info=True):
    tf = TfBuffer(cache_ns=60 * 10**9)
    place = Placement(tf)
    stage = CameraStage("depth", None, every, 5.0, True, Periods())
    got = []
    for topic, msgtype, msg in frames:
        if msgtype.endswith("TFMessage"):
            tf.add_message(msg, static="static" in topic)
    for topic, msgtype, msg in frames:
        if msgtype.endswith("CameraInfo") and with_info:
            stage.camera_info(msg)
        elif msgtype.endswith(("/Image", "CompressedImage")):
            role = "depth" if "depth" in topic else "camera"
            stage.arrived(role, msg)
            if role == stage.primary:
                got.append(stage(msg, role, place))
    return got


def test_every_nth_depth_frame_is_used_paired_with_its_colour_frame(frames):
    every = _run(frames, 1)
    half = _run(frames, 2)
    n = len(every)
    assert n >= 15 and all(f is not None for f in every)
    assert [f is not None for f in half] == [k % 2 == 0 for k in range(n)]
    used = [f for f in every if f is not None]
    assert all(f.drawn_at is not None and abs(f.drawn_at - f.stamp) <= 60_000_000 for f in used)
    seconds = [f.view_s for f in used[1:]]  # the first stands for no time: no view
    assert used[0].view is None and all(f.view is not None for f in used[1:])
    assert np.allclose(seconds, np.diff([f.stamp for f in used]) / 1e9)
    people = [f for f in used if len(f.t_ns)]
    assert people, "the office camera should see someone in ten seconds"
    for f in people:
        placed = ~(f.no_depth | f.no_tf)
        assert np.isfinite(f.xy[placed]).all() and (f.t_ns == f.stamp).all()
        assert len(f.score) == len(f.boxes) == len(f.seconds)


def test_frames_without_camera_info_are_skipped_with_one_warning(frames):
    with pytest.warns(UserWarning, match="no CameraInfo") as said:
        got = _run(frames, 1, with_info=False)
    assert got and all(f is None for f in got)
    assert sum("no CameraInfo" in str(w.message) for w in said) == 1
