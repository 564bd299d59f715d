"""``harstream train-legs`` and ``harstream legs``: the laser leg detector."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from harstream.cli.common import count, fraction
from harstream.errors import ParameterError
from harstream.perception.leg_model import THRESHOLD


def register(sub: Any) -> None:
    """Add both subcommands."""
    t = sub.add_parser(
        "train-legs",
        help="train the leg classifier, report held-out P/R",
        description="Train AdaBoost on the 7 segment features from leg_tracker-"
        "format bags (LaserScan + PoseArray of leg-cluster centres) "
        "and bags where every segment is negative; export ONNX.",
    )
    t.add_argument("--positive", nargs="+", type=Path, default=[], metavar="BAG")
    t.add_argument("--negative", nargs="*", type=Path, default=[], metavar="BAG")
    t.add_argument("--out", type=Path, required=True, metavar="legs.onnx")
    t.add_argument(
        "--test-fraction",
        type=fraction,
        default=0.3,
        help="last part of each bag held out for the report (default 0.3)",
    )
    t.add_argument("--estimators", type=count, default=200)
    t.add_argument(
        "--classifier",
        choices=("adaboost", "forest"),
        default="adaboost",
        help="AdaBoost over small trees (the thesis's) or a random forest",
    )
    t.add_argument("--depth", type=count, default=3, help="AdaBoost tree depth (default 3)")
    t.add_argument(
        "--threshold", type=fraction, default=THRESHOLD, help=f"leg probability ({THRESHOLD})"
    )
    t.add_argument(
        "--simulated",
        type=float,
        default=0.0,
        metavar="SECONDS",
        help="also train on this many seconds of simulated office scans (legs 4.5-9 cm)",
    )
    t.add_argument(
        "--sim-weight",
        type=fraction,
        default=0.3,
        help="weight of a simulated segment against a real one (default 0.3)",
    )
    t.add_argument("--seed", type=int, default=0, help="simulator seed")
    t.set_defaults(run=run_train)
    p = sub.add_parser(
        "legs",
        help="legs and people per scan (laser frame)",
        description="Detect legs in every LaserScan of a recording and pair them "
        "into people; positions in the laser frame.",
    )
    p.add_argument("recording", type=Path, metavar="RECORDING")
    p.add_argument("--topic", help="LaserScan topic (default: every scan topic)")
    p.add_argument(
        "--model",
        type=Path,
        help="ONNX leg model from train-legs, or a shipped one: auto (default: real, or "
        "real+sim when the scans look simulated), real, real+sim (LEGS_MODEL.md)",
    )
    p.add_argument(
        "--threshold", type=fraction, default=THRESHOLD, help=f"leg probability ({THRESHOLD})"
    )
    p.add_argument("--lone-legs", action="store_true", help="count unpaired legs as people")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(run=run_legs)


def run_train(args: argparse.Namespace) -> int:
    """Train, report, export."""
    from harstream.perception import leg_model as L

    if not args.positive and not args.simulated:
        raise ParameterError("--positive needs at least one labelled bag (or --simulated S)")
    train_parts, test_parts = [], []
    for path in args.positive:
        a, b = L.split(L.read_labelled(path), args.test_fraction)
        train_parts.append(a)
        test_parts.append(b)
    for path in args.negative:
        a, b = L.split(L.read_labelled(path, negative=True), args.test_fraction)
        train_parts.append(a)
        test_parts.append(b)

    def joined(parts: list[Any]) -> Any:
        return L.LabelledScans(
            [s for p in parts for s in p.scans], [lab for p in parts for lab in p.labels]
        )

    train = joined(train_parts)
    seg_tr, y_tr = L.features_of(train)
    test = joined(test_parts)
    seg_te, _ = L.features_of(test)
    feats, ys, weights = seg_tr.features, y_tr, np.ones(len(y_tr))
    sim_test = None
    if args.simulated > 0:
        from harstream.sim.labelled import simulated_labelled

        sim_tr, sim_test = L.split(
            L.LabelledScans(*simulated_labelled(args.simulated, args.seed)), args.test_fraction
        )
        seg_s, y_s = L.features_of(sim_tr)
        feats = np.vstack([feats, seg_s.features])
        ys = np.concatenate([ys, y_s])
        weights = np.concatenate([weights, np.full(len(y_s), args.sim_weight)])
        print(
            f"simulated: {len(sim_tr.scans):,} scans, {int((y_s == 1).sum()):,} leg and "
            f"{int((y_s == 0).sum()):,} other segments (weight {args.sim_weight:g})"
        )
    model = L.train(
        feats, ys, args.estimators, kind=args.classifier, depth=args.depth, weights=weights
    )
    L.export_onnx(model, args.out)
    clf = L.LegClassifier(args.out)
    scores = clf.scores(seg_te.features)
    negative = np.array([lab is None for lab in test.labels], dtype=bool)[seg_te.scan]
    res = L.evaluate(seg_te, np.where(negative, 0.0, scores), test.labels, args.threshold)
    fp_negative = int(((scores >= args.threshold) & negative).sum())
    n_negative = sum(lab is None for lab in test.labels)
    print(
        f"bags: trained on {len(train.scans):,} scans: {int((y_tr == 1).sum()):,} leg and "
        f"{int((y_tr == 0).sum()):,} other segments"
    )
    print(
        f"held out ({args.test_fraction:g} of each bag), labelled scans, legs matched within "
        f"{L.MATCH_RADIUS} m at p >= {args.threshold:g}:"
    )
    print("     TP      FP      FN  precision  recall")
    if test.scans:
        print(f"{res.tp:7d} {res.fp:7d} {res.fn:7d}     {res.precision:6.3f}  {res.recall:6.3f}")
    if sim_test is not None:
        seg_q, _ = L.features_of(sim_test)
        q = L.evaluate(seg_q, clf.scores(seg_q.features), sim_test.labels, args.threshold)
        print(
            f"{q.tp:7d} {q.fp:7d} {q.fn:7d}     {q.precision:6.3f}  {q.recall:6.3f}"
            "   (simulated scans)"
        )
    if n_negative:
        print(
            f"negative scans held out: {n_negative:,}, false legs {fp_negative:,} "
            f"({fp_negative / n_negative:.2f} per scan)"
        )
    print(f"model: {args.out}")
    return 0


def run_legs(args: argparse.Namespace) -> int:
    """Detect legs and people per scan."""
    from harstream.perception.leg_model import leg_classifier
    from harstream.perception.legs import MAX_LEG_WIDTH, pair_legs, segment
    from harstream.sources import convert
    from harstream.sources.recording import Recording

    clf = leg_classifier(args.model, args.threshold)
    out: list[dict[str, Any]] = []
    with Recording([args.recording]) as rec:
        topics = [args.topic] if args.topic else [t.topic for t in rec.topics if t.role == "scan"]
        if not topics:
            raise ParameterError(f"{args.recording}: no LaserScan topic")
        scans = [convert.laser_scan(m.msg) for m in rec.messages(set(topics))]
    seg = segment(scans, max_width=MAX_LEG_WIDTH)
    scores = clf.scores(seg.features)
    for rows, s in zip(seg.of_scan(len(scans)), scans, strict=True):
        idx = np.arange(rows.start, rows.stop)
        legs = idx[scores[rows] >= args.threshold]
        people, pscore = pair_legs(seg.centre[legs], scores[legs], lone=args.lone_legs)
        out.append(
            {
                "t": s.t_ns,
                "frame": s.frame,
                "legs": [
                    [round(float(x), 4), round(float(y), 4), round(float(c), 4)]
                    for (x, y), c in zip(seg.centre[legs], scores[legs], strict=True)
                ],
                "people": [
                    [round(float(x), 4), round(float(y), 4), round(float(c), 4)]
                    for (x, y), c in zip(people, pscore, strict=True)
                ],
            }
        )
    if args.json:
        print(json.dumps(out))
    else:
        n_legs = sum(len(o["legs"]) for o in out)
        n_people = sum(len(o["people"]) for o in out)
        print(f"{len(out):,} scans: {n_legs:,} legs, {n_people:,} people")
    return 0
