"""``harstream train-legs``: the leg classifier trained, and scored the honest way first
(leave one bag out: legs, and the people tracker on them), then trained on every bag."""

from __future__ import annotations

import argparse
from dataclasses import replace
from typing import Any

import numpy as np

from harstream.errors import ParameterError
from harstream.evaluation.people import RADIUS
from harstream.perception.legs import FEATURE_SETS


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
