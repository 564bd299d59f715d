"""The leg classifier: AdaBoost on the 7 segment features, trained with scikit-learn, shipped
and run as ONNX (onnxruntime), never as a pickle.

Training data come in the leg_tracker format: a LaserScan topic plus a PoseArray of the labelled
leg-cluster centres, paired by order (positive bags), and bags where every segment is negative.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from harstream.errors import ParameterError, SourceError
from harstream.observation import FloatArray
from harstream.perception import onnx_threads
from harstream.perception.legs import FEATURES, Segments, segment
from harstream.sources import convert
from harstream.sources.recording import Recording

LABEL_RADIUS = 0.1  # a segment whose centre is this close to a labelled centre is a leg
UNLABELLED_FAR = 0.5  # segments of positive scans farther than this from every label: negatives
MATCH_RADIUS = 0.25  # evaluation: a detection this close to a labelled leg finds it
# leg probability that makes a leg: on a validation split of the training bags (80/20 in time)
# the F1 optimum of the AdaBoost probabilities lies at 0.475-0.485 (they crowd around 0.5)
THRESHOLD = 0.49


SHIPPED = {"real": "legs.onnx", "real+sim": "legs_sim.onnx"}  # see models/LEGS_MODEL.md
# The default for every recording, real or simulated (no switch on what the scans look like):
# by leave one bag out on the real bags as good on legs as ``real`` (precision / recall
# 0.705 / 0.755 against 0.694 / 0.711; people 0.886 / 0.787 against 0.934 / 0.746, the same
# F1), and it finds the smooth cylinder legs of simulated scans that ``real`` takes for
# furniture (models/LEGS_MODEL.md).
DEFAULT = "real+sim"


def default_model_path(name: str = DEFAULT) -> Path:
    """A model that ships inside the package: ``real+sim`` (the default: real and simulated
    scans) or ``real`` (real scans only; see models/LEGS_MODEL.md)."""
    return Path(str(resources.files("harstream.perception") / "models" / SHIPPED[name]))


def model_path(spec: str | Path | None) -> Path:
    """A shipped model's name (``real``, ``real+sim``) or a path; None or ``auto`` = the
    default."""
    if spec is None or str(spec) == "auto":
        return default_model_path()
    if str(spec) in SHIPPED:
        return default_model_path(str(spec))
    path = Path(spec)
    if not path.is_file():
        raise SourceError(
            f"{path}: no such leg model (or name one of the shipped: {', '.join(SHIPPED)})"
        )
    return path


class LegClassifier:
    """Leg probability of segments, from an ONNX model (default: the shipped one)."""

    def __init__(self, path: str | Path | None = None, threads: int | None = None) -> None:
        import onnxruntime as ort

        threads = onnx_threads() if threads is None else threads
        self._made_with = (None if path is None else str(path), threads)
        self.path = model_path(path)
        self.name = str(path) if path is not None and str(path) in SHIPPED else str(self.path)
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = threads
        opts.inter_op_num_threads = 1
        # a batch of scans is a few hundred segments: threads that spin between batches only
        # take the core the rest of the run needs
        opts.add_session_config_entry("session.intra_op.allow_spinning", "0")
        try:
            self.session = ort.InferenceSession(
                str(self.path), opts, providers=["CPUExecutionProvider"]
            )
        except Exception as err:  # onnxruntime raises its own exception types
            raise SourceError(f"{self.path}: not a usable ONNX leg model ({err})") from err
        self.input = self.session.get_inputs()[0].name
        outputs = [o.name for o in self.session.get_outputs()]
        self.output = next((o for o in outputs if "prob" in o), outputs[-1])

    def __getstate__(self) -> dict[str, Any]:
        """A run's saved state holds what the model was made from, not its session."""
        return {"made_with": self._made_with}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(*state["made_with"])  # type: ignore[misc]

    def scores(self, features: npt.NDArray[np.float32]) -> FloatArray:
        """(S,) probability that each segment is a leg."""
        if len(features) == 0:
            return np.empty(0)
        out = self.session.run([self.output], {self.input: features.astype(np.float32)})[0]
        return np.asarray(out, dtype=np.float64)[:, 1]


def leg_classifier(spec: str | Path | None) -> LegClassifier:
    """The default (None or ``auto``: :data:`DEFAULT`), a shipped name or an ONNX path."""
    return LegClassifier(DEFAULT if spec is None or str(spec) == "auto" else spec)


