"""eval --forecast's summary: per place kind, and the scheduled places by what the worlds drew."""

from __future__ import annotations

import math

from harstream.evaluation.forecasts import (
    PlaceForecastScore,
    _week,
    format_forecasts,
    summarise_forecasts,
)
from harstream.temporal.forecast import METHODS


def _score(kind: str, fremen: float, week: str, patrols: str, found: bool = True):
    brier = {m: 0.2 for m in METHODS} | {"fremen": fremen}
    auc = {m: 0.5 for m in METHODS} | {"fremen": 0.9}
    regime = {"week": week, "patrols": patrols}
    return PlaceForecastScore(1, "p", kind, found, brier, auc, regime)


def test_rows_per_kind_then_per_regime_of_the_scheduled_places():
    scores = [
        _score("desk", 0.1, "desk Mon-Fri", "2-4 patrols"),
        _score("desk", 0.3, "desk part-time", "9-12 patrols"),
        _score("lunch", 0.1, "", "2-4 patrols"),
        _score("irregular", 0.1, "", "2-4 patrols"),
        _score("meeting", math.nan, "", "9-12 patrols", found=False),
    ]
    rows = {r["kind"]: r for r in summarise_forecasts(scores)}
    order = [r["kind"] for r in summarise_forecasts(scores)]
    assert order == [
        "desk", "lunch", "meeting", "irregular", "scheduled",
        "desk Mon-Fri", "desk part-time", "2-4 patrols", "9-12 patrols",
    ]  # fmt: skip
    assert rows["scheduled"]["places"] == 4 and rows["scheduled"]["found"] == 3
    assert rows["desk part-time"]["fremen_beats_baselines"] == 0.0
    assert rows["2-4 patrols"]["places"] == 2  # the sofa is not scheduled
    assert rows["9-12 patrols"]["found"] == 1
    table = format_forecasts(list(rows.values()))
    assert "desk part-time" in table and "9-12 patrols" in table


def test_a_desks_week_is_named_from_its_schedule():
    def desk(*days):
        return {"kind": "desk", "schedule": {"blocks": [{"days": list(days)}]}}

    assert _week(desk(0, 1, 2, 3, 4)) == "desk Mon-Fri"
    assert _week(desk(1, 2, 3, 4, 5)) == "desk Tue-Sat"
    assert _week(desk(0, 2, 4)) == "desk part-time"
    assert _week({"kind": "lunch", "schedule": {"blocks": []}}) == ""
