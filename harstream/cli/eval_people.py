"""``harstream eval-people``: the laser people tracker against truth, scan by scan."""

from __future__ import annotations

import argparse
import math
from typing import Any

from harstream.cli import help_of
from harstream.engine.values import COUNT, FILE, FRACTION, LEG_MODEL, PATH, POSITIVE, TOPIC, arg
from harstream.errors import ParameterError
from harstream.evaluation.people import MIN_BEAMS, RADIUS, STATES, MotScore
from harstream.perception.leg_model import THRESHOLD
from harstream.sinks.files import json_text


def register(sub: Any) -> None:
    """Add the subcommand."""
    p = sub.add_parser(
        "eval-people",
        help=help_of("eval-people"),
        description="Run harstream legs's detector and tracker on a recording's scans and "
        "score the confirmed people against truth (a simulator truth file, or "
        "harstream.people-truth/1 JSON in the laser frame): MOTA, MOTP, id switches, per-scan "
        "recall and precision, recall by what people were doing.",
    )
    p.add_argument("recording", type=arg(PATH), metavar="RECORDING")
    p.add_argument("--truth", type=arg(FILE), required=True, metavar="T.json")
    p.add_argument("--topic", type=arg(TOPIC), help="LaserScan topic (default: the only one)")
    p.add_argument(
        "--model",
        type=arg(LEG_MODEL),
        metavar="auto|real|real+sim|M.onnx",
        help="leg model, as for harstream legs (default auto)",
    )
    p.add_argument(
        "--threshold", type=arg(FRACTION), default=THRESHOLD, help=f"leg probability ({THRESHOLD})"
    )
    p.add_argument(
        "--radius", type=arg(POSITIVE), default=RADIUS, help=f"match distance, metres ({RADIUS})"
    )
    p.add_argument(
        "--min-beams",
        type=arg(COUNT),
        default=MIN_BEAMS,
        help=f"returns on a person's better-seen leg for them to count as visible ({MIN_BEAMS})",
    )
    p.add_argument("--json", action="store_true", help="print the scores as JSON")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Detect, track, score."""
    from harstream.evaluation.people import clear_mot, hyps_from_legs, read_people_truth
    from harstream.perception.leg_model import leg_classifier
    from harstream.sources import convert
    from harstream.sources.recording import Recording
    from harstream.tracking.laser import people_per_scan

    truth = read_people_truth(args.truth)
    clf = leg_classifier(args.model)
    with Recording([args.recording]) as rec:
        topics = [args.topic] if args.topic else [t.topic for t in rec.topics if t.role == "scan"]
        if not topics:
            raise ParameterError(f"{args.recording}: no LaserScan topic")
        if len(topics) > 1:
            raise ParameterError(
                f"{args.recording}: {len(topics)} LaserScan topics; pick one with --topic"
            )
        scans = [convert.laser_scan(m.msg) for m in rec.messages(set(topics))]
    hyps = hyps_from_legs(people_per_scan(scans, clf.scores, args.threshold))
    score = clear_mot(truth, hyps, args.radius, args.min_beams)
    if score.scans == 0:
        raise ParameterError(
            f"{args.truth}: none of its {len(truth):,} scans has a stamp of {args.recording}'s "
            f"{len(scans):,} scans"
        )
    if args.json:
        print(json_text(score.as_dict(), indent=None), end="")
        return 0
    for line in report(score, args.radius, args.min_beams):
        print(line)
    return 0


def report(score: MotScore, radius: float, min_beams: int) -> list[str]:
    """The scores as lines of text."""

    def pct(v: float) -> str:
        return "   n/a" if math.isnan(v) else f"{v:6.1%}"

    lines = [
        f"{score.scans:,} scans scored; {score.visible:,} visible people (>= {min_beams} "
        f"returns on a leg), matched within {radius:g} m"
        + (f"; {score.unmatched_scans:,} truth scans had no scan" if score.unmatched_scans else ""),
        f"  recall     {pct(score.recall)}  ({score.matches:,} found, {score.misses:,} missed)",
        f"  precision  {pct(score.precision)}  ({score.false_alarms:,} false alarms)",
        f"  MOTA       {pct(score.mota)}  ({score.id_switches:,} id switches)",
        f"  MOTP       {score.motp:6.3f} m" if score.matches else "  MOTP          n/a",
    ]
    for name in [*STATES.values(), "unknown"]:
        if name in score.by_state:
            seen = score.by_state[name][0]
            lines.append(f"  {name:<10} {pct(score.state_recall(name))}  of {seen:,} visible")
    return lines
