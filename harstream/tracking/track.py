"""One tracked person's state for :mod:`harstream.tracking.people`: a constant-velocity Kalman
filter in plain floats, and what the tracker's rules ask of a track's detections."""

from __future__ import annotations

import math
from dataclasses import dataclass, field


@dataclass
class Track:
    """One person: state x, y, vx, vy and its covariance, in plain floats (a scan sees a
    handful of people: numpy's per-call cost would dominate). The two axes move alike and are
    measured alike (isotropic noise), so the 4 x 4 covariance is [[a, b], [b, c]] ⊗ I2 from the
    start on and always: ``p`` is (a, b, c), a position's variance, its covariance with the
    velocity on the same axis, and a velocity's variance."""

    id: int
    x: list[float]
    p: tuple[float, float, float]
    c: float
    hits: int
    seen: int  # bag time of the last hit
    speed: float = 0.0  # m/s at the last hit
    confirmed: bool = False
    paired: bool = True  # took a leg pair once (else it moved, or stayed still long enough)
    origin: tuple[float, float] = (0.0, 0.0)  # where it started
    last: tuple[float, float] = (0.0, 0.0)  # the last detection it took
    path: float = 0.0  # metres from detection to detection since it started
    missed: int = 0  # scans in a row without a hit
    born: int = 0  # bag time it started
    leg_seen: int = 0  # bag time it last took a pair or a leg (not a weak one)
    scans: int = 1  # scans since it started (its first included)
    sums: tuple[float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0)  # n x y x² y²
    history: list[tuple[int, float, float, float]] = field(default_factory=list)  # tentative

    def took(self, z: tuple[float, float]) -> None:
        """Count a detection it took in the sums of its positions (from its origin: no
        cancellation far from the frame's)."""
        n, sx, sy, sxx, syy = self.sums
        x, y = z[0] - self.origin[0], z[1] - self.origin[1]
        self.sums = (n + 1, sx + x, sy + y, sxx + x * x, syy + y * y)
        self.path += math.hypot(z[0] - self.last[0], z[1] - self.last[1])
        self.last = (z[0], z[1])

    @property
    def spread(self) -> float:
        """Metres: the standard deviation (per axis, root mean square) of the detections it
        took after the one it started from (which may be another object's)."""
        n, sx, sy, sxx, syy = self.sums
        if n < 2:
            return 0.0
        var = (sxx - sx * sx / n) + (syy - sy * sy / n)
        return math.sqrt(max(0.0, var / (2 * n)))

    def walks(self, walk_m: float, straight: float) -> bool:
        """Whether it walks: its filtered position is ``walk_m`` or more from where it started,
        and at least ``straight`` of its detections' path (a filtered speed would not do: two
        noisy detections of a chair's leg make one; nor a distance alone: hops between two
        chairs taken for legs in turn go back and forth)."""
        d = math.hypot(self.x[0] - self.origin[0], self.x[1] - self.origin[1])
        return d >= walk_m and d >= straight * self.path

    def correct(self, z: tuple[float, float], noise: float) -> None:
        """The Kalman update with a position z (noise: its standard deviation), per axis:
        S = a + r², K = (a, b) / S, P <- P - K H P."""
        a, b, c = self.p
        s = a + noise * noise
        ka, kb = a / s, b / s
        x = self.x
        v0, v1 = z[0] - x[0], z[1] - x[1]
        x[0] += ka * v0
        x[1] += ka * v1
        x[2] += kb * v0
        x[3] += kb * v1
        self.p = (a - ka * a, b - ka * b, c - kb * b)
