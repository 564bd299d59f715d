"""Weekly schedules of a floor's places, drawn from a seed."""

from __future__ import annotations

import json

import numpy as np
import pytest

from harstream.errors import ParameterError
from harstream.sim.schedule import DAY, HOUR, KINDS, draw_schedules


def _at(s, day: int, hour: float) -> float:
    return float(s.probability(np.array([s.epoch_ns + day * DAY + int(hour * HOUR)]))[0])


def _workday(s, week: int) -> int:
    """The first of the schedule's working days in ``week`` that is no holiday."""
    days = {d for b in s.blocks for d in b.days}
    return next(d for d in range(7 * week, 7 * week + 7) if d % 7 in days and d not in s.holidays)


def test_the_same_seed_draws_the_same_week_and_it_is_saved_as_json():
    a = draw_schedules(list(KINDS), np.random.default_rng(3), days=21)
    b = draw_schedules(list(KINDS), np.random.default_rng(3), days=21)
    assert [s.to_json() for s in a] == [s.to_json() for s in b]
    assert json.loads(json.dumps([s.to_json() for s in a]))[0]["kind"] == "desk"
    c = draw_schedules(list(KINDS), np.random.default_rng(4), days=21)
    assert [s.to_json() for s in a] != [s.to_json() for s in c]


def test_desks_are_used_on_weekdays_by_day_and_lunch_at_noon():
    for seed in range(20):
        desk, meeting, lunch, sofa = draw_schedules(list(KINDS), np.random.default_rng(seed), 21)
        work = [_workday(desk, 0)]
        assert _at(desk, work[0], 11.0) >= 0.75, seed
        off = sorted(set(range(7)) - {d for b in desk.blocks for d in b.days})
        assert len(off) >= 2 and all(_at(desk, d, 11.0) < 0.1 for d in off)  # its days off
        assert _at(desk, 2, 3.0) < 0.1  # the night
        assert _at(lunch, work[0], 12.5) >= 0.6 > _at(lunch, work[0], 17.0)
        days = [d for d in range(14) if d not in meeting.holidays]
        used = {d % 7 for d in days if max(_at(meeting, d, h / 2) for h in range(48)) > 0.5}
        assert 1 <= len(used) <= 2, (seed, used)
        assert 0.1 <= _at(sofa, 6, 12.0) <= 0.3  # now and then, weekends too
        for d in desk.holidays:  # a holiday empties every place
            assert d % 7 < 5 and _at(desk, d, 11.0) < 0.1 and _at(lunch, d, 12.5) < 0.1


def test_most_desks_work_monday_to_friday_some_part_time_some_into_saturday():
    weeks = [
        tuple(draw_schedules(["desk"], np.random.default_rng(seed), 7)[0].blocks[0].days)
        for seed in range(200)
    ]
    monday_friday = sum(w == (0, 1, 2, 3, 4) for w in weeks)
    part_time = sum(len(w) in (3, 4) for w in weeks)
    saturday = sum(w == (1, 2, 3, 4, 5) for w in weeks)
    assert 110 <= monday_friday <= 150 and 30 <= part_time <= 70 and 8 <= saturday <= 35
    assert monday_friday + part_time + saturday == 200


def test_a_lunch_gap_and_a_habit_change_half_way():
    gaps = changes = 0
    for seed in range(40):
        (desk,) = draw_schedules(["desk"], np.random.default_rng(seed), days=28)
        if len(desk.blocks) == 2:
            gaps += 1
            lunch = (desk.blocks[0].end_h + desk.blocks[1].start_h) / 2
            day = _workday(desk, 0)
            assert _at(desk, day, lunch) < 0.1 < _at(desk, day, desk.blocks[0].start_h + 0.1)
        if desk.change_day is not None:
            changes += 1
            assert desk.change_day == 14
            first = desk.blocks[0].start_h
            shift = round(desk.changed[0].start_h - first, 6)
            assert shift in (-2.0, -1.0, 1.0, 2.0)
            probe = first + 0.1 if shift > 0 else first - 0.5  # in one week's hours only
            before, after = _workday(desk, 0), _workday(desk, 2)
            assert (_at(desk, before, probe) > 0.5) != (_at(desk, after, probe) > 0.5)
    assert 20 < gaps < 40 and 4 < changes < 25


def test_bad_arguments():
    with pytest.raises(ParameterError, match="unknown place kinds"):
        draw_schedules(["desk", "bar"], np.random.default_rng(0), days=7)
    with pytest.raises(ParameterError, match="days"):
        draw_schedules(["desk"], np.random.default_rng(0), days=0)
