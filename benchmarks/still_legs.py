"""Still lone legs (issue 27 item 3): the people tracker's precision and recall on the real
leg_tracker bags, with and without the rule that confirms a lone leg that stays put.

The shipped model's recipe (``train-legs`` on positive_1..4 and negative_2, 200 x depth 3) is
trained once per held-out bag, leave one bag out, as ``harstream train-legs`` does; the tracker
is then run on each held-out bag with the fold's leg probabilities, three ways: the rule off (a
lone leg confirmed only once it moved 0.5 m), every unmoved lone leg confirmed, and the rule.
People are scored as in ``train-legs``'s "people" table; in the empty-room bag every confirmed
person is false. A few minutes (the five folds' training).

    python benchmarks/still_legs.py
"""

from __future__ import annotations

import math
from functools import reduce
from pathlib import Path

import numpy as np

import harstream.tracking.people as tp
from harstream.evaluation.people import clear_mot, hyps_from_legs, truth_from_labels
from harstream.perception import leg_model as L
from harstream.perception import leg_training as T
from harstream.perception.legs import MAX_LEG_WIDTH, segment
from harstream.tracking.laser import people_per_scan

BAGS = Path(__file__).resolve().parents[2] / "shared" / "data" / "laser" / "leg_tracker"
WAYS = {  # name: module constants
    "rule off (before)": {"STILL_S": math.inf},
    "every unmoved lone leg": {"LONE_MOVE_M": 0.0},
    "still rule (after)": {},
}


def held_out_scores() -> tuple[list[T.TrainingBag], dict[str, np.ndarray]]:
    pos = [BAGS / f"positive_{k}_extracted.bag" for k in (1, 2, 3, 4)]
    bags = T.load_bags(pos, [BAGS / "negative_2.bag"], [])
    out = {}
    for held in bags:
        rest = [b.segments() for b in bags if b.group != held.group]
        x, y = np.vstack([f for f, _ in rest]), np.concatenate([y for _, y in rest])
        model = L.train(x, y, 200, kind="adaboost", depth=3, weights=np.ones(len(y)))
        seg = segment(held.data.scans, max_width=MAX_LEG_WIDTH)
        out[held.name] = model.predict_proba(seg.features)[:, 1]
        print(f"  trained without {held.name}", flush=True)
    return bags, out


def main() -> None:
    bags, scores = held_out_scores()
    for way, constants in WAYS.items():
        saved = {k: getattr(tp, k) for k in constants}
        for k, v in constants.items():
            setattr(tp, k, v)
        print(f"{way}:\n  {'recording':<28} {'people':>6} {'found':>6} {'false':>6}  P      R")
        got = []
        for b in bags:
            p = scores[b.name]
            entries = people_per_scan(b.data.scans, lambda f, p=p: p, L.THRESHOLD)
            if b.kind != "labelled":
                n = sum(len(e["people"]) for e in entries)
                print(f"  {b.name:<28} {len(entries):,} scans: {n:,} confirmed people (all false)")
                continue
            truth = truth_from_labels([s.t_ns for s in b.data.scans], b.data.labels)
            s = clear_mot(truth, hyps_from_legs(entries))
            got.append(s)
            print(
                f"  {b.name:<28} {s.visible:6d} {s.matches:6d} {s.false_alarms:6d}  "
                f"{s.precision:.3f}  {s.recall:.3f}"
            )
        s = reduce(lambda a, c: a + c, got)
        print(
            f"  {'all':<28} {s.visible:6d} {s.matches:6d} {s.false_alarms:6d}  "
            f"{s.precision:.3f}  {s.recall:.3f}"
        )
        for k, v in saved.items():
            setattr(tp, k, v)


if __name__ == "__main__":
    main()
