"""``harstream forecast``: when each HAR is used, fitted and forecast per time bin."""

from __future__ import annotations

import argparse
import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from harstream.cli import help_of
from harstream.cli.common import PRESENCE_KEYS, add_config_option, add_run_options, config_of
from harstream.engine.values import DURATION, PATH, TIMEZONE, UTC_TIME, arg, choice
from harstream.errors import ParameterError, UsageError
from harstream.geometry.polygon import centroid
from harstream.sources.positions import FORMATS

NS = 1_000_000_000
RECORDING_SUFFIXES = (".bag", ".mcap", ".db3")


def register(sub: Any) -> None:
    """Add the subcommand."""
    p = sub.add_parser(
        "forecast",
        help=help_of("forecast"),
        description="Find the HARs on what is before --train-until, fit when each one is used "
        "(FreMEn: a day's harmonics for working days and for the others, a level per day of the "
        "week, from the bins that were watched only; day profiles of weekdays and weekends "
        "beside it), forecast every bin up to the "
        "horizon, and score the watched bins after --train-until against the mean and the same "
        "bin a week before.",
    )
    p.add_argument(
        "inputs",
        nargs="+",
        type=arg(PATH),
        metavar="INPUT",
        help="recordings (.bag, .mcap, .db3, a ROS 2 folder) or position files "
        "(t,x,y[,robot_x,robot_y][,id] in UTC seconds), read one after another; or a watch's "
        "state folder (its HARs as the watch found them, their series fitted up to "
        "--train-until)",
    )
    p.add_argument(
        "--format",
        default="auto",
        type=arg(choice(("auto", *FORMATS))),
        metavar="|".join(("auto", *FORMATS)),
        help="position files' format (default: detect from the content)",
    )
    p.add_argument(
        "--train-until",
        type=arg(UTC_TIME),
        metavar="TIME",
        help="ISO 8601 UTC, e.g. 2026-03-16T00:00:00Z: fit on what is before (default: all)",
    )
    p.add_argument(
        "--horizon",
        type=arg(DURATION),
        default=7 * 86_400.0,
        metavar="DURATION",
        help="forecast this far past --train-until (or the data's end; default 7d)",
    )
    p.add_argument(
        "--bin",
        type=arg(DURATION),
        default=900.0,
        metavar="DURATION",
        help="bin length, a multiple of 15m (default 15m)",
    )
    p.add_argument(
        "--timezone",
        type=arg(TIMEZONE),
        metavar="ZONE",
        help="the office's local time, whose midnights start the models' days and whose "
        "weekdays they learn: a zone name (Europe/Berlin) or an offset (UTC+9, -05:00); "
        "default: each HAR's quietest time starts its days",
    )
    p.add_argument("--out", type=arg(PATH), metavar="F.json", help="write every bin as JSON")
    add_run_options(p, PRESENCE_KEYS)
    add_config_option(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run the subcommand."""
    from harstream.temporal.forecast import METHODS, forecast_place

    cfg = config_of(args)
    if cfg.method != "presence":  # (a config file's method = "thesis")
        raise UsageError("forecast needs the presence method (its coverage and dwell bins)")
    bin_ns = round(args.bin * NS)
    if bin_ns % (900 * NS):
        raise UsageError(f"--bin must be a multiple of 15m, got {args.bin:g} s")
    places, end_ns = _places(args, cfg)
    until = args.train_until if args.train_until is not None else end_ns + 1
    horizon_end = until + round(args.horizon * NS)
    out: dict[str, Any] = {"bin_s": bin_ns // NS, "train_until_ns": until, "hars": []}
    if args.timezone is not None:
        out["timezone"] = args.timezone.name
    rows = []
    for har_id, outline, series in places:
        f = forecast_place(series.rebin(bin_ns), until, horizon_end, clock=args.timezone)
        out["hars"].append(
            {
                "id": har_id,
                "outline": np.round(outline, 3).tolist(),
                "bins": [
                    [int(t), _num(p), _num(r), _num(o), _num(d)]
                    for t, p, r, o, d in zip(
                        f.starts_ns.tolist(),
                        f.p.tolist(),
                        f.rate.tolist(),
                        f.observed_s.tolist(),
                        f.dwell_s.tolist(),
                        strict=True,
                    )
                ],
            }
        )
        rows.append((har_id, centroid(np.asarray(outline, np.float64)), f))
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(out, separators=(",", ":")) + "\n")
    print(_table(rows, METHODS, until, bin_ns))
    if args.out:
        print(f"wrote {args.out}")
    return 0


def _num(v: float) -> float | None:
    return None if not np.isfinite(v) else round(float(v), 6)


def _table(rows: list[Any], methods: tuple[str, ...], until: int, bin_ns: int) -> str:
    stamp = np.datetime_as_string(np.datetime64(until, "ns"), unit="s")
    lines = [
        f"{len(rows)} HAR(s); fitted on watched {bin_ns // NS // 60}-minute bins before "
        f"{stamp}Z, scored on those after (Brier, lower is better / AUC)"
    ]
    head = f"{'HAR':>4} {'x':>6} {'y':>6} {'fit':>5} {'test':>5}  "
    lines.append(head + "  ".join(f"{m:>13}" for m in methods))
    for har_id, (x, y), f in rows:
        cells = "  ".join(_score(*f.scores[m]) for m in methods)
        lines.append(f"{har_id:>4} {x:>6.1f} {y:>6.1f} {f.n_train:>5} {f.n_test:>5}  {cells}")
    if not rows:
        lines.append("  (no HAR before --train-until: nothing to forecast)")
    return "\n".join(lines)


def _score(brier: float, auc: float) -> str:
    b = "-" if not np.isfinite(brier) else f"{brier:.3f}"
    a = "-" if not np.isfinite(auc) else f"{auc:.2f}"
    return f"{b:>6} / {a:>4}"


def _is_recording(path: Path) -> bool:
    return path.is_dir() or path.suffix.lower() in RECORDING_SUFFIXES


def _is_state(path: Path) -> bool:
    return path.is_dir() and (path / "state.json").exists() and (path / "summary.json").exists()


def _places(args: argparse.Namespace, cfg: Any) -> tuple[list[tuple[int, Any, Any]], int]:
    """(HAR id, outline, 15-minute series) per HAR of what is before --train-until (a watch's
    state folder: the watch's HARs), and the data's end."""
    states = [p for p in args.inputs if _is_state(p)]
    if states:
        if len(args.inputs) > 1:
            raise UsageError("a watch's state folder is forecast alone")
        return _from_state(states[0])
    kinds = {_is_recording(p) for p in args.inputs}
    if len(kinds) > 1:
        raise UsageError("give recordings or position files, not both")
    if kinds == {True}:
        hars, bins, end = _from_recordings(args.inputs, cfg, args.train_until)
    else:
        hars, bins, end = _from_positions(args, cfg)
    return [(h.id, h.polygon, bins.series(h.polygon)) for h in hars], end


def _from_state(folder: Path) -> tuple[list[tuple[int, Any, Any]], int]:
    """A watch's HARs and their series, as its last summary holds them."""
    from harstream.errors import read_json
    from harstream.sinks.geojson import read_regions
    from harstream.temporal.series import BinSeries

    doc = read_json(folder / "summary.json", "watch summary")
    series = doc.get("series") if isinstance(doc, dict) else None
    if not isinstance(series, dict):
        raise ParameterError(
            f"{folder}/summary.json holds no series (the thesis method, or a watch of an older "
            "harstream: watch again with this one)"
        )
    outlines = dict(read_regions(folder / "hars.geojson"))
    bin_ns = int(series["bin_s"]) * NS
    places = []
    for h in series["hars"]:
        if str(h["id"]) not in outlines:
            continue
        s = BinSeries(
            bin_ns, int(h["first_ns"]) // bin_ns, np.array(h["dwell_s"]), np.array(h["observed_s"])
        )
        places.append((int(h["id"]), outlines[str(h["id"])], s))
    return places, int(doc.get("end_ns", 0))


def _from_positions(args: argparse.Namespace, cfg: Any) -> tuple[list[Any], Any, int]:
    from harstream.cli.common import load_inputs
    from harstream.presence.batch import hars_before

    args.positions = args.inputs  # (load_inputs reads the position files' option)
    obs, track, occupancy = load_inputs(args)
    if len(obs) == 0:
        raise ParameterError("the position files hold no position")
    if args.train_until is not None and not (obs.t_ns < args.train_until).any():
        raise ParameterError("no position before --train-until")  # (before any work)
    hars, bins = hars_before(obs, cfg.presence, args.train_until, occupancy, track)
    return hars, bins, int(obs.t_ns.max())


def _from_recordings(paths: list[Path], cfg: Any, until: int | None) -> tuple[list[Any], Any, int]:
    from dataclasses import replace

    from harstream.engine.stream import Engine
    from harstream.sources.recording import Recording

    cfg = replace(cfg, heatmap=False)  # nothing is drawn
    everything = Engine(cfg).run(paths)
    if until is None:
        return everything.regions.hars, everything.regions.bins, everything.end_ns
    with Recording(paths) as rec:
        if rec.start_ns is not None and rec.start_ns >= until:
            raise ParameterError("no message before --train-until")
        fitted = Engine(cfg).run_source(_Until(rec, until))
    return fitted.regions.hars, everything.regions.bins, everything.end_ns


class _Until:
    """A message source cut at a bag time (the messages before it)."""

    def __init__(self, source: Any, t_ns: int) -> None:
        self.source, self.t_ns = source, t_ns

    @property
    def topics(self) -> Any:
        return self.source.topics

    @property
    def start_ns(self) -> int | None:
        return self.source.start_ns

    @property
    def end_ns(self) -> int:
        return min(self.source.end_ns, self.t_ns)

    def messages(self, topics: Any = None) -> Iterator[Any]:
        for m in self.source.messages(topics):
            if m.t_ns >= self.t_ns:
                return
            yield m
