"""What a random floor draws besides its rooms: the robot's motion, its scanner, how people sit,
stand and walk, the given detector, and whether a robot moves at all; and the **regimes** that
pin one of those axes to its hard end while the rest is drawn (``harstream simulate --regime``,
``harstream eval --worlds N --regime NAME|all``).

Everything is drawn from the floor's seed on a stream of its own, so a regime changes its axis
and nothing else: the same seed under ``side-on`` and ``default`` has the same rooms, the same
workers at the same times and the same scanner; only how they sit differs. The drawn values are
written to the truth file (``drawn``) with the regime's name.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from typing import TYPE_CHECKING, Any

from harstream.errors import ParameterError

if TYPE_CHECKING:  # numpy is imported where it is used: the CLI lists the regimes without it
    import numpy as np

# the ranges things are drawn from (the regimes pin the hard ends)
SPEED = (0.3, 1.0)  # m/s
LASER_RANGE = (6.0, 30.0)  # m
LASER_FOV_DEG = (180.0, 360.0)
LASER_BEAMS = (360, 1440)
LASER_NOISE = (0.005, 0.03)  # m
LEG_RADIUS = (0.04, 0.08)  # m: thinner at the ankle, thicker at the knee (the scan height)
DROPOUT = (0.0, 0.02)  # share of beams with no return
GIVEN_RANGE = (4.0, 8.0)  # m
GIVEN_NOISE = (0.05, 0.20)  # m
GIVEN_FOV_DEG = (180.0, 360.0)
GIVEN_FALSE = (0.0, 0.2)  # false detections per message
SLOW_SPEED = (0.4, 0.8)  # m/s: slow walkers
STOP_S = (10.0, 30.0)  # seconds a passer-by stops in the corridor
FIXED_SHARE = 0.15  # floors watched by a fixed observer, by default
MIN_LEG_BEAMS = 3  # returns a leg needs to be seen as one (the reach of a scanner's beams)
SEATED = ("facing", "away", "side-on")  # towards where the sensor looks from, back to it, 90 deg


@dataclass(frozen=True)
class Motion:
    """The robot's motion: speed (m/s); ``stop-and-look`` (holds a sweep of headings at each
    stop) or ``continuous`` (never holds); ``loop`` (every room, the same order every loop) or
    ``random-goals`` (rooms in a random order, each with its own probability); or ``fixed``:
    no robot moving, a sensor fixed in the corridor."""

    speed: float = 0.5
    mode: str = "stop-and-look"
    route: str = "random-goals"
    fixed: bool = False


@dataclass(frozen=True)
class Scanner:
    """The laser: range_max (m), field of view (degrees), beams, range noise (m, 1 sigma), the
    leg radius at its height (m) and the share of beams dropped."""

    range_max: float = 10.0
    fov_deg: float = 270.0
    beams: int = 541
    noise: float = 0.01
    leg_radius: float = 0.06
    dropout: float = 0.005
    range_min: float = 0.05

    @property
    def fov(self) -> float:
        return math.radians(self.fov_deg)

    @property
    def full_circle(self) -> bool:
        return self.fov_deg >= 360.0 - 1e-9

    @property
    def increment(self) -> float:
        """Radians between beams (a full circle does not repeat its first beam)."""
        return self.fov / (self.beams if self.full_circle else self.beams - 1)

    @property
    def angle_min(self) -> float:
        return -self.fov / 2

    @property
    def angle_max(self) -> float:
        return self.angle_min + (self.beams - 1) * self.increment

    def angles(self) -> np.ndarray:
        """(beams,) beam angles in the laser frame."""
        import numpy as np

        return self.angle_min + np.arange(self.beams) * self.increment

    @property
    def reach(self) -> float:
        """How far a leg gets MIN_LEG_BEAMS returns, and at most range_max."""
        return min(self.range_max, 2 * self.leg_radius / (MIN_LEG_BEAMS * self.increment))


@dataclass(frozen=True)
class Crowd:
    """How people behave: corridor traffic (light, medium, heavy), seated people's shares
    facing / away from / side-on to where the sensor looks from, the share of seated people
    with one leg hidden by a desk or chair, the share of slow walkers, the share of passers-by
    who stop in the corridor (10-30 s), mean seconds between standing groups there."""

    traffic: str = "medium"
    side_on: float = 0.0
    away: float = 0.5
    hidden: float = 0.0
    slow: float = 0.0
    stop: float = 0.25
    group_every_s: float = 0.0  # 0: no groups


@dataclass(frozen=True)
class Given:
    """The given detector (people_msgs positions): range (m), field of view (degrees), noise
    (m, 1 sigma), probability of finding someone in view, false detections per message."""

    range_m: float = 6.0
    fov_deg: float = 270.0
    noise: float = 0.05
    found: float = 0.9
    false_rate: float = 0.03

    @property
    def fov(self) -> float:
        return math.radians(self.fov_deg)


@dataclass(frozen=True)
class Scenario:
    """Everything drawn besides the rooms, and the regime it was drawn under."""

    regime: str
    motion: Motion
    scanner: Scanner
    crowd: Crowd
    given: Given

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["scanner"].update(
            angle_min=round(self.scanner.angle_min, 6),
            angle_max=round(self.scanner.angle_max, 6),
            angle_increment=round(self.scanner.increment, 8),
            leg_reach_m=round(self.scanner.reach, 3),
        )
        return d


# the office's sensors and robot (harstream simulate --layout office): as they always were
LEGACY = Scenario("office", Motion(), Scanner(), Crowd(), Given())


def _draw(seed: int) -> Scenario:
    import numpy as np

    rng = np.random.default_rng([seed, 7004])
    motion = Motion(
        speed=round(float(rng.uniform(*SPEED)), 3),
        mode=str(rng.choice(["stop-and-look", "continuous"])),
        route=str(rng.choice(["loop", "random-goals"])),
        fixed=bool(rng.random() < FIXED_SHARE),
    )
    fov = 360.0 if rng.random() < 0.25 else float(rng.uniform(*LASER_FOV_DEG))
    scanner = Scanner(
        range_max=round(float(rng.uniform(*LASER_RANGE)), 2),
        fov_deg=round(fov, 1),
        beams=int(rng.integers(LASER_BEAMS[0], LASER_BEAMS[1] + 1)),
        noise=round(float(rng.uniform(*LASER_NOISE)), 4),
        leg_radius=round(float(rng.uniform(*LEG_RADIUS)), 3),
        dropout=round(float(rng.uniform(*DROPOUT)), 4),
    )
    crowd = Crowd(
        traffic=str(rng.choice(["light", "medium", "heavy"])),
        side_on=round(float(rng.uniform(0.0, 0.5)), 3),
        away=round(float(rng.uniform(0.0, 1.0)), 3),
        hidden=round(float(rng.uniform(0.0, 0.4)), 3),
        slow=round(float(rng.uniform(0.0, 0.3)), 3),
        stop=round(float(rng.uniform(0.1, 0.4)), 3),
        group_every_s=round(float(rng.uniform(120.0, 900.0)), 1),
    )
    given = Given(
        range_m=round(float(rng.uniform(*GIVEN_RANGE)), 2),
        fov_deg=round(float(rng.uniform(*GIVEN_FOV_DEG)), 1),
        noise=round(float(rng.uniform(*GIVEN_NOISE)), 3),
        false_rate=round(float(rng.uniform(*GIVEN_FALSE)), 3),
    )
    return Scenario("default", motion, scanner, crowd, given)


def _fast(s: Scenario, rng: np.random.Generator) -> Scenario:
    return replace(s, motion=replace(s.motion, speed=SPEED[1], mode="continuous", fixed=False))


def _stop_and_look(s: Scenario, rng: np.random.Generator) -> Scenario:
    return replace(s, motion=replace(s.motion, speed=SPEED[0], mode="stop-and-look", fixed=False))


def _short(s: Scenario, rng: np.random.Generator) -> Scenario:
    return replace(s, scanner=replace(s.scanner, fov_deg=LASER_FOV_DEG[0], range_max=6.0))


def _long(s: Scenario, rng: np.random.Generator) -> Scenario:
    far = round(float(rng.uniform(20.0, LASER_RANGE[1])), 2)
    beams = LASER_BEAMS[1]  # a long-range lidar's fine steps: a leg gets 3 returns to ~9 m
    return replace(
        s, scanner=replace(s.scanner, fov_deg=LASER_FOV_DEG[1], range_max=far, beams=beams)
    )


def _side_on(s: Scenario, rng: np.random.Generator) -> Scenario:
    return replace(s, crowd=replace(s.crowd, side_on=1.0))


def _heavy(s: Scenario, rng: np.random.Generator) -> Scenario:
    c = replace(s.crowd, traffic="heavy", slow=0.5, stop=0.5, group_every_s=60.0)
    return replace(s, crowd=c)


def _given_noisy(s: Scenario, rng: np.random.Generator) -> Scenario:
    g = replace(
        s.given,
        range_m=GIVEN_RANGE[0],
        noise=GIVEN_NOISE[1],
        false_rate=GIVEN_FALSE[1],
    )
    return replace(s, given=g)


def _fixed(s: Scenario, rng: np.random.Generator) -> Scenario:
    return replace(s, motion=replace(s.motion, fixed=True))


def _nothing(s: Scenario, rng: np.random.Generator) -> Scenario:
    return s


# name: (what it pins, how)
REGIMES: dict[str, tuple[str, Callable[[Scenario, np.random.Generator], Scenario]]] = {
    "default": ("nothing: every axis drawn", _nothing),
    "fast-robot": (f"robot: {SPEED[1]:g} m/s, continuous patrol (never stops)", _fast),
    "stop-and-look": (f"robot: {SPEED[0]:g} m/s, stop-and-look at every stop", _stop_and_look),
    "short-scanner": ("laser: 180 degrees, 6 m", _short),
    "long-lidar": ("laser: 360 degrees, 20-30 m, 1440 beams", _long),
    "side-on": ("people: every seated person side-on to the sensor (one leg shows)", _side_on),
    "heavy-traffic": (
        "corridor: heavy traffic, half the passers-by slow, half stopping, groups every minute",
        _heavy,
    ),
    "given-noisy": ("given detector: 4 m, 20 cm noise, 0.2 false alarms per message", _given_noisy),
    "fixed-observer": ("no robot: a fixed sensor on a corridor flow and a queue at a stop", _fixed),
}


def regime_names() -> tuple[str, ...]:
    return tuple(REGIMES)


def draw_scenario(seed: int, regime: str = "default") -> Scenario:
    """The scenario of floor ``seed`` under ``regime`` (its axis pinned, the rest drawn)."""
    if regime not in REGIMES:
        raise ParameterError(f"regime must be one of {', '.join(REGIMES)}, got {regime!r}")
    import numpy as np

    rng = np.random.default_rng([seed, 7009])
    return replace(REGIMES[regime][1](_draw(seed), rng), regime=regime)
