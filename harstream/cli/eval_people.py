"""``harstream eval-people``: the laser people tracker against truth, scan by scan."""

from __future__ import annotations

import argparse
import math
import warnings
from typing import Any

from harstream.cli import help_of
from harstream.cli.common import add_online_option
from harstream.engine.values import (
    BEARINGS,
    COUNT,
    FILE,
    FRACTION,
    LEG_MODEL,
    PATH,
    POSITIVE,
    TOPIC,
    arg,
)
from harstream.errors import ParameterError
from harstream.evaluation.people import BENCHMARK_RADIUS, MIN_BEAMS, RADIUS, STATES, MotScore
from harstream.perception.leg_model import THRESHOLD
from harstream.sinks.files import json_text


def register(sub: Any) -> None:
    """Add the subcommand."""
    p = sub.add_parser(
        "eval-people",
        help=help_of("eval-people"),
        description="Run harstream's leg detector and people tracker on a recording's scans (in "
        "the world frame, as harstream run tracks them, when the recording has TF; else in the "
        "laser's; with a standing laser's tracks from their first sightings, as harstream legs "
        "reports them) and score the confirmed people against truth (a simulator truth file, "
        "harstream.people-truth/1 JSON in the laser frame, or leg_tracker Person messages on a "
        "topic of the recording, as leg_tracker_benchmarks' bags carry): MOTA, MOTP, id "
        "switches, per-scan recall and precision, recall by what people were doing.",
    )
    p.add_argument("recording", type=arg(PATH), metavar="RECORDING")
    p.add_argument(
        "--truth",
        type=arg(FILE),
        metavar="T.json",
        help="truth file (default: the recording's leg_tracker Person topic)",
    )
    p.add_argument(
        "--truth-topic",
        type=arg(TOPIC),
        metavar="TOPIC",
        help="topic of leg_tracker Person or PersonArray truth, in the laser frame (default: "
        "the only such topic)",
    )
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
        "--radius",
        type=arg(POSITIVE),
        help=f"match distance, metres ({RADIUS}; {BENCHMARK_RADIUS} for truth on a topic, as "
        "the benchmark's own scorer)",
    )
    p.add_argument(
        "--min-beams",
        type=arg(COUNT),
        default=MIN_BEAMS,
        help=f"returns on a person's better-seen leg for them to count as visible ({MIN_BEAMS}; "
        "truth on a topic has no returns: every annotated person is visible)",
    )
    p.add_argument(
        "--bearings",
        type=arg(BEARINGS),
        metavar="MIN,MAX",
        help="score only people (truth and tracks) at bearings MIN..MAX degrees in the laser "
        "frame (default: all); leg_tracker_benchmarks' general-tracking scorer uses "
        "--bearings=-80,12 (with '=': a value may start with '-')",
    )
    add_online_option(p)
    p.add_argument("--json", action="store_true", help="print the scores as JSON")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Detect, track, score."""
    from harstream.evaluation.people import clear_mot, hyps_from_legs, read_people_truth
    from harstream.perception.leg_model import leg_classifier
    from harstream.tracking.laser import people_per_scan

    if args.truth is not None and args.truth_topic is not None:
        raise ParameterError("give --truth or --truth-topic, not both")
    truth = read_people_truth(args.truth) if args.truth is not None else None
    scans, placed, truth_msgs, truth_topic = _read(args, truth is None)
    if truth is None:
        from harstream.evaluation.people import truth_from_people_messages

        truth, lost = truth_from_people_messages([s.t_ns for s in scans], truth_msgs)
        if lost:
            warnings.warn(
                f"{lost:,} of the truth's people are not within 50 ms of a scan: not scored",
                stacklevel=2,
            )
    radius = args.radius or (RADIUS if truth_topic is None else BENCHMARK_RADIUS)
    if placed is not None:  # as harstream run tracks them: in the world frame
        from harstream.evaluation.people import HypScan
        from harstream.perception.people import LaserPeople
        from harstream.tracking.laser import people_in_world

        found = LaserPeople(args.model, args.threshold).segments(scans)
        got = people_in_world(scans, placed, found, args.online)
        hyps = [HypScan(s.t_ns, xy, ids) for s, (xy, ids) in zip(scans, got, strict=True)]
    else:
        clf = leg_classifier(args.model)
        entries = people_per_scan(scans, clf.scores, args.threshold, online=args.online)
        hyps = hyps_from_legs(entries)
    if args.bearings is not None:
        from harstream.evaluation.people import within_bearings

        truth, hyps = (within_bearings(list(x), *args.bearings) for x in (truth, hyps))
    score = clear_mot(truth, hyps, radius, args.min_beams)
    if score.scans == 0:
        raise ParameterError(
            f"{args.truth}: none of its {len(truth):,} scans has a stamp of {args.recording}'s "
            f"{len(scans):,} scans"
        )
    if args.json:
        print(json_text(score.as_dict(), indent=None), end="")
        return 0
    for line in report(score, radius, args.min_beams, truth_topic, args.bearings):
        print(line)
    return 0


def _read(
    args: argparse.Namespace, want_truth: bool
) -> tuple[list[Any], list[Any] | None, list[Any], str | None]:
    """The scans of the one LaserScan topic, each one's transform to the world frame (None
    without TF: then people are tracked in the laser's frame), and, when wanted, the (bag
    time, message) pairs of the truth topic and its name."""
    from harstream.evaluation.people import is_person_type
    from harstream.sources.recording import Recording
    from harstream.sources.scans import scans_with_tf

    with Recording([args.recording]) as rec:
        topics = [args.topic] if args.topic else [t.topic for t in rec.topics if t.role == "scan"]
        if not topics:
            raise ParameterError(f"{args.recording}: no LaserScan topic")
        if len(topics) > 1:
            raise ParameterError(
                f"{args.recording}: {len(topics)} LaserScan topics; pick one with --topic"
            )
        truth_topic = None
        if want_truth:
            people = [t.topic for t in rec.topics if is_person_type(t.msgtype)]
            truth_topic = args.truth_topic or (people[0] if len(people) == 1 else None)
            if truth_topic is None:
                raise ParameterError(
                    f"{args.recording}: no truth: give --truth T.json"
                    + (f", or --truth-topic (of {', '.join(people)})" if people else "")
                    + ("" if people else " (the recording has no leg_tracker Person topic)")
                )
            if truth_topic not in {t.topic for t in rec.topics}:
                raise ParameterError(f"{args.recording}: no topic {truth_topic}")
        scans, placed, truth_msgs = scans_with_tf(rec, set(topics), truth_topic)
    return scans, placed, truth_msgs, truth_topic


def report(
    score: MotScore,
    radius: float,
    min_beams: int,
    truth_topic: str | None = None,
    bearings: tuple[float, float] | None = None,
) -> list[str]:
    """The scores as lines of text (with truth on a topic, also in the benchmark's terms)."""

    def pct(v: float) -> str:
        return "   n/a" if math.isnan(v) else f"{v:6.1%}"

    seen = (
        f"{score.visible:,} annotated people (on {truth_topic})"
        if truth_topic
        else f"{score.visible:,} visible people (>= {min_beams} returns on a leg)"
    )
    lines = [
        f"{score.scans:,} scans scored; {seen}, matched within {radius:g} m"
        + (f", bearings {bearings[0]:g}..{bearings[1]:g} deg" if bearings else "")
        + (f"; {score.unmatched_scans:,} truth scans had no scan" if score.unmatched_scans else ""),
        f"  recall     {pct(score.recall)}  ({score.matches:,} found, {score.misses:,} missed)",
        f"  precision  {pct(score.precision)}  ({score.false_alarms:,} false alarms)",
        f"  MOTA       {pct(score.mota)}  ({score.id_switches:,} id switches)",
        f"  MOTP       {score.motp:6.3f} m" if score.matches else "  MOTP          n/a",
    ]
    if truth_topic:  # leg_tracker_benchmarks' clear_mot.py: valid + id switches + misses = all
        n = max(score.visible, 1)
        lines.append(
            f"  as the benchmark counts: valid {score.matches - score.id_switches:,}, misses "
            f"{score.misses:,} ({score.misses / n:.1%}), false positives {score.false_alarms:,} "
            f"({score.false_alarms / n:.1%}), id switches {score.id_switches:,} "
            f"({score.id_switches / n:.1%}) of {score.visible:,} annotations"
        )
        return lines
    for name in [*STATES.values(), "unknown"]:
        if name in score.by_state:
            count = score.by_state[name][0]
            lines.append(f"  {name:<10} {pct(score.state_recall(name))}  of {count:,} visible")
    return lines
