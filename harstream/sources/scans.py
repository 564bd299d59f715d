"""A recording's LaserScans with each one's transform to the world frame, when the recording
has TF: what ``harstream legs`` and ``harstream eval-people`` track people in."""

from __future__ import annotations

import warnings
from typing import Any

from harstream.sources import convert
from harstream.sources.recording import Recording


def scans_with_tf(
    rec: Recording, topics: set[str], extra: str | None = None
) -> tuple[list[convert.Scan], list[Any] | None, list[tuple[int, Any]]]:
    """The scans of ``topics`` in bag-time order; each one's transform to the world frame
    (None for a scan before the TF history or of a frame TF does not reach; the whole list
    None without TF); and the (bag time, message) pairs of the topic ``extra``."""
    from harstream.geometry.placement import Placement
    from harstream.geometry.tf import TfBuffer

    tf_topics = {t.topic: t.role for t in rec.topics if t.role in ("tf", "tf_static")}
    scans, extra_msgs = [], []
    tf = TfBuffer(cache_ns=1 << 62)  # the whole recording: scans are placed once read
    for m in rec.messages(set(topics) | set(tf_topics) | ({extra} if extra else set())):
        if m.topic in tf_topics:
            tf.add_message(m.msg, static=tf_topics[m.topic] == "tf_static")
        elif m.topic == extra:
            extra_msgs.append((m.t_ns, m.msg))
        else:
            scans.append(convert.laser_scan(m.msg))
    placed = None
    if tf.frames:
        place = Placement(tf)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # a scan before the TF history: not placed
            placed = [place.transform(s.frame, s.t_ns) for s in scans]
    return scans, placed, extra_msgs
