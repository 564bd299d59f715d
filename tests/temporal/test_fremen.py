"""FreMEn per place: beats the baselines on a weekly schedule seen through a patrol's bins."""

from __future__ import annotations

import numpy as np
import pytest

from harstream.errors import ParameterError
from harstream.temporal.clock import parse_timezone
from harstream.temporal.fremen import Fremen
from harstream.temporal.scores import auc, brier, week_before

NS = 1_000_000_000
BIN = 900 * NS
MONDAY = int(np.datetime64("2026-03-02T00:00:00", "ns").astype(np.int64))  # a Monday, UTC


def _desk(seed: int, weeks: int = 3, patrols: int = 6):
    """A desk used on weekdays 9:00-12:00 and 13:00-17:30 (someone there in 90 % of those
    bins, in 3 % of the others), watched for one bin per patrol at random hours 7:00-21:00 and
    two bins a night. Returns every bin's middle, its state and whether it was watched."""
    rng = np.random.default_rng(seed)
    n = weeks * 7 * 96
    mid = MONDAY + np.arange(n, dtype=np.int64) * BIN + BIN // 2
    hour = (mid - MONDAY) % (86_400 * NS) / (3600 * NS)
    weekday = ((mid - MONDAY) // (86_400 * NS)) % 7 < 5
    scheduled = weekday & (((hour >= 9) & (hour < 12)) | ((hour >= 13) & (hour < 17.5)))
    state = (rng.random(n) < np.where(scheduled, 0.9, 0.03)).astype(float)
    watched = np.zeros(n, bool)
    for day in range(weeks * 7):
        day_bins = day * 96 + np.arange(96)
        watched[rng.choice(day_bins[28:84], patrols, replace=False)] = True  # 7:00-21:00
        watched[rng.choice(np.r_[day_bins[:28], day_bins[84:]], 2, replace=False)] = True
    return mid, state, watched


def _scores(seed: int, patrols: int):
    mid, state, watched = _desk(seed, patrols=patrols)
    train = mid < MONDAY + 14 * 86_400 * NS
    model = Fremen().fit(mid[train], state[train], watched[train].astype(float))
    test = ~train & watched
    p = model.predict(mid[test])
    mean = float(state[train & watched].mean())
    week = week_before(mid[test], mid[train & watched], state[train & watched], mean)
    return (
        brier(p, state[test]),
        brier(np.full(test.sum(), mean), state[test]),
        brier(week, state[test]),
        auc(p, state[test]),
    )


@pytest.mark.parametrize("patrols", [6, 24])
def test_a_weekly_schedule_is_forecast_better_than_both_baselines(patrols):
    """Two weeks fitted, the third forecast, on the bins a patrol looked at 6 or 24 times a
    day (and twice a night)."""
    areas = []
    for seed in range(5):
        fremen, mean, week, area = _scores(seed, patrols=patrols)
        assert fremen < mean and fremen < week, (seed, fremen, mean, week)
        areas.append(area)
    assert np.mean(areas) >= (0.87 if patrols == 6 else 0.92), areas


def test_only_watched_bins_count():
    """A place watched only by day: its nights are missing, not empty. Counting them as empty
    halves the mean; FreMEn's mean is the watched bins' share."""
    mid, state, watched = _desk(1, weeks=2)
    day = (mid % (86_400 * NS)) / (3600 * NS)
    watched &= (day >= 7) & (day < 21)
    model = Fremen(order=0).fit(mid, state, watched.astype(float))
    assert model.mean_ == pytest.approx(state[watched].mean())
    assert model.mean_ > 1.5 * state[watched].sum() / len(state)
    q = model.predict(MONDAY + np.array([3, 11]) * 3600 * NS)  # order 0: the day levels alone
    assert q[0] == pytest.approx(q[1]) and model.components_ == []
    empty = Fremen().fit(mid, state, np.zeros(len(mid)))
    assert empty.mean_ == 0.0 and np.all(empty.predict(mid[:3]) == 0.0)


def test_the_working_days_are_the_schedules_and_saturday_is_empty():
    """Weekdays 9-17:30: Monday to Friday are the working days, the day's period is the
    strongest component, Saturday morning is forecast empty and Monday morning busy."""
    mid, state, watched = _desk(2, patrols=24)
    model = Fremen().fit(mid, state, watched.astype(float))
    hour = 3600 * NS
    monday_10, monday_3, saturday_10 = MONDAY + 10 * hour, MONDAY + 3 * hour, MONDAY + 130 * hour
    p = model.predict(np.array([monday_10, monday_3, saturday_10]))
    assert p[0] > 0.6 and p[1] < 0.2 and p[2] < 0.2, p
    assert model.working_days_ == (0, 1, 2, 3, 4)
    assert model.components_[0] == ("working", 86_400)


@pytest.mark.parametrize("offset_h", [-8.0, 5.5, 9.0])
def test_an_office_in_another_time_zone_needs_no_time_zone(offset_h):
    """The same desk kept in local hours of UTC-8, UTC+5:30 or UTC+9: without a clock the days
    start at its quiet time and the working days are still Monday-Friday (local); Saturday's
    local morning is empty."""
    mid, state, watched = _desk(2, patrols=24)
    utc = mid - round(offset_h * 3600) * NS
    model = Fremen().fit(utc, state, watched.astype(float))
    assert model.working_days_ == (0, 1, 2, 3, 4), model.clock_
    off = (model.clock_.offset_s - offset_h * 3600 + 12 * 3600) % 86_400 - 12 * 3600
    assert abs(off) <= 6 * 3600, model.clock_  # its midnight within 6 h of the local one
    saturday_10, monday_10 = MONDAY + 130 * 3600 * NS, MONDAY + 10 * 3600 * NS
    q = model.predict(np.array([saturday_10, monday_10]) - round(offset_h * 3600) * NS)
    assert q[0] < 0.2 < 0.6 < q[1], q
    told = Fremen(clock=parse_timezone(f"{offset_h:+g}" if offset_h % 1 == 0 else "+05:30"))
    assert told.fit(utc, state, watched.astype(float)).working_days_ == (0, 1, 2, 3, 4)


def test_a_part_time_desk_has_its_days_off():
    """Used Monday, Tuesday and Thursday only: Wednesday and Friday are forecast empty."""
    mid, state, watched = _desk(3, patrols=24)
    day = ((mid - MONDAY) // (86_400 * NS)) % 7
    state = np.where(np.isin(day, [2, 4]), 0.0, state)
    model = Fremen().fit(mid, state, watched.astype(float))
    assert model.working_days_ == (0, 1, 3)
    wednesday_10, thursday_10 = (MONDAY + (d * 24 + 10) * 3600 * NS for d in (2, 3))
    q = model.predict(np.array([wednesday_10, thursday_10]))
    assert q[0] < 0.2 < 0.6 < q[1], q


def test_parameters_are_checked():
    for bad in (
        {"order": -1},
        {"order": 1.5},
        {"harmonics": 0},
        {"harmonics": 2.5},
        {"ridge": 0.0},
    ):
        with pytest.raises(ParameterError):
            Fremen(**bad)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="one length"):
        Fremen().fit(np.zeros(3, np.int64), np.zeros(2), np.ones(3))


def test_scores():
    assert brier(np.array([0.5, 0.5]), np.array([1.0, 0.0])) == 0.25
    assert auc(np.array([0.2, 0.2, 0.9]), np.array([0, 1, 1])) == 0.75  # a tie counts half
    assert np.isnan(auc(np.array([0.2]), np.array([1])))
    from scipy.stats import mannwhitneyu

    rng = np.random.default_rng(0)
    for _ in range(50):  # ties and all: the Mann-Whitney U over the counts of each kind
        p, y = rng.integers(0, 4, 40) / 4, rng.random(40) < 0.4
        u = mannwhitneyu(p[y], p[~y]).statistic
        assert auc(p, y) == pytest.approx(u / (y.sum() * (~y).sum()))
    past = np.array([5, 9]) * BIN
    t = past + 7 * 96 * BIN
    got = week_before(np.r_[t, t[-1] + BIN], past, np.array([1.0, 0.0]), 0.3)
    assert got.tolist() == [1.0, 0.0, 0.3]
