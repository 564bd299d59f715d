"""``harstream simulate``: write a simulated office recording and its ground truth."""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

from harstream.cli import help_of
from harstream.engine.values import COUNT, INTEGER, PATH, POSITIVE, arg, choice, names_of
from harstream.sim.recording import SENSORS
from harstream.sim.regimes import REGIMES


def register(sub: Any) -> None:
    """Add the subcommand."""
    p = sub.add_parser(
        "simulate",
        help=help_of("simulate"),
        description="Simulate an office floor (desks, kitchen, corridor, a street "
        "window) patrolled by a robot with a laser and an RGB-D "
        "camera; write the recording and OUT.truth.json.",
    )
    p.add_argument(
        "out",
        type=arg(PATH),
        metavar="OUT",
        help="a .bag file (bag) or a ROS2 bag folder (mcap, db3)",
    )
    p.add_argument(
        "--format",
        default="bag",
        type=arg(choice(("bag", "mcap", "db3", "positions"))),
        metavar="bag|mcap|db3|positions",
        help="a recording, or 'positions': an office's human positions as CSV (t,x,y,"
        "robot_x,robot_y,truth) plus OUT.regions.geojson, for harstream regions / eval",
    )
    p.add_argument("--duration", type=arg(POSITIVE), default=300.0, help="seconds (default 300)")
    p.add_argument("--seed", type=arg(INTEGER), default=0, help="simulator seed (0)")
    p.add_argument(
        "--days",
        type=arg(COUNT),
        metavar="N",
        help="with --format positions: N days of a random floor whose places follow weekly "
        "schedules, patrolled a few to many times a day (t,x,y,robot_x,robot_y in UTC "
        "seconds from Monday 2026-03-02); the schedules and who was there when in the truth",
    )
    p.add_argument(
        "--layout",
        type=arg(choice(("office", "random"))),
        metavar="office|random",
        help="the fixed office (default; random with --regime) or a random floor drawn from "
        "--seed: rooms, desks, a kitchen, its robot's motion, scanner, people and given "
        "detector (written to the truth's 'drawn')",
    )
    p.add_argument(
        "--regime",
        type=arg(choice(REGIMES)),
        metavar="NAME",
        help="a random floor with one axis pinned, the rest drawn; one of "
        f"{', '.join(REGIMES)} (default: default, everything drawn)",
    )
    p.add_argument(
        "--sensors",
        type=arg(names_of(SENSORS)),
        default="laser,camera",
        help="comma-separated, of laser, camera (RGB-D) and people (people_msgs positions "
        "as a leg tracker publishes them); default laser,camera",
    )
    p.add_argument(
        "--traffic",
        type=arg(choice(("light", "medium", "heavy"))),
        metavar="light|medium|heavy",
        help="corridor traffic of a random floor (default: drawn from --seed)",
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run the subcommand."""
    from harstream.errors import UsageError
    from harstream.sim.recording import simulate_recording

    layout = args.layout or ("random" if args.regime else "office")
    if args.regime and layout != "random":
        raise UsageError("--regime needs --layout random")
    if args.days is not None:
        return write_weeks(args)
    if args.format == "positions":
        if args.regime or layout != "office":
            raise UsageError("--format positions simulates the office only")
        return write_positions(args.out, args.duration, args.seed)
    start = time.perf_counter()
    sim = simulate_recording(
        args.out,
        args.format,
        args.duration,
        args.seed,
        layout,
        args.sensors,
        args.traffic,
        regime=args.regime,
    )
    total = sum(sim.counts.values())
    print(
        f"wrote {sim.path} ({args.format}, {args.duration:g} s simulated, {total:,} messages, "
        f"{time.perf_counter() - start:.1f} s)"
    )
    for topic, n in sorted(sim.counts.items()):
        print(f"  {topic:<40} {n:>7,}")
    print(f"truth: {sim.truth}")
    if layout == "random":
        import json

        truth = json.loads(sim.truth.read_text())
        places = truth["places"]
        must = [p["name"] for p in places if p.get("must_find")]
        given = [
            p["name"]
            for p in places
            if p.get("by_source", {}).get("positions", {}).get("must_find")
        ]
        print(f"regime: {truth['regime']}; {_drawn(truth['drawn'])}")
        print(
            f"places: {len(places) - 1} marked, must-find: {', '.join(must) or 'none'} "
            f"(laser), {', '.join(given) or 'none'} (given positions)"
        )
    return 0


def write_weeks(args: argparse.Namespace) -> int:
    """``simulate OUT --format positions --days N``."""
    from harstream.errors import UsageError
    from harstream.sim.weeks import simulate_weeks

    if args.format != "positions" or args.regime or args.layout == "office":
        raise UsageError("--days needs --format positions (a random floor, no --regime)")
    truth = simulate_weeks(args.out, args.days, args.seed)
    from collections import Counter

    count = Counter(p["kind"] for p in truth["places"])
    kinds = ", ".join(f"{n} {kind}" for kind, n in count.items())
    dep = truth["deployment"]
    print(
        f"wrote {args.out} ({args.days} days, {len(truth['patrols'])} patrols: "
        f"{dep['patrols_per_day']} a day at {dep['speed_m_s']:.2f} m/s)"
    )
    print(f"places: {kinds} (their schedules, and who was there when, in the truth)")
    print(f"truth: {args.out}.truth.json")
    return 0


def write_positions(out: Path, duration: float, seed: int) -> int:
    """Simulated positions (true people and false detections) and the marked regions."""

    from harstream.errors import SinkError
    from harstream.sim.positions import simulate_positions
    from harstream.sinks.files import json_text
    from harstream.sinks.geojson import regions_to_geojson
    from harstream.sinks.table import ns_to_seconds_text

    sim = simulate_positions(duration, seed)
    rows = ["t,x,y,robot_x,robot_y,truth"] + [
        f"{a},{x:.4f},{y:.4f},{rx:.4f},{ry:.4f},{int(tr)}"
        for a, (x, y), (rx, ry), tr in zip(
            ns_to_seconds_text(sim.obs.t_ns),
            sim.obs.xy.tolist(),
            sim.obs.robot_xy.tolist(),
            sim.truth.tolist(),
            strict=True,
        )
    ]
    regions = out.with_name(out.stem + ".regions.geojson")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text("\n".join(rows) + "\n")
        regions.write_text(json_text(regions_to_geojson(sim.regions)))
    except OSError as err:
        raise SinkError(f"cannot write {out}: {err.strerror or err}") from err
    print(f"wrote {out} ({len(sim.obs):,} positions, {duration:g} s simulated) and {regions}")
    return 0


def _drawn(d: dict[str, Any]) -> str:
    """One line of what the floor drew."""
    m, sc, c, g = d["motion"], d["scanner"], d["crowd"], d["given"]
    robot = (
        "fixed observer" if m["fixed"] else f"robot {m['speed']:.2f} m/s {m['mode']} {m['route']}"
    )
    return (
        f"{robot}; laser {sc['range_max']:g} m {sc['fov_deg']:g} deg {sc['beams']} beams "
        f"{100 * sc['noise']:.1f} cm (legs {100 * sc['leg_radius']:.0f} cm, seen to "
        f"{sc['leg_reach_m']:.1f} m); {c['traffic']} traffic, {100 * c['side_on']:.0f} % "
        f"seated side-on; given {g['range_m']:g} m {100 * g['noise']:.0f} cm"
    )
