"""A month of patrols (issue 29): memory while a presence model keeps each cell's observed and
dwell seconds per 15-minute bin for four weeks.

A simulated floor's 28 days of weekly patrols (``harstream simulate --format positions --days
28``, seed 29) are fed to one presence model a day at a time, as a watch would see them (the
robot's views, the detections, the region update at the end of each day). After each day:
the bins' bytes (what a series costs) and the model's whole state as a snapshot would write it
(:mod:`harstream.engine.checkpoint`). The goal: everything but the bins growing only where
something new is seen (a grid tile where dwell first happens: 32 kB for each of the dwell
grids), the bins by about the same bytes each patrolled day, the update time flat.

    python benchmarks/month.py [--days 28] [--tmp DIR]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

NS = 1_000_000_000
DAY_NS = 86_400 * NS


def feed_day(model, obs) -> None:
    """One day's positions into the model, as :func:`harstream.presence.batch.find_presence`
    feeds a file (robot views per stamp, detections per source)."""
    from harstream.preprocess.reject import KEPT, preprocess
    from harstream.presence.batch import _robot_views
    from harstream.presence.params import MAX_PERIOD_S

    status = preprocess(obs, max_range=model.params.range_limit)
    order = np.argsort(obs.t_ns, kind="stable")
    stamps, first = np.unique(obs.t_ns[order], return_index=True)
    gaps = np.minimum(np.diff(stamps, append=stamps[-1]) / NS, MAX_PERIOD_S)
    if len(stamps) > 1:
        gaps[-1] = float(np.median(gaps[:-1]))
    period = gaps[np.searchsorted(stamps, obs.t_ns)]
    valid = np.asarray(status == KEPT)
    robot = np.isfinite(obs.robot_xy).all(axis=1)
    _robot_views(model, obs, order, stamps, first, gaps, valid, robot, None)
    rows = order[valid[order]]
    model.detect("positions", rows, obs.t_ns[rows], obs.xy[rows], period[rows])


def bench_month(tmp: Path, days: int = 28) -> list[dict[str, float]]:
    from harstream.engine.checkpoint import dumps
    from harstream.presence.model import PresenceModel
    from harstream.presence.params import PresenceParams
    from harstream.sim.weeks import simulate_weeks
    from harstream.sources.positions import read_positions

    path = tmp / f"month-{days}d.csv"
    tmp.mkdir(parents=True, exist_ok=True)
    if not path.exists():
        simulate_weeks(path, days, 29)
    obs, _ = read_positions(path, "csv")
    model = PresenceModel(PresenceParams())
    day0 = int(obs.t_ns.min()) // DAY_NS
    rows = []
    print(f"A month of patrols: {path.name}, {len(obs):,} rows, fed a day at a time")
    print(f"{'day':>4} {'bins kB':>8} {'state kB':>9} {'rest kB':>8} {'update ms':>10} {'HARs':>5}")
    for d in range(days):
        lo, hi = (day0 + d) * DAY_NS, (day0 + d + 1) * DAY_NS
        idx = np.flatnonzero((obs.t_ns >= lo) & (obs.t_ns < hi))
        if len(idx):
            feed_day(model, obs.take(idx))
        clock = time.perf_counter()
        up = model.update(hi)
        ms = 1000 * (time.perf_counter() - clock)
        model.bins.observed.compact()
        model.bins.dwell.compact()
        bins_kb = model.bins.nbytes() / 1e3
        state_kb = len(dumps(model)) / 1e3
        rows.append({"day": d + 1, "bins_kb": bins_kb, "state_kb": state_kb, "update_ms": ms})
        print(
            f"{d + 1:>4} {bins_kb:>8.1f} {state_kb:>9.1f} {state_kb - bins_kb:>8.1f} "
            f"{ms:>10.1f} {len(up.hars):>5}"
        )
    w1, w4 = rows[min(6, days - 1)], rows[-1]
    rest = (w4["state_kb"] - w4["bins_kb"]) / (w1["state_kb"] - w1["bins_kb"])
    per_day = (w4["bins_kb"] - w1["bins_kb"]) / max(1, w4["day"] - w1["day"])
    ms1 = np.mean([r["update_ms"] for r in rows[:7]])
    ms4 = np.mean([r["update_ms"] for r in rows[-7:]])
    print(
        f"day {w4['day']} / day {w1['day']}: state less bins x{rest:.2f}, bins +{per_day:.1f} kB "
        f"a day, update time (last week / first) x{ms4 / ms1:.2f}"
    )
    return rows


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--days", type=int, default=28)
    parser.add_argument("--tmp", type=Path, default=Path("/tmp/harstream-bench-month"))
    args = parser.parse_args()
    sys.exit(0 if bench_month(args.tmp, args.days) else 1)
