"""Message types: a typestore per recording, from the definitions it stores, over a base store.

Bags without stored definitions (ROS2 before Iron) fall back to the base store (ROS2 Humble;
ROS1 Noetic for ROS1 data). ``people_msgs`` is not in rosbags' stores and is added here.
"""

from __future__ import annotations

from typing import Any

from rosbags.typesys import Stores, get_types_from_msg, get_typestore

POSITION_MEASUREMENT = """std_msgs/Header header
string name
string object_id
geometry_msgs/Point pos
float64 reliability
float64[9] covariance
byte initialization
"""
POSITION_MEASUREMENT_ARRAY = """std_msgs/Header header
people_msgs/PositionMeasurement[] people
float32[] cooccurrence
"""
TF_MESSAGE = "geometry_msgs/TransformStamped[] transforms\n"
EXTRA = {
    "people_msgs/msg/PositionMeasurement": POSITION_MEASUREMENT,
    "people_msgs/msg/PositionMeasurementArray": POSITION_MEASUREMENT_ARRAY,
}


def normalise_type(name: str) -> str:
    """ROS1 ``pkg/Type`` -> ``pkg/msg/Type`` (rosbags' spelling)."""
    parts = name.strip().split("/")
    return f"{parts[0]}/msg/{parts[1]}" if len(parts) == 2 else name.strip()


def base_store(ros1: bool) -> Any:
    """A fresh typestore with the standard types of ROS1 Noetic or ROS2 Humble, plus people_msgs
    (and tf2_msgs, which rosbags' Noetic store lacks)."""
    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    types: dict[str, Any] = {}
    extra = dict(EXTRA)
    if "tf2_msgs/msg/TFMessage" not in store.fielddefs:
        extra["tf2_msgs/msg/TFMessage"] = TF_MESSAGE
    for name, text in extra.items():
        types.update(get_types_from_msg(text, name))
    store.register(types)
    return store


def split_ros1_definition(text: str, msgtype: str) -> dict[str, str]:
    """A concatenated ROS1/ros2msg definition (main type, then ``MSG: pkg/Type`` sections
    separated by lines of ``=``) as {type name: its own text}."""
    out: dict[str, str] = {}
    name, lines = normalise_type(msgtype), list[str]()
    for line in text.splitlines():
        if line.startswith("=" * 10):
            out[name] = "\n".join(lines)
            name, lines = "", []
        elif line.startswith("MSG: ") and not name:
            name = normalise_type(line[5:])
        else:
            lines.append(line)
    if name:
        out[name] = "\n".join(lines)
    return out


def register_definition(store: Any, msgtype: str, text: str) -> bool:
    """Register a stored message definition; False when it cannot be parsed."""
    types: dict[str, Any] = {}
    try:
        for name, body in split_ros1_definition(text, msgtype).items():
            types.update(get_types_from_msg(body, name))
        store.register(types)
    except Exception:
        return False
    return True


def knows(store: Any, msgtype: str) -> bool:
    """Whether the store can decode ``msgtype``."""
    return normalise_type(msgtype) in store.fielddefs
