"""The report's week pictures: per HAR, when it is used, by weekday and hour — the share of
watched bins in which someone dwelt (grey where nobody watched) beside FreMEn's forecast of the
week after the data — for runs whose series span a day or more (a watch's summary)."""

from __future__ import annotations

from html import escape
from typing import Any

import numpy as np
import numpy.typing as npt

from harstream.sinks.svg import week_heatmap
from harstream.temporal.clock import UTC, Clock
from harstream.temporal.forecast import MIN_OBSERVED_S, forecast_place
from harstream.temporal.series import BinSeries

NS = 1_000_000_000


def week_section(s: dict[str, Any], given: Clock | None) -> str:
    """Per HAR, the share of watched bins with someone dwelling by weekday and hour (grey:
    nobody watched then) beside FreMEn's forecast of the week after the data; for runs with
    series a day long or more."""
    clock = given or UTC
    series = s.get("series")
    if not isinstance(series, dict) or not series.get("hars"):
        return ""
    bin_ns = int(series["bin_s"]) * NS
    if max(len(h["dwell_s"]) for h in series["hars"]) * bin_ns < 86_400 * NS:
        return (
            "<h2>When each HAR is used</h2><p>The recording's time bins span less than a day: "
            "the week pictures need a day or more (e.g. a watch, or several recordings).</p>"
        )
    parts = [
        "<h2>When each HAR is used</h2><p>Left: the share of watched 15-minute bins in which "
        "someone dwelt, by weekday and hour (grey: nobody watched then). Right: FreMEn's "
        f"probability that someone dwells there, the week after the data. Hours in "
        f"{escape(clock.name)}.</p>"
    ]
    for h in series["hars"]:
        first = int(h["first_ns"]) // bin_ns
        place = BinSeries(bin_ns, first, np.array(h["dwell_s"]), np.array(h["observed_s"]))
        end = place.starts_ns[-1] + bin_ns
        f = forecast_place(place, end, end + 7 * 86_400 * NS, compare=False, clock=given)
        watched = np.nan_to_num(f.observed_s) >= MIN_OBSERVED_S
        seen = _by_week_cell(f.starts_ns[watched], np.nan_to_num(f.dwell_s[watched]) > 0, clock)
        ahead = f.starts_ns >= end
        expected = _by_week_cell(f.starts_ns[ahead], f.p[ahead], clock)
        parts.append(
            f"<figure><figcaption>HAR {h['id']}</figcaption>"
            f"{week_heatmap(seen, 'observed')} {week_heatmap(expected, 'forecast')}</figure>"
        )
    return "\n".join(parts)


def _by_week_cell(
    t_ns: npt.NDArray[np.int64], values: npt.ArrayLike, clock: Clock
) -> npt.NDArray[np.float64]:
    """(7, 24): the mean of ``values`` per local weekday and hour (NaN where none)."""
    cell = clock.weekday(t_ns) * 24 + clock.hour(t_ns)
    v = np.asarray(values, np.float64)
    n = np.bincount(cell, minlength=168)
    total = np.bincount(cell, v, minlength=168)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n > 0, total / np.maximum(n, 1), np.nan).reshape(7, 24)
