"""Evaluation as in the thesis (5.2.3-5.2.4, Tables 6.3 and 6.4).

Filter: over positions labelled true person / false positive, for each theta,
TP = person kept, FP = false positive kept, TN = false positive filtered, FN = person filtered;
recall = TP / (TP + FN), fall-out = FP / (FP + TN), precision = TP / (TP + FP).

Clustering: over the positions the filter kept, against marked regions,
TP = clustered and inside a region, FP = clustered outside every region,
TN = not clustered and outside, FN = not clustered but inside; precision and recall.
"""

from __future__ import annotations

import csv
import io
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from harstream.errors import SourceError
from harstream.geometry.polygon import contains
from harstream.observation import FloatArray

_TRUE = {"1", "true", "yes", "person", "tp", "human"}
_FALSE = {"0", "false", "no", "fp", "false_positive", "noise"}


@dataclass(frozen=True)
class Confusion:
    """Counts and rates of one confusion table (rates are NaN where undefined)."""

    tp: int
    fp: int
    tn: int
    fn: int

    @property
    def recall(self) -> float:
        return _ratio(self.tp, self.tp + self.fn)

    @property
    def precision(self) -> float:
        return _ratio(self.tp, self.tp + self.fp)

    @property
    def fallout(self) -> float:
        return _ratio(self.fp, self.fp + self.tn)

    def as_dict(self) -> dict[str, float]:
        """Counts and rates, for JSON."""
        return {
            **asdict(self),
            "recall": self.recall,
            "precision": self.precision,
            "fallout": self.fallout,
        }


def confusion(predicted: npt.ArrayLike, actual: npt.ArrayLike) -> Confusion:
    """Confusion counts of two boolean arrays."""
    p = np.asarray(predicted, dtype=bool)
    a = np.asarray(actual, dtype=bool)
    return Confusion(
        int((p & a).sum()), int((p & ~a).sum()), int((~p & ~a).sum()), int((~p & a).sum())
    )


def filter_confusion(
    density: FloatArray, truth: npt.ArrayLike, thetas: list[float], peak: float | None = None
) -> list[tuple[float, Confusion]]:
    """Filter table: (theta, confusion of kept vs true person) for each theta.

    Positions with NaN density (rejected before the filter) count as filtered."""
    d = np.asarray(density, dtype=np.float64)
    ref = float(np.nanmax(d)) if peak is None else peak
    with np.errstate(invalid="ignore"):
        return [(th, confusion(d > th * ref, truth)) for th in thetas]


def in_regions(xy: FloatArray, regions: list[tuple[str, FloatArray]]) -> npt.NDArray[np.bool_]:
    """(N,) mask of positions inside any of the marked regions."""
    inside = np.zeros(len(xy), dtype=bool)
    for _, poly in regions:
        inside |= contains(poly, xy)
    return inside


def clustering_confusion(
    xy_kept: FloatArray, clustered: npt.ArrayLike, regions: list[tuple[str, FloatArray]]
) -> Confusion:
    """Clustering table over kept positions: clustered vs inside a marked region."""
    return confusion(clustered, in_regions(xy_kept, regions))


def read_truth(path: str | Path, n: int) -> npt.NDArray[np.bool_]:
    """Truth labels, one per position in input order, from the ``truth`` (or ``label``,
    ``person``) column of a CSV file: 1/true/person = a real person, 0/false/fp = not."""
    try:
        text = Path(path).read_text()
    except FileNotFoundError as err:
        raise SourceError(f"{path}: no such file") from err
    except (OSError, UnicodeDecodeError) as err:
        raise SourceError(f"{path}: cannot read truth labels ({err})") from err
    rows = list(csv.reader(io.StringIO(text)))
    if not rows:
        raise SourceError(f"{path}: empty truth file")
    header = [h.strip().lower() for h in rows[0]]
    col = next((header.index(c) for c in ("truth", "label", "person") if c in header), None)
    if col is None:
        raise SourceError(f"{path}: no 'truth' column in the header")
    values = [r[col].strip().lower() for r in rows[1:] if r and any(c.strip() for c in r)]
    if len(values) != n:
        raise SourceError(f"{path}: {len(values)} truth labels for {n} positions")
    bad = next((k for k, v in enumerate(values) if v not in _TRUE | _FALSE), None)
    if bad is not None:
        raise SourceError(f"{path}:{bad + 2}: truth value {values[bad]!r} is not 1/0/true/false")
    return np.array([v in _TRUE for v in values])


def _ratio(a: int, b: int) -> float:
    return a / b if b else float("nan")
