"""Training data for the leg classifier, and the honest way to score it: leave one bag out.

Bags come in three kinds (leg_tracker's training format):

* **labelled**: a LaserScan topic plus a PoseArray of the labelled leg centres per scan;
* **negative**: scans of places without people: every segment is a negative;
* **raw**: the unlabelled recording a labelled bag was extracted from (leg_tracker's
  ``positive_not_extracted``): people walked inside a box, so every segment whose centre lies
  outside that box is a negative (the assumption leg_tracker's own extraction makes). The box
  is the extent of the labels of the labelled bag that shares scans with it, padded by
  ``BOX_PAD``; a raw bag with no such partner takes the extent of all labels.

A raw bag and the labelled bag extracted from it are one **group**: leave-one-bag-out holds a
whole group out, so no scan of the recording scored is ever trained on. A score on the last
part of the same bags (``split``) measures how well a model remembers their backgrounds, not
how it does on a robot it has never seen.

Augmentation (training only): every scan may be copied with range noise, at half its angular
resolution, and with drop-outs (runs of missing beams), so one model serves 0.25-0.5 degree
scanners.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from harstream.errors import SourceError
from harstream.observation import FloatArray
from harstream.perception.leg_model import (
    THRESHOLD,
    LabelledScans,
    LegScore,
    evaluate,
    read_labelled,
    segment_labels,
)
from harstream.perception.legs import segment
from harstream.sources.convert import Scan

BOX_PAD = 0.5  # metres round the labelled legs' extent
KINDS = ("labelled", "negative", "raw")
RANGE_NOISE = 0.01  # metres (augmentation)
DROPOUT_RUNS = 3  # runs of 1-6 missing beams per scan (augmentation)


@dataclass
class TrainingBag:
    """One bag's scans, its kind and its group (bags of one recording share a group)."""

    name: str
    group: str
    kind: str
    data: LabelledScans
    box: tuple[FloatArray, FloatArray] | None = None
    weight: float = 1.0  # of each of its segments against a real one (simulated scans: less)
    held_out: bool = True  # False: always trained on, never scored (simulated scans)
    _cache: dict[tuple[int, int], tuple[FloatArray, npt.NDArray[np.int8]]] = field(
        default_factory=dict, init=False, repr=False
    )

    def segments(self, augment: int = 0, seed: int = 0) -> tuple[FloatArray, npt.NDArray[np.int8]]:
        """Features (S, F) and labels (S,) (1 leg, 0 not, -1 unknown) of the bag's segments,
        with ``augment`` extra copies of every scan (training only); computed once per
        (augment, seed)."""
        key = (augment, seed if augment else 0)
        if key not in self._cache:
            self._cache[key] = self._segments(augment, seed)
        return self._cache[key]

    def _segments(self, augment: int, seed: int) -> tuple[FloatArray, npt.NDArray[np.int8]]:
        rng = np.random.default_rng(seed)
        parts = [self.data] + [
            LabelledScans([perturb(s, rng) for s in self.data.scans], self.data.labels)
            for _ in range(augment)
        ]
        feats, ys = [], []
        for part in parts:
            seg = segment(part.scans)
            if self.kind == "raw":
                assert self.box is not None
                lo, hi = self.box
                inside = np.all((seg.centre >= lo) & (seg.centre <= hi), axis=1)
                y = np.where(inside, -1, 0).astype(np.int8)
            else:
                y = segment_labels(seg, part.labels)
            feats.append(seg.features)
            ys.append(y)
        return np.vstack(feats), np.concatenate(ys)


def load_bags(
    positive: list[Path], negative: list[Path], raw: list[Path] | None = None
) -> list[TrainingBag]:
    """The bags, grouped: a raw bag joins the labelled bag whose scans it contains."""
    bags = [TrainingBag(p.name, p.name, "labelled", read_labelled(p)) for p in positive]
    bags += [
        TrainingBag(p.name, p.name, "negative", read_labelled(p, negative=True)) for p in negative
    ]
    boxes: dict[str, tuple[FloatArray, FloatArray]] = {}
    for b in bags:
        box = _label_box(b.data) if b.kind == "labelled" else None
        if box is not None:
            boxes[b.name] = box
    for path in raw or []:
        data = read_labelled(path, negative=True)
        partner = next(
            (b for b in bags if b.kind == "labelled" and b.name in boxes and _shares(b.data, data)),
            None,
        )
        if partner is not None:
            bags.append(TrainingBag(path.name, partner.group, "raw", data, boxes[partner.name]))
            continue
        if not boxes:
            raise SourceError(
                f"{path}: a raw bag needs a labelled bag to take the people's box from"
            )
        lo = np.min([b[0] for b in boxes.values()], axis=0)
        hi = np.max([b[1] for b in boxes.values()], axis=0)
        bags.append(TrainingBag(path.name, path.name, "raw", data, (lo, hi)))
    return bags


def label_extent(data: LabelledScans) -> tuple[FloatArray, FloatArray] | None:
    """The box round every labelled leg of a bag (laser frame), or None without labels."""
    labels = [lab for lab in data.labels if lab is not None and len(lab)]
    if not labels:
        return None
    pts = np.vstack(labels)
    return pts.min(axis=0), pts.max(axis=0)


