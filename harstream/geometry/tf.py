"""A TF buffer with tf2's semantics: static and dynamic transforms, interpolation, chains.

``lookup(target, source, t)`` returns the transform that maps points expressed in ``source``
into ``target`` at bag time ``t`` (tf2's ``lookupTransform(target, source, time)``), through the
frames' common ancestor. Dynamic transforms are interpolated (linear translation, slerp
rotation); asking beyond the stored history by more than ``tolerance_ns`` is an
:class:`ExtrapolationError`. Frame ids with a leading ``/`` (ROS1) are the same frame.
Memory: dynamic history older than ``cache_ns`` before the newest transform is dropped.
Speed: a run asks for the same edges at the same stamps many times between two TF messages (a
scan's sensor, then the robot under its people), so what was looked up is remembered until the
next transform arrives; static edges are computed once.
"""

from __future__ import annotations

import bisect
import math
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from harstream.errors import HarstreamError
from harstream.observation import FloatArray

MEMO = 4096  # lookups remembered at most (they are forgotten at each new transform anyway)


class TfError(HarstreamError):
    """A transform cannot be looked up."""


class ExtrapolationError(TfError):
    """The time asked for lies outside the transforms' history."""


def frame(name: str) -> str:
    """A frame id with ROS1's leading ``/`` removed."""
    return name.strip().lstrip("/")


def quat_to_matrix(q: FloatArray) -> FloatArray:
    """(3, 3) rotation of a unit quaternion (x, y, z, w)."""
    x, y, z, w = (float(v) for v in q)  # four floats: plain Python beats numpy here
    n = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def yaw_of(q: FloatArray) -> float:
    """Heading (rad) of a quaternion (x, y, z, w) about the z axis."""
    x, y, z, w = q
    return float(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))


def slerp(q0: FloatArray, q1: FloatArray, f: float) -> FloatArray:
    """Spherical interpolation between unit quaternions, f in [0, 1]."""
    d = float(np.dot(q0, q1))
    if d < 0:
        q1, d = -q1, -d
    if d > 0.9995:
        q = q0 + f * (q1 - q0)
        return np.asarray(q / math.sqrt(q.dot(q)))  # what np.linalg.norm computes, sooner
    theta = np.arccos(d)
    return np.asarray((np.sin((1 - f) * theta) * q0 + np.sin(f * theta) * q1) / np.sin(theta))


@dataclass(frozen=True)
class Transform:
    """Rigid transform: p_target = rotation @ p_source + translation (metres)."""

    rotation: FloatArray
    translation: FloatArray

    @staticmethod
    def identity() -> Transform:
        return Transform(np.eye(3), np.zeros(3))

    def __matmul__(self, other: Transform) -> Transform:
        """self after other."""
        return Transform(
            self.rotation @ other.rotation, self.rotation @ other.translation + self.translation
        )

    def inverse(self) -> Transform:
        rt = self.rotation.T
        return Transform(rt, -rt @ self.translation)

    def apply(self, points: FloatArray) -> FloatArray:
        """(N, 3) points mapped by the transform."""
        return np.asarray(np.asarray(points, dtype=np.float64) @ self.rotation.T + self.translation)

    @property
    def yaw(self) -> float:
        """Heading of the rotation about z (rad)."""
        return float(np.arctan2(self.rotation[1, 0], self.rotation[0, 0]))


@dataclass
class _Edge:
    parent: str
    static: bool
    times: list[int] = field(default_factory=list)
    trans: list[FloatArray] = field(default_factory=list)
    quats: list[FloatArray] = field(default_factory=list)
    fixed: Transform | None = None  # a static edge's transform, once computed


