"""``harstream train-legs`` and ``harstream legs``: the laser leg detector."""

from __future__ import annotations

import argparse
from typing import Any

from harstream.cli import help_of
from harstream.cli.common import add_online_option
from harstream.cli.train_legs import run_train
from harstream.engine.values import (
    COUNT,
    FRACTION,
    INTEGER,
    LEG_MODEL,
    NATURAL,
    NON_NEGATIVE,
    PATH,
    TOPIC,
    arg,
    choice,
)
from harstream.errors import ParameterError
from harstream.perception.leg_model import THRESHOLD
from harstream.perception.legs import DEFAULT_FEATURES, FEATURE_SETS
from harstream.sinks.files import json_text


def register(sub: Any) -> None:
    """Add both subcommands."""
    t = sub.add_parser(
        "train-legs",
        help=help_of("train-legs"),
        description="Train AdaBoost on the 7 segment features from leg_tracker-"
        "format bags (LaserScan + PoseArray of leg-cluster centres) "
        "and bags where every segment is negative; export ONNX.",
    )
    t.add_argument("--positive", nargs="+", type=arg(PATH), default=[], metavar="BAG")
    t.add_argument("--negative", nargs="*", type=arg(PATH), default=[], metavar="BAG")
    t.add_argument(
        "--raw",
        nargs="*",
        type=arg(PATH),
        default=[],
        metavar="BAG",
        help="unlabelled recordings of people walking in a box (leg_tracker's raw positive "
        "bags): every segment outside the box is a negative",
    )
    t.add_argument("--out", type=arg(PATH), required=True, metavar="legs.onnx")
    t.add_argument(
        "--test-fraction",
        type=arg(FRACTION),
        default=0.3,
        help="last part of each bag held out for the in-bag score (default 0.3)",
    )
    t.add_argument(
        "--estimators", type=arg(COUNT), default=200, help="boosting rounds or trees (200)"
    )
    t.add_argument(
        "--classifier",
        type=arg(choice(("adaboost", "gbdt", "forest"))),
        metavar="adaboost|gbdt|forest",
        default="adaboost",
        help="AdaBoost over small trees (the thesis's), gradient boosting (histogram trees: "
        "~40x faster to train) or a random forest",
    )
    t.add_argument(
        "--depth",
        type=arg(COUNT),
        default=3,
        help="AdaBoost tree depth; gbdt trees get 2^depth - 1 leaves (default 3)",
    )
    t.add_argument(
        "--features",
        type=arg(choice(sorted(FEATURE_SETS))),
        metavar="|".join(sorted(FEATURE_SETS)),
        default=DEFAULT_FEATURES,
        help=f"feature set (default {DEFAULT_FEATURES}; see harstream/perception/legs.py)",
    )
    t.add_argument(
        "--augment",
        type=arg(NATURAL),
        default=0,
        metavar="N",
        help="train on N perturbed copies of every scan too (range noise, half the beams, "
        "drop-outs)",
    )
    t.add_argument(
        "--threshold", type=arg(FRACTION), default=THRESHOLD, help=f"leg probability ({THRESHOLD})"
    )
    t.add_argument(
        "--simulated",
        type=arg(NON_NEGATIVE),
        default=0.0,
        metavar="SECONDS",
        help="also train on this many seconds of simulated office scans (legs 4.5-9 cm)",
    )
    t.add_argument(
        "--sim-weight",
        type=arg(FRACTION),
        default=0.3,
        help="weight of a simulated segment against a real one (default 0.3)",
    )
    t.add_argument(
        "--floors",
        type=arg(NATURAL),
        default=0,
        metavar="N",
        help="also train on N random simulated floors (each its own scanner, noise, leg radius "
        "and postures; 600 s, a scan every 3 s; seeds 9000 + --seed on; weighted as --sim-weight)",
    )
    t.add_argument("--seed", type=arg(INTEGER), default=0, help="simulator seed (0)")
    t.set_defaults(run=run_train)
    p = sub.add_parser(
        "legs",
        help=help_of("legs"),
        description="Detect legs in every LaserScan of a recording, pair them into "
        "people and track them (a constant-velocity Kalman filter per person); positions in "
        "the laser frame. When TF places a laser's scans, its people are tracked in the world "
        "frame, as harstream run tracks them (furniture stays put while the robot moves; two "
        "segments side by side scored 0.07 under the threshold are legs too): a "
        "person is where the scan saw them, in the scans whose legs a confirmed track took; "
        "else in the laser's own frame: the confirmed tracks at that scan that were seen in "
        "it or in the 3 before. Where a laser stands still (told from its scans), a track "
        "confirmed there also lists where it was seen before it was confirmed, as harstream "
        "run does (--online: not). JSON: one entry per scan, legs = [[x, y, p]], people = "
        "[[x, y, confidence, track id]].",
    )
    p.add_argument("recording", type=arg(PATH), metavar="RECORDING")
    p.add_argument("--topic", type=arg(TOPIC), help="LaserScan topic (default: every scan topic)")
    p.add_argument(
        "--model",
        type=arg(LEG_MODEL),
        metavar="auto|real|real+sim|M.onnx",
        help="ONNX leg model from train-legs, or a shipped one: real+sim (the default, also "
        "'auto'), real (real scans only) (LEGS_MODEL.md)",
    )
    p.add_argument(
        "--threshold", type=arg(FRACTION), default=THRESHOLD, help=f"leg probability ({THRESHOLD})"
    )
    p.add_argument(
        "--lone-legs",
        action="store_true",
        help="also list unpaired legs no track took, as people with track 0",
    )
    p.add_argument(
        "--laser-frame",
        action="store_true",
        help="track people in each laser's own frame even when TF places the scans",
    )
    add_online_option(p)
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(run=run_legs)


def run_legs(args: argparse.Namespace) -> int:
    """Detect legs and people per scan."""
    from harstream.perception.people import LaserPeople
    from harstream.sources.recording import Recording
    from harstream.sources.scans import scans_with_tf
    from harstream.tracking.laser import legs_entries

    people = LaserPeople(args.model, args.threshold)  # one model, whichever frame tracks
    with Recording([args.recording]) as rec:
        topics = [args.topic] if args.topic else [t.topic for t in rec.topics if t.role == "scan"]
        if not topics:
            raise ParameterError(f"{args.recording}: no LaserScan topic")
        scans, placed, _ = scans_with_tf(rec, set(topics))
    if args.laser_frame:
        placed = None
    out = legs_entries(
        scans,
        placed,
        people.scores,
        args.threshold,
        people.segments,
        args.lone_legs,
        args.online,
    )
    if args.json:
        print(json_text(out, indent=None), end="")
    else:
        n_legs = sum(len(o["legs"]) for o in out)
        n_people = sum(len(o["people"]) for o in out)
        n_tracks = len({(o["frame"], p[3]) for o in out for p in o["people"] if p[3] > 0})
        placed_n = sum(tr is not None for tr in placed or [])
        where = f"; {placed_n:,} scans tracked in the world frame (TF)" if placed_n else ""
        print(
            f"{len(out):,} scans: {n_legs:,} legs, {n_people:,} people "
            f"(confirmed tracks at each scan), {n_tracks:,} tracks{where}"
        )
    return 0