@dataclass
class LabelledScans:
    """Scans and, per scan, the labelled leg centres (None: a negative scan, all segments are
    not legs)."""

    scans: list[convert.Scan]
    labels: list[FloatArray | None]


def read_labelled(
    path: Path,
    scan_topic: str | None = None,
    label_topic: str | None = None,
    negative: bool = False,
) -> LabelledScans:
    """Scans (and for positive bags their PoseArray labels, paired by order) of one bag."""
    with Recording([path]) as rec:
        scan_topics = [t.topic for t in rec.topics if t.role == "scan"]
        if scan_topic:
            scan_topics = [scan_topic]
        if not scan_topics:
            raise SourceError(f"{path}: no LaserScan topic")
        labels_topics = [t.topic for t in rec.topics if t.msgtype == "geometry_msgs/msg/PoseArray"]
        lt = label_topic or (labels_topics[0] if labels_topics else None)
        if not negative and lt is None:
            raise SourceError(f"{path}: no PoseArray of labelled leg centres (give --negative?)")
        scans: list[convert.Scan] = []
        labels: list[FloatArray | None] = []
        pending: list[FloatArray] = []
        topics = set(scan_topics) | ({lt} if lt and not negative else set())
        for m in rec.messages(topics):
            if m.topic == lt and not negative:
                pending.append(convert.pose_array(m.msg)[2][:, :2])
            else:
                scans.append(convert.laser_scan(m.msg))
        if not negative:
            if len(pending) != len(scans):
                raise SourceError(f"{path}: {len(scans)} scans but {len(pending)} label arrays")
            labels = [*pending]
        else:
            labels = [None] * len(scans)
    return LabelledScans(scans, labels)


def segment_labels(seg: Segments, labels: list[FloatArray | None]) -> npt.NDArray[np.int8]:
    """Per segment: 1 leg, 0 not a leg, -1 unknown (near a label but not matched)."""
    out = np.zeros(len(seg.scan), dtype=np.int8)
    for rows, lab in zip(seg.of_scan(len(labels)), labels, strict=True):
        if lab is None or len(lab) == 0 or rows.stop == rows.start:
            continue
        d = np.hypot(*(seg.centre[rows, None, :] - lab[None, :, :]).transpose(2, 0, 1)).min(axis=1)
        sub = out[rows]
        sub[d <= LABEL_RADIUS] = 1
        sub[(d > LABEL_RADIUS) & (d <= UNLABELLED_FAR)] = -1
    return out


CLASSIFIERS = ("adaboost", "gbdt", "forest")
GBDT_MIN_LEAF = 100  # segments per leaf of a gradient-boosted tree (fewer overfit the bags)


def train(
    features: npt.NDArray[np.float32],
    y: npt.NDArray[np.int8],
    estimators: int = 200,
    seed: int = 0,
    kind: str = "adaboost",
    depth: int = 3,
    weights: npt.NDArray[np.float64] | None = None,
) -> Any:
    """A classifier on the segments with a known label: AdaBoost over depth-``depth`` trees (the
    thesis's learner), gradient boosting (``estimators`` rounds of trees of 2^depth - 1 leaves,
    GBDT_MIN_LEAF segments or more each: histogram-based, ~40x faster to train than AdaBoost on
    the real and simulated bags) or a random forest; all weigh the rare legs as much as the
    rest. ``weights`` (per segment) scales each segment within its class (e.g. simulated vs
    real)."""
    from sklearn.ensemble import (
        AdaBoostClassifier,
        HistGradientBoostingClassifier,
        RandomForestClassifier,
    )
    from sklearn.tree import DecisionTreeClassifier

    if estimators < 1:
        raise ParameterError(f"estimators must be >= 1, got {estimators}")
    if kind not in CLASSIFIERS:
        raise ParameterError(f"classifier must be one of {', '.join(CLASSIFIERS)}, got {kind!r}")
    known = y >= 0
    if len(np.unique(y[known])) < 2:
        raise ParameterError("training needs both leg and non-leg segments")
    yk = y[known]
    wk = np.ones(len(yk)) if weights is None else np.asarray(weights, np.float64)[known]
    if kind == "forest":
        forest = RandomForestClassifier(
            estimators, min_samples_leaf=2, class_weight="balanced", n_jobs=2, random_state=seed
        )
        return forest.fit(features[known], yk)
    # legs are rare: weigh both classes equally, so that probability 0.5 is the natural cut
    leg, other = wk * (yk == 1), wk * (yk == 0)
    weight = 0.5 * leg / max(leg.sum(), 1e-12) + 0.5 * other / max(other.sum(), 1e-12)
    if kind == "gbdt":
        gbdt = HistGradientBoostingClassifier(
            max_iter=estimators,
            max_leaf_nodes=max(2, 2**depth - 1),
            min_samples_leaf=GBDT_MIN_LEAF,
            early_stopping=False,
            random_state=seed,
        )  # weights of mean 1: summing to 1, a leaf's hessian falls under min_hessian_to_split
        return gbdt.fit(features[known], yk, sample_weight=weight * len(weight))
    model = AdaBoostClassifier(
        DecisionTreeClassifier(max_depth=depth), n_estimators=estimators, random_state=seed
    )
    return model.fit(features[known], yk, sample_weight=weight)