def _label_box(data: LabelledScans) -> tuple[FloatArray, FloatArray] | None:
    box = label_extent(data)
    return None if box is None else (box[0] - BOX_PAD, box[1] + BOX_PAD)


def _shares(labelled: LabelledScans, raw: LabelledScans, probe: int = 5) -> bool:
    """Whether the raw bag contains scans of the labelled one (the same ranges, bit for bit)."""
    if not labelled.scans or not raw.scans:
        return False
    have = {np.nan_to_num(s.ranges, nan=-1.0).tobytes() for s in raw.scans}
    picks = np.linspace(0, len(labelled.scans) - 1, min(probe, len(labelled.scans))).astype(int)
    return all(np.nan_to_num(labelled.scans[k].ranges, nan=-1.0).tobytes() in have for k in picks)


def perturb(scan: Scan, rng: np.random.Generator) -> Scan:
    """A copy of a scan as another scanner might have seen it: ranges with noise, maybe every
    second beam only, and a few runs of missing beams."""
    ang, rng_ = scan.angles, scan.ranges.copy()
    no_ret = (
        scan.no_return.copy() if len(scan.no_return) == len(rng_) else np.zeros(len(rng_), bool)
    )
    rng_ = rng_ + rng.normal(0.0, RANGE_NOISE, len(rng_))
    if rng.random() < 0.5:
        start = int(rng.integers(0, 2))
        ang, rng_, no_ret = ang[start::2], rng_[start::2], no_ret[start::2]
    for _ in range(DROPOUT_RUNS):
        if len(rng_) == 0:
            break
        a = int(rng.integers(0, len(rng_)))
        rng_[a : a + int(rng.integers(1, 7))] = np.nan
    return replace(scan, angles=ang, ranges=rng_, no_return=no_ret)


@dataclass(frozen=True)
class Fold:
    """One held-out group: its leg score (labelled bags) and false legs in its scans where
    nobody is (negative bags; for raw bags, outside the people's box)."""

    group: str
    score: LegScore | None
    false_legs: int
    empty_scans: int
    skipped: bool = False  # the other groups hold no legs, or no others: nothing to train
    people: Any = None  # what ``leave_one_bag_out``'s ``people`` made of its labelled bags


Fit = Callable[[FloatArray, npt.NDArray[np.int8], FloatArray], Callable[[FloatArray], FloatArray]]


def leave_one_bag_out(
    bags: list[TrainingBag],
    fit: Fit,
    threshold: float = THRESHOLD,
    augment: int = 0,
    people: Callable[[list[TrainingBag], Callable[[FloatArray], FloatArray]], Any] | None = None,
) -> list[Fold]:
    """Train on every group but one and score the one held out, for every group.

    ``fit(features, labels, weights)`` returns a scorer (features -> leg probability);
    ``people(labelled bags held out, scorer)``, when given, scores more than legs (the people
    tracker) with the same held-out model."""
    train = {b.name: b.segments(augment, seed=k) for k, b in enumerate(bags)}
    test = {b.name: b.segments(0) if augment else train[b.name] for b in bags}
    folds = []
    for group in dict.fromkeys(b.group for b in bags if b.held_out):
        inside = [b for b in bags if b.group == group]
        outside = [b for b in bags if b.group != group]
        if not any(b.held_out for b in outside):
            continue
        y_out = np.concatenate([train[b.name][1] for b in outside])
        if not ((y_out == 1).any() and (y_out == 0).any()):
            folds.append(Fold(group, None, 0, 0, skipped=True))
            continue
        score = fit(
            np.vstack([train[b.name][0] for b in outside]),
            y_out,
            np.concatenate([np.full(len(train[b.name][1]), b.weight) for b in outside]),
        )
        legs: LegScore | None = None
        false_legs = empty = 0
        for b in inside:
            feats, y = test[b.name]
            p = score(feats)
            if b.kind == "labelled":
                seg = segment(b.data.scans)
                s = evaluate(seg, p, b.data.labels, threshold)
                legs = (
                    s if legs is None else LegScore(legs.tp + s.tp, legs.fp + s.fp, legs.fn + s.fn)
                )
            elif b.kind == "negative":
                false_legs += int((p >= threshold).sum())
                empty += len(b.data.scans)
            else:  # raw: the segments outside the box, in every scan
                false_legs += int(((p >= threshold) & (y == 0)).sum())
                empty += len(b.data.scans)
        labelled = [b for b in inside if b.kind == "labelled"]
        extra = people(labelled, score) if people is not None and labelled else None
        folds.append(Fold(group, legs, false_legs, empty, people=extra))
    return folds


def pooled(folds: list[Fold]) -> LegScore:
    """The held-out leg scores of every fold added up."""
    s = [f.score for f in folds if f.score is not None and not f.skipped]
    return LegScore(sum(x.tp for x in s), sum(x.fp for x in s), sum(x.fn for x in s))
