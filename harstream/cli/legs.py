"""``harstream train-legs`` and ``harstream legs``: the laser leg detector."""

from __future__ import annotations

import argparse
from dataclasses import replace
from typing import Any

import numpy as np

from harstream.cli import help_of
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
from harstream.evaluation.people import RADIUS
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
        "the laser frame. JSON: one entry per scan, legs = [[x, y, p]], people = [[x, y, "
        "confidence, track id]] (the confirmed tracks at that scan that were seen in it or "
        "in the 3 before).",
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
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(run=run_legs)


def training_extra() -> None:
    """Training needs scikit-learn and skl2onnx (with onnx), which only it uses: the
    ``train`` extra. Missing, one line says how to install it."""
    try:
        import onnx  # noqa: F401
        import skl2onnx  # noqa: F401
        import sklearn  # noqa: F401
    except ImportError as err:
        raise ParameterError(
            f"train-legs needs the training extra (no module {err.name}): "
            "pip install 'harstream[train]'"
        ) from err


def run_train(args: argparse.Namespace) -> int:
    """Score by leave-one-bag-out (and the in-bag split), train on everything, export."""
    from harstream.perception import leg_model as L
    from harstream.perception import leg_training as T

    if not args.positive and not args.simulated and not args.floors:
        raise ParameterError(
            "--positive needs at least one labelled bag (or --simulated S, --floors N)"
        )
    training_extra()
    bags = T.load_bags(args.positive, args.negative, args.raw)
    if args.simulated > 0:
        from harstream.sim.labelled import simulated_labelled

        sim = L.LabelledScans(*simulated_labelled(args.simulated, args.seed))
        bags.append(
            T.TrainingBag(
                "simulated", "simulated", "labelled", sim, weight=args.sim_weight, held_out=False
            )
        )
    if args.floors:
        from harstream.sim.labelled import FLOOR_EVERY, FLOOR_SECONDS, FLOOR_SEED, floors_labelled

        seeds = list(range(FLOOR_SEED + args.seed, FLOOR_SEED + args.seed + args.floors))
        floors = L.LabelledScans(*floors_labelled(FLOOR_SECONDS, seeds, every=FLOOR_EVERY))
        bags.append(
            T.TrainingBag(
                "floors", "floors", "labelled", floors, weight=args.sim_weight, held_out=False
            )
        )
    cols = list(FEATURE_SETS[args.features])

    def fit(x: np.ndarray, y: np.ndarray, w: np.ndarray) -> Any:
        model = L.train(
            x[:, cols], y, args.estimators, kind=args.classifier, depth=args.depth, weights=w
        )
        return lambda f: model.predict_proba(f[:, cols])[:, 1]

    kinds = ", ".join(f"{sum(b.kind == k for b in bags if b.held_out)} {k}" for k in T.KINDS)
    print(f"bags: {kinds}; {len({b.group for b in bags if b.held_out})} recordings")
    print(
        f"features: {args.features} ({len(cols)}), {args.classifier}, "
        f"{args.estimators} x depth {args.depth}, augment {args.augment}; legs matched within "
        f"{L.MATCH_RADIUS} m at p >= {args.threshold:g}"
    )
    _lobo(bags, fit, args)
    _in_bag(bags, fit, args)
    feats, ys, ws = _stack([b.segments(args.augment, seed=k) for k, b in enumerate(bags)], bags)
    model = L.train(
        feats[:, cols], ys, args.estimators, kind=args.classifier, depth=args.depth, weights=ws
    )
    L.export_onnx(model, args.out, None if args.classifier == "forest" else cols)
    print(
        f"model: trained on every bag ({int((ys == 1).sum()):,} leg and "
        f"{int((ys == 0).sum()):,} other segments): {args.out}"
    )
    return 0


def _stack(parts: list[tuple[Any, Any]], bags: list[Any]) -> tuple[Any, Any, Any]:
    feats = np.vstack([f for f, _ in parts])
    ys = np.concatenate([y for _, y in parts])
    ws = np.concatenate([np.full(len(y), b.weight) for (_, y), b in zip(parts, bags, strict=True)])
    return feats, ys, ws


def _lobo(bags: list[Any], fit: Any, args: argparse.Namespace) -> None:
    """The headline: every recording scored by a model that never saw it."""
    from harstream.perception import leg_training as T

    groups = list(dict.fromkeys(b.group for b in bags if b.held_out))
    if len(groups) < 2:
        print("leave one bag out: needs two recordings or more")
        return
    folds = T.leave_one_bag_out(
        bags,
        fit,
        args.threshold,
        args.augment,
        people=lambda held, score: _people(held, score, args),
    )
    print("leave one bag out (each recording scored by a model trained on the others):")
    print(
        f"  {'recording':<28} {'TP':>6} {'FP':>6} {'FN':>6}  precision  recall  "
        "false legs/empty scan"
    )
    for f in folds:
        if f.skipped:
            print(f"  {f.group:<28} not scored: the other bags hold no legs or no others")
            continue
        s = f.score
        legs = (
            f"{s.tp:6d} {s.fp:6d} {s.fn:6d}  {s.precision:9.3f}  {s.recall:6.3f}"
            if s is not None
            else f"{'':20}  {'':9}  {'':6}"
        )
        note = (
            f"{f.false_legs / f.empty_scans:.2f} ({f.empty_scans:,} scans)" if f.empty_scans else ""
        )
        print(f"  {f.group:<28} {legs}  {note}")
    p = T.pooled(folds)
    false = sum(f.false_legs for f in folds)
    empty = sum(f.empty_scans for f in folds)
    print(
        f"  {'all':<28} {p.tp:6d} {p.fp:6d} {p.fn:6d}  {p.precision:9.3f}  {p.recall:6.3f}"
        + (f"  {false / empty:.2f} ({empty:,} scans)" if empty else "")
    )
    _print_people(folds)