def export_onnx(model: Any, path: Path, columns: list[int] | None = None) -> None:
    """Write the classifier as ONNX (input ``features`` (N, F) float32, output probabilities).

    ``columns``: the feature columns (of all of FEATURES) the model was trained on; the ONNX
    model takes every feature and reads those. AdaBoost and gradient boosting are written as
    one additive tree ensemble (:mod:`harstream.perception.leg_onnx`); other models go
    through skl2onnx."""
    from sklearn.ensemble import AdaBoostClassifier, HistGradientBoostingClassifier

    from harstream.perception.leg_onnx import adaboost_to_onnx, gbdt_to_onnx

    if isinstance(model, AdaBoostClassifier):
        onx = adaboost_to_onnx(model, columns)
    elif isinstance(model, HistGradientBoostingClassifier):
        onx = gbdt_to_onnx(model, columns)
    else:
        if columns is not None and list(columns) != list(range(len(FEATURES))):
            raise ParameterError("a feature subset is only exported for boosted trees")
        from skl2onnx import convert_sklearn
        from skl2onnx.common.data_types import FloatTensorType

        onx = convert_sklearn(
            model,
            initial_types=[("features", FloatTensorType([None, int(model.n_features_in_)]))],
            options={id(model): {"zipmap": False}},
            target_opset=17,
        )
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(onx.SerializeToString())


@dataclass(frozen=True)
class LegScore:
    """Leg-level detection counts at MATCH_RADIUS (thesis Table 6.2 style)."""

    tp: int
    fp: int
    fn: int

    @property
    def precision(self) -> float:
        return self.tp / (self.tp + self.fp) if self.tp + self.fp else float("nan")

    @property
    def recall(self) -> float:
        return self.tp / (self.tp + self.fn) if self.tp + self.fn else float("nan")


def evaluate(
    seg: Segments, scores: FloatArray, labels: list[FloatArray | None], threshold: float = THRESHOLD
) -> LegScore:
    """Greedy nearest matching per scan of detected legs to labelled legs within MATCH_RADIUS;
    every detection in a negative scan is a false positive."""
    tp = fp = fn = 0
    det = scores >= threshold
    for rows, lab in zip(seg.of_scan(len(labels)), labels, strict=True):
        d_xy = seg.centre[rows][det[rows]]
        if lab is None:
            fp += len(d_xy)
            continue
        if len(lab) == 0 or len(d_xy) == 0:
            fp += len(d_xy)
            fn += len(lab)
            continue
        dist = np.hypot(*(d_xy[:, None, :] - lab[None, :, :]).transpose(2, 0, 1))
        used_d, used_l = set(), set()
        for flat in np.argsort(dist, axis=None).tolist():
            i, j = divmod(flat, len(lab))
            if dist[i, j] > MATCH_RADIUS:
                break
            if i in used_d or j in used_l:
                continue
            used_d.add(i)
            used_l.add(j)
        tp += len(used_l)
        fp += len(d_xy) - len(used_d)
        fn += len(lab) - len(used_l)
    return LegScore(tp, fp, fn)


def split(data: LabelledScans, test_fraction: float) -> tuple[LabelledScans, LabelledScans]:
    """The first (1 - f) of the scans for training, the rest held out (time order: no leaks
    between neighbouring scans)."""
    cut = round(len(data.scans) * (1 - test_fraction))
    return (
        LabelledScans(data.scans[:cut], data.labels[:cut]),
        LabelledScans(data.scans[cut:], data.labels[cut:]),
    )


def features_of(data: LabelledScans) -> tuple[Segments, npt.NDArray[np.int8]]:
    """Segments of the scans and their training labels."""
    seg = segment(data.scans)
    return seg, segment_labels(seg, data.labels)
