"""People positions already in the recording (people_msgs/PositionMeasurementArray, PoseArray),
placed in the world: the third source of detections, beside the camera and the laser."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from harstream.geometry.placement import Placement
from harstream.observation import FloatArray, IntArray
from harstream.sources import convert


@dataclass(frozen=True)
class GivenBatch:
    """A batch of position messages placed in the world: per detection its stamp, map-frame
    position (NaN without TF), score, ``no_tf`` flag and the seconds it stands for; per message
    (``stamps``, ``periods``) and the rows of its detections (``spans``: start, stop)."""

    t_ns: IntArray
    xy: FloatArray
    score: FloatArray
    no_tf: npt.NDArray[np.bool_]
    seconds: FloatArray
    stamps: IntArray
    periods: FloatArray
    spans: list[tuple[int, int]]


def place_given(
    batch: list[Any], place: Placement, period: Callable[[str, int], float]
) -> GivenBatch:
    """Messages with ``topic``, ``msg`` and ``t_bag``, in whatever frame they come (an unset
    stamp takes the bag time; an empty frame id is the world frame); ``period(key, stamp)``:
    the seconds a message stands for."""
    ts, xys, scores, no_tf, secs = [], [], [], [], []
    stamps: list[int] = []
    periods: list[float] = []
    spans: list[tuple[int, int]] = []
    rows = 0
    for p in batch:
        topic = p.topic
        given = convert.given_positions(p.msg)
        if given is None:
            place.warn_once(f"type-{topic}", f"{topic}: not a positions message; skipped")
            continue
        t, fr, xyz, score = given
        if t == 0:
            place.warn_once(f"stamp-{topic}", f"{topic}: header stamps are 0; bag time used")
            t = p.t_bag
        seconds = period("positions:" + topic, t)
        stamps.append(t)
        periods.append(seconds)
        spans.append((rows, rows + len(xyz)))
        if len(xyz) == 0:
            continue
        if not fr:
            fr = place.world("map")
            place.warn_once(f"frame-{topic}", f"{topic}: no frame id; taken to be {fr}")
        tr = place.transform(fr, t)
        xys.append(np.full((len(xyz), 2), np.nan) if tr is None else tr.apply(xyz)[:, :2])
        no_tf.append(np.full(len(xyz), tr is None))
        ts.append(np.full(len(xyz), t, np.int64))
        scores.append(score)
        secs.append(np.full(len(xyz), seconds))
        rows += len(xyz)
    return GivenBatch(
        np.concatenate(ts) if ts else np.zeros(0, np.int64),
        np.concatenate(xys) if xys else np.zeros((0, 2)),
        np.concatenate(scores) if scores else np.zeros(0),
        np.concatenate(no_tf) if no_tf else np.zeros(0, bool),
        np.concatenate(secs) if secs else np.zeros(0),
        np.array(stamps, np.int64),
        np.array(periods, np.float64),
        spans,
    )