class TfBuffer:
    """Transforms between frames over bag time.

    Args:
        cache_ns: dynamic history kept before the newest transform of each edge (default 30 s).
        tolerance_ns: how far beyond the history a lookup may reach (default 100 ms), the
            newest/oldest transform being used unchanged there.
    """

    def __init__(self, cache_ns: int = 30 * 10**9, tolerance_ns: int = 10**8) -> None:
        self.cache_ns = cache_ns
        self.tolerance_ns = tolerance_ns
        self._edges: dict[str, _Edge] = {}
        self._warned_odom = False
        self._fresh()

    def _fresh(self) -> None:
        """Forget what was derived from the edges (their frames, chains, lookups)."""
        self._frames: set[str] = set(self._edges) | {e.parent for e in self._edges.values()}
        self._chains: dict[str, list[str]] = {}
        self._looked: dict[tuple[str, str, int], Transform] = {}
        self._at: dict[tuple[str, int], Transform] = {}

    def __getstate__(self) -> dict[str, Any]:
        """A saved state holds the edges, not what was derived from them."""
        keep = ("cache_ns", "tolerance_ns", "_edges", "_warned_odom")
        return {k: self.__dict__[k] for k in keep}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        for e in self._edges.values():
            e.fixed = None
        self._fresh()

    @property
    def frames(self) -> set[str]:
        """Every frame seen (do not change it)."""
        return self._frames

    def add(
        self,
        parent: str,
        child: str,
        t_ns: int,
        translation: FloatArray,
        rotation: FloatArray,
        static: bool = False,
    ) -> None:
        """Add parent -> child at ``t_ns`` (translation (3,), quaternion (x, y, z, w))."""
        parent, child = frame(parent), frame(child)
        edge = self._edges.get(child)
        if edge is None or edge.parent != parent or edge.static != static:
            edge = self._edges[child] = _Edge(parent, static)  # re-parenting restarts history
            self._fresh()
        if self._looked:
            self._looked.clear()
            self._at.clear()
        t_q = np.asarray(translation, dtype=np.float64), np.asarray(rotation, dtype=np.float64)
        if static:
            edge.times, edge.trans, edge.quats = [t_ns], [t_q[0]], [t_q[1]]
            edge.fixed = None
            return
        times = edge.times
        if not times or t_ns >= times[-1]:  # the usual case: in order
            times.append(t_ns)
            edge.trans.append(t_q[0])
            edge.quats.append(t_q[1])
        else:
            k = bisect.bisect_right(times, t_ns)
            times.insert(k, t_ns)
            edge.trans.insert(k, t_q[0])
            edge.quats.insert(k, t_q[1])
        cut = bisect.bisect_left(edge.times, edge.times[-1] - self.cache_ns)
        if cut > 1:  # keep one transform older than the window for interpolation
            del edge.times[: cut - 1], edge.trans[: cut - 1], edge.quats[: cut - 1]

    def add_message(self, msg: Any, static: bool = False) -> None:
        """Add every transform of a tf2_msgs/TFMessage (stamps from the transforms' headers)."""
        for ts in msg.transforms:
            st = ts.header.stamp
            tr, q = ts.transform.translation, ts.transform.rotation
            self.add(
                ts.header.frame_id,
                ts.child_frame_id,
                st.sec * 10**9 + st.nanosec,
                np.array([tr.x, tr.y, tr.z]),
                np.array([q.x, q.y, q.z, q.w]),
                static,
            )

    def _edge_at(self, child: str, t_ns: int) -> Transform:
        e = self._edges[child]
        if e.static:
            if e.fixed is None:
                e.fixed = Transform(quat_to_matrix(e.quats[0]), e.trans[0])
            return e.fixed
        key = (child, t_ns)
        got = self._at.get(key)
        if got is None:
            got = self._at[key] = self._dynamic_at(e, child, t_ns)
        return got

    def _dynamic_at(self, e: _Edge, child: str, t_ns: int) -> Transform:
        k = bisect.bisect_left(e.times, t_ns)
        if k < len(e.times) and e.times[k] == t_ns:
            return Transform(quat_to_matrix(e.quats[k]), e.trans[k])
        if k == 0 or k == len(e.times):
            edge_t = e.times[0] if k == 0 else e.times[-1]
            if abs(t_ns - edge_t) > self.tolerance_ns:
                raise ExtrapolationError(
                    f"{e.parent} -> {child}: {t_ns} ns is outside the history "
                    f"[{e.times[0]}, {e.times[-1]}] by {abs(t_ns - edge_t) / 1e9:.3f} s"
                )
            i = 0 if k == 0 else -1
            return Transform(quat_to_matrix(e.quats[i]), e.trans[i])
        t0, t1 = e.times[k - 1], e.times[k]
        f = (t_ns - t0) / (t1 - t0)
        trans = (1 - f) * e.trans[k - 1] + f * e.trans[k]
        return Transform(quat_to_matrix(slerp(e.quats[k - 1], e.quats[k], f)), trans)

    def _chain(self, name: str) -> list[str]:
        got = self._chains.get(name)
        if got is not None:
            return got
        out = [name]
        while out[-1] in self._edges:
            out.append(self._edges[out[-1]].parent)
            if len(out) > 64:
                raise TfError(f"a loop in the TF tree above {name}")
        self._chains[name] = out
        return out

    def lookup(self, target: str, source: str, t_ns: int) -> Transform:
        """The transform mapping points in ``source`` to ``target`` at ``t_ns``."""
        target, source = frame(target), frame(source)
        if target == source:
            return Transform.identity()
        key = (target, source, t_ns)
        got = self._looked.get(key)
        if got is None:
            if len(self._looked) >= MEMO:  # static TF only: nothing ever clears it
                self._looked.clear()
                self._at.clear()
            got = self._looked[key] = self._lookup(target, source, t_ns)
        return got

    def _lookup(self, target: str, source: str, t_ns: int) -> Transform:
        up_s, up_t = self._chain(source), self._chain(target)
        in_t = set(up_t)
        common = next((f for f in up_s if f in in_t), None)
        if common is None:
            known = ", ".join(sorted(self.frames)) or "none"
            raise TfError(f"no TF chain between {target} and {source} (frames: {known})")
        # composing with the identity is exact, so the first edge of each side starts its chain
        to_common = _compose([self._edge_at(c, t_ns) for c in up_s[: up_s.index(common)]])
        up = _compose([self._edge_at(c, t_ns) for c in up_t[: up_t.index(common)]])
        if up is None:
            return to_common or Transform.identity()
        return up.inverse() @ (to_common or Transform.identity())

    def world_frame(self) -> str:
        """``map`` when the tree has it, else ``odom`` (with a warning, once)."""
        if "map" in self.frames:
            return "map"
        if not self._warned_odom:
            self._warned_odom = True
            warnings.warn("no map frame in TF: odom serves as the world frame", stacklevel=2)
        return "odom"

    def robot_pose(self, t_ns: int, base: str = "base_link") -> tuple[float, float, float]:
        """(x, y, yaw) of the robot base in the world frame at ``t_ns``."""
        tr = self.lookup(self.world_frame(), base, t_ns)
        return float(tr.translation[0]), float(tr.translation[1]), tr.yaw


def _compose(edges: list[Transform]) -> Transform | None:
    """The edges of a chain (child first) composed: the last one after ... after the first;
    None for no edges."""
    if not edges:
        return None
    out = edges[0]
    for e in edges[1:]:
        out = e @ out
    return out
