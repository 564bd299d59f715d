"""When each place of a simulated floor is used, week after week: schedules drawn from a seed.

For multi-day recordings (issue 29) every place gets a weekly schedule of its kind, and the
truth of a forecast is each schedule's probability that someone dwells there at a moment:

* **desk**: its working days (Monday-Friday; for a third of desks four or three of them, or
  Tuesday-Saturday) from a start (7:30-10:00) to an end (16:00-19:00), most with a lunch gap
  (30-60 min from 12:00-13:00), present in 75-95 % of that time; weekends and nights nearly empty;
  a worker may change habits half-way (from some day on, hours shifted by 1-2 h);
* **meeting**: one or two weekdays, a block of 1-2 h between 9:00 and 17:00;
* **lunch** (the kitchen table): weekdays 11:30-14:00, and a short coffee at 10:00 and 15:00;
* **irregular** (the lounge sofa): now and then, any day, 8:00-20:00.

Holidays (a weekday in about 20 of them) leave every place empty but for its background. Times
are the office's local time: a day starts at its local midnight, ``epoch_ns`` (a Monday's, in
UTC ns; :mod:`harstream.sim.weeks` draws the office's offset from UTC). Deterministic by seed.

>>> s = draw_schedules(["desk"], np.random.default_rng(0), days=21)[0]
>>> monday_11, saturday_11 = 11 * HOUR, (5 * 24 + 11) * HOUR
>>> p = s.probability(np.array([monday_11, saturday_11]) + s.epoch_ns)
>>> bool(p[0] > 0.7 and p[1] < 0.1)
True
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np

from harstream.errors import ParameterError
from harstream.observation import FloatArray, IntArray

NS = 1_000_000_000
HOUR = 3600 * NS
DAY = 24 * HOUR
MONDAY_NS = int(np.datetime64("2026-03-02T00:00:00", "ns").astype(np.int64))  # a Monday
KINDS = ("desk", "meeting", "lunch", "irregular")
BACKGROUND = 0.02  # chance someone is at a place outside its schedule
HOLIDAY_SHARE = 0.05  # of the weekdays


@dataclass(frozen=True)
class Block:
    """Someone there with ``presence`` on ``days`` (0 Monday .. 6 Sunday), hours [start, end)."""

    days: tuple[int, ...]
    start_h: float
    end_h: float
    presence: float


@dataclass(frozen=True)
class Schedule:
    """A place's week: its blocks (before ``change_day``, and ``changed`` from that day on, both
    counted from ``epoch_ns``, a Monday's local midnight), its background and its holidays."""

    kind: str
    blocks: tuple[Block, ...]
    background: float = BACKGROUND
    holidays: tuple[int, ...] = ()
    change_day: int | None = None
    changed: tuple[Block, ...] = ()
    epoch_ns: int = MONDAY_NS

    def probability(self, t_ns: IntArray) -> FloatArray:
        """P(someone dwells at the place) at UTC ns ``t_ns``."""
        t = np.asarray(t_ns, np.int64) - self.epoch_ns
        day = t // DAY
        weekday = day % 7
        hour = (t % DAY) / HOUR
        p = np.full(len(t), self.background)
        late = np.zeros(len(t), bool) if self.change_day is None else day >= self.change_day
        for blocks, when in ((self.blocks, ~late), (self.changed, late)):
            for b in blocks:
                on = when & np.isin(weekday, b.days) & (hour >= b.start_h) & (hour < b.end_h)
                p = np.where(on, np.maximum(p, b.presence), p)
        off = np.isin(day, self.holidays)
        return np.asarray(np.where(off, self.background, p))

    def to_json(self) -> dict[str, Any]:
        """The schedule as the truth file holds it."""
        return asdict(self)


def draw_schedules(
    kinds: list[str], rng: np.random.Generator, days: int, epoch_ns: int = MONDAY_NS
) -> list[Schedule]:
    """One schedule per place kind (of KINDS), the floor's holidays shared, over ``days`` from
    ``epoch_ns`` (the local midnight of a Monday, as UTC ns)."""
    if days < 1:
        raise ParameterError(f"days must be >= 1, got {days!r}")
    bad = sorted(set(kinds) - set(KINDS))
    if bad:
        raise ParameterError(f"unknown place kinds {bad}: of {', '.join(KINDS)}")
    weekdays = [d for d in range(days) if d % 7 < 5]
    n_off = int(rng.binomial(len(weekdays), HOLIDAY_SHARE)) if weekdays else 0
    holidays = tuple(sorted(int(d) for d in rng.choice(weekdays, n_off, replace=False)))
    return [replace(_draw(k, rng, days, holidays), epoch_ns=epoch_ns) for k in kinds]


def _draw(kind: str, rng: np.random.Generator, days: int, holidays: tuple[int, ...]) -> Schedule:
    week = (0, 1, 2, 3, 4)
    if kind == "desk":
        blocks = _desk(rng, _workdays(rng))
        change = None
        changed: tuple[Block, ...] = ()
        if days >= 14 and rng.random() < 0.3:  # a new habit from half-way on
            change = days // 2
            shift = float(rng.choice([-2.0, -1.0, 1.0, 2.0]))
            changed = tuple(
                Block(b.days, b.start_h + shift, b.end_h + shift, b.presence) for b in blocks
            )
        return Schedule(kind, blocks, BACKGROUND / 2, holidays, change, changed)
    if kind == "meeting":
        n = int(rng.integers(1, 3))
        meetings = []
        for d in rng.choice(week, n, replace=False).tolist():
            start = float(rng.integers(18, 31)) / 2  # 9:00-15:00, on the half hour
            length = float(rng.choice([1.0, 1.5, 2.0]))
            meetings.append(Block((int(d),), start, start + length, 0.9))
        return Schedule(kind, tuple(meetings), BACKGROUND, holidays)
    if kind == "lunch":
        p = float(rng.uniform(0.6, 0.9))
        blocks = (
            Block(week, 11.5, 14.0, p),
            Block(week, 10.0, 10.25, 0.3),
            Block(week, 15.0, 15.25, 0.3),
        )
        return Schedule(kind, blocks, BACKGROUND, holidays)
    every = tuple(range(7))  # irregular: now and then, any day
    return Schedule(kind, (Block(every, 8.0, 20.0, float(rng.uniform(0.1, 0.3))),), BACKGROUND)


def _workdays(rng: np.random.Generator) -> tuple[int, ...]:
    """A desk's working week: Monday-Friday (65 %), four of them (20 %), three (5 %), or
    Tuesday-Saturday (10 %)."""
    u = rng.random()
    if u < 0.65:
        return (0, 1, 2, 3, 4)
    if u < 0.9:
        n = 4 if u < 0.85 else 3
        return tuple(sorted(int(d) for d in rng.choice(5, n, replace=False)))
    return (1, 2, 3, 4, 5)


def _desk(rng: np.random.Generator, week: tuple[int, ...]) -> tuple[Block, ...]:
    start = float(rng.uniform(7.5, 10.0))
    end = float(rng.uniform(16.0, 19.0))
    p = float(rng.uniform(0.75, 0.95))
    if rng.random() < 0.8:  # a lunch gap
        lunch = float(rng.uniform(12.0, 13.0))
        back = lunch + float(rng.uniform(0.5, 1.0))
        return (Block(week, start, lunch, p), Block(week, back, end, p))
    return (Block(week, start, end, p),)
