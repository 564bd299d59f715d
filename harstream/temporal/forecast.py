"""One place's forecast: its models fitted on the bins before a time, every bin forecast, and
the bins after that time scored against two baselines.

A bin's **state** is whether someone dwelt in the place while it was watched (dwell seconds
> 0 in a bin watched at least ``min_observed_s``); a bin watched less is missing, neither
fitted nor scored. FreMEn (:mod:`harstream.temporal.fremen`) gives the forecast's probability;
the day profiles (:mod:`harstream.temporal.profile`) are scored beside it. The **expected rate**
(person-seconds of dwell per observed second) is that probability times the place's mean rate
in the occupied bins it was fitted on. The baselines, as in the FreMEn papers: the **mean**
(every bin gets the share of occupied fitted bins) and the **week before** (a bin gets the state
of the same bin seven days earlier when that one was watched before ``train_until``, else the
mean).

>>> import numpy as np
>>> from harstream.temporal.series import BinSeries, NS
>>> s = BinSeries(900 * NS)
>>> t = np.arange(21 * 96) * 900 * NS  # three weeks of 15-minute bins, all watched
>>> hour = (t // (3600 * NS)) % 24
>>> s.add(t, dwell_s=np.where((hour >= 9) & (hour < 17), 300.0, 0.0), observed_s=600.0)
>>> f = forecast_place(s, train_until_ns=14 * 86_400 * NS, end_ns=21 * 86_400 * NS)
>>> f.n_test, f.scores["fremen"][0] < f.scores["mean"][0], round(f.scores["fremen"][1], 2)
(672, True, 1.0)
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from harstream.observation import FloatArray, IntArray
from harstream.temporal.clock import Clock
from harstream.temporal.fremen import Fremen, quiet_offset_s
from harstream.temporal.profile import DayProfile
from harstream.temporal.scores import auc, brier, week_before
from harstream.temporal.series import BinSeries

MIN_OBSERVED_S = 10.0  # a bin watched less says nothing of whether someone was there
METHODS = ("fremen", "profile", "mean", "week")  # the models, then the baselines


@dataclass
class PlaceForecast:
    """Every bin from the series' first to ``end_ns``: its start (UTC ns), FreMEn's probability
    that someone dwells there, the expected rate, and what was seen (NaN: no data, or a bin
    nobody watched); ``scores``: (Brier, AUC) per method of METHODS on the ``n_test`` watched
    bins after ``train_until_ns`` (NaN with none)."""

    starts_ns: IntArray
    p: FloatArray
    rate: FloatArray
    others: dict[str, FloatArray]  # every bin's forecast by the other METHODS
    observed_s: FloatArray
    dwell_s: FloatArray
    scores: dict[str, tuple[float, float]]
    n_train: int
    n_test: int
    bin_ns: int = 900 * 1_000_000_000

    def first_bins(self, n: int) -> PlaceForecast:
        """The forecast of the first ``n`` bins only (scores as they were)."""
        return replace(
            self,
            starts_ns=self.starts_ns[:n],
            p=self.p[:n],
            rate=self.rate[:n],
            others={k: v[:n] for k, v in self.others.items()},
            observed_s=self.observed_s[:n],
            dwell_s=self.dwell_s[:n],
        )


def forecast_place(
    series: BinSeries,
    train_until_ns: int,
    end_ns: int,
    min_observed_s: float = MIN_OBSERVED_S,
    compare: bool = True,
    clock: Clock | None = None,
) -> PlaceForecast:
    """Fit on the series' watched bins that end by ``train_until_ns``; forecast every bin up to
    ``end_ns`` (see the module docstring); ``compare``: the other methods and every score too
    (else FreMEn alone, ``others`` and ``scores`` empty: a picture's); ``clock``: the local time
    the models' days follow (None: each place's quietest time starts its days)."""
    bin_ns = series.bin_ns
    first = series.first if len(series.dwell_s) else train_until_ns // bin_ns
    last = max(first + len(series.dwell_s), -(-end_ns // bin_ns))  # bins first .. last - 1
    starts = np.arange(first, last, dtype=np.int64) * bin_ns
    mid = starts + bin_ns // 2
    observed = np.full(len(starts), np.nan)
    dwell = np.full(len(starts), np.nan)
    n = len(series.dwell_s)
    observed[:n], dwell[:n] = series.observed_s, series.dwell_s
    seen = np.nan_to_num(observed) >= min_observed_s
    state = (np.nan_to_num(dwell) > 0).astype(np.float64)
    share = np.minimum(np.nan_to_num(observed) / (bin_ns / 1e9), 1.0)
    train = seen & (starts + bin_ns <= train_until_ns)
    test = seen & (starts >= train_until_ns)
    weight = np.where(train, share, 0.0)

    if clock is None and weight.any():  # one day cut for both models, inferred once
        w = weight[weight > 0]
        clock = Clock("inferred", quiet_offset_s(mid[weight > 0], state[weight > 0], w / w.mean()))
    fremen = Fremen(clock=clock).fit(mid, state, weight)
    p = fremen.predict(mid)
    mean = float(np.average(state[train], weights=share[train])) if train.any() else 0.0
    rates = dwell[train & (state > 0)] / observed[train & (state > 0)]
    rate = p * (float(rates.mean()) if len(rates) else 0.0)

    if not compare:
        observed[~(np.nan_to_num(observed) > 0)] = np.nan
        dwell[np.isnan(observed)] = np.nan
        return PlaceForecast(
            starts, p, rate, {}, observed, dwell, {}, int(train.sum()), int(test.sum()), bin_ns
        )
    others = {
        "profile": DayProfile(clock=clock).fit(mid, state, weight).predict(mid),
        "mean": np.full(len(mid), mean),
        "week": week_before(mid, mid[train], state[train], mean),
    }
    y = state[test]
    forecasts = {"fremen": p, **others}
    scores = {name: (brier(q[test], y), auc(q[test], y)) for name, q in forecasts.items()}
    observed[~(np.nan_to_num(observed) > 0)] = np.nan
    dwell[np.isnan(observed)] = np.nan
    return PlaceForecast(
        starts, p, rate, others, observed, dwell, scores, int(train.sum()), int(test.sum()), bin_ns
    )