def _people(held: list[Any], score: Any, args: argparse.Namespace) -> Any:
    """The people tracker on held-out labelled bags, with the held-out model: scored over
    every scan, and where the bags label people (:func:`where_labelled`)."""
    from harstream.evaluation.people import (
        clear_mot,
        hyps_from_legs,
        truth_from_labels,
        where_labelled,
    )
    from harstream.perception.leg_training import label_extent
    from harstream.tracking.laser import people_per_scan

    whole, there = [], []
    for b in held:
        scans = b.data.scans
        truth = truth_from_labels([s.t_ns for s in scans], b.data.labels)
        hyps = hyps_from_legs(people_per_scan(scans, score, args.threshold))
        whole.append(clear_mot(truth, hyps))
        box = label_extent(b.data)
        inside = hyps if box is None else where_labelled(hyps, truth, *box)
        there.append(clear_mot(truth, inside))
    return sum(whole[1:], whole[0]), sum(there[1:], there[0])


def _print_people(folds: list[Any]) -> None:
    scored = [f for f in folds if f.people is not None and not f.skipped]
    if not scored:
        return
    print(
        f"people (the tracker's confirmed people per held-out scan against the labelled legs "
        f"paired within 0.5 m, matched within {RADIUS:g} m; * only where the bag labels people, "
        f"the box round its labels):"
    )
    print(
        f"  {'recording':<28} {'people':>6} {'found':>6} {'false':>6}  precision  recall  "
        f"{'false*':>6}  precision*"
    )
    for f in [*scored, None]:
        name, (s, t) = (
            (f.group, f.people)
            if f
            else (
                "all",
                (
                    sum((g.people[0] for g in scored[1:]), scored[0].people[0]),
                    sum((g.people[1] for g in scored[1:]), scored[0].people[1]),
                ),
            )
        )
        print(
            f"  {name:<28} {s.visible:6d} {s.matches:6d} {s.false_alarms:6d}  "
            f"{s.precision:9.3f}  {s.recall:6.3f}  {t.false_alarms:6d}  {t.precision:10.3f}"
        )


def _in_bag(bags: list[Any], fit: Any, args: argparse.Namespace) -> None:
    """Trained on the first part of every bag, scored on the rest: memory of the bags'
    backgrounds, printed beside the headline, not instead of it."""
    from harstream.perception import leg_model as L
    from harstream.perception.legs import segment

    heads, tails = [], []
    for b in bags:
        a, z = L.split(b.data, args.test_fraction)
        heads.append(replace(b, data=a))
        tails.append(replace(b, data=z))
    feats, ys, ws = _stack([h.segments(args.augment, seed=k) for k, h in enumerate(heads)], heads)
    if not ((ys == 1).any() and (ys == 0).any()):
        print("in-bag split: the first parts hold no legs or no others")
        return
    score = fit(feats, ys, ws)
    print(
        f"in-bag split (first {1 - args.test_fraction:.0%} of each bag trained on, the rest "
        "scored: how well the bags' own backgrounds are remembered, not generalisation):"
    )
    print(
        f"  {'scans':<28} {'TP':>6} {'FP':>6} {'FN':>6}  precision  recall  false legs/empty scan"
    )
    for name, pick in (("real", lambda b: b.held_out), ("simulated", lambda b: not b.held_out)):
        mine = [t for t in tails if pick(t) and t.kind == "labelled" and t.data.scans]
        empty_bags = [t for t in tails if pick(t) and t.kind != "labelled" and t.data.scans]
        if not mine and not empty_bags:
            continue
        tp = fp = fn = false = n_empty = 0
        for t in mine:
            s = L.evaluate(
                segment(t.data.scans), score(t.segments()[0]), t.data.labels, args.threshold
            )
            tp, fp, fn = tp + s.tp, fp + s.fp, fn + s.fn
        for t in empty_bags:
            f, y = t.segments()
            hit = score(f) >= args.threshold
            false += int((hit & (y == 0)).sum())
            n_empty += len(t.data.scans)
        res = L.LegScore(tp, fp, fn)
        legs = f"{tp:6d} {fp:6d} {fn:6d}  {res.precision:9.3f}  {res.recall:6.3f}"
        empty = f"  {false / n_empty:.2f} ({n_empty:,} scans)" if n_empty else ""
        print(f"  {name:<28} {legs}{empty}")


def run_legs(args: argparse.Namespace) -> int:
    """Detect legs and people per scan."""
    from harstream.perception.leg_model import leg_classifier
    from harstream.sources import convert
    from harstream.sources.recording import Recording
    from harstream.tracking.laser import people_per_scan

    clf = leg_classifier(args.model)
    with Recording([args.recording]) as rec:
        topics = [args.topic] if args.topic else [t.topic for t in rec.topics if t.role == "scan"]
        if not topics:
            raise ParameterError(f"{args.recording}: no LaserScan topic")
        scans = [convert.laser_scan(m.msg) for m in rec.messages(set(topics))]
    out = people_per_scan(scans, clf.scores, args.threshold, args.lone_legs)
    if args.json:
        print(json_text(out, indent=None), end="")
    else:
        n_legs = sum(len(o["legs"]) for o in out)
        n_people = sum(len(o["people"]) for o in out)
        n_tracks = len({(o["frame"], p[3]) for o in out for p in o["people"] if p[3] > 0})
        print(
            f"{len(out):,} scans: {n_legs:,} legs, {n_people:,} people "
            f"(confirmed tracks at each scan), {n_tracks:,} tracks"
        )
    return 0
