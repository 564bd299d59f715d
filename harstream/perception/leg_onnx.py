"""Leg classifiers as ONNX: one ``TreeEnsembleRegressor`` node plus a sigmoid, whatever the
boosting. Input ``features`` (N, F) float32, output ``probabilities`` (N, 2) (not a leg, a leg).

* AdaBoost (SAMME, two classes): scikit-learn's decision is d = 2 sum_t w_t s_t / sum_t w_t,
  s_t = +1 where tree t predicts a leg and -1 elsewhere, and its predict_proba is sigmoid(d);
  so every leaf gets +-2 w_t / sum w and one node adds them up (skl2onnx's graph of one node
  per tree gives the same numbers ~10x slower in onnxruntime, ~8 us per segment for 200 trees).
* Gradient boosting (``HistGradientBoostingClassifier``, binary log-loss): d = the baseline
  plus the sum of the trees' leaf values, predict_proba sigmoid(d): the leaves' values as they
  are, the baseline as the ensemble's base value.

``columns`` maps the model's features to the columns of all of ``FEATURES`` (a model trained on
a subset still takes every feature).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from harstream.errors import ParameterError
from harstream.perception.legs import FEATURES

_FIELDS = (
    "nodes_treeids",
    "nodes_nodeids",
    "nodes_featureids",
    "nodes_values",
    "nodes_modes",
    "nodes_truenodeids",
    "nodes_falsenodeids",
    "target_treeids",
    "target_nodeids",
    "target_ids",
    "target_weights",
)


def adaboost_to_onnx(model: Any, columns: list[int] | None = None) -> Any:
    """Two-class SAMME AdaBoost over decision trees (see the module docstring)."""
    if len(model.classes_) != 2:
        raise ParameterError("the compact AdaBoost export needs exactly two classes")
    cols = _columns(model, columns)
    total = float(np.sum(model.estimator_weights_)) / 2.0
    ids: dict[str, list[Any]] = {k: [] for k in _FIELDS}
    for t, (tree, w) in enumerate(zip(model.estimators_, model.estimator_weights_, strict=False)):
        tr = tree.tree_
        for node in range(tr.node_count):
            leaf = bool(tr.children_left[node] == -1)
            # the tree predicts the arg-max class of the leaf (ties: the first class)
            leg = leaf and int(np.argmax(tr.value[node][0])) == 1
            _node(
                ids,
                t,
                node,
                leaf,
                cols[int(tr.feature[node])] if not leaf else 0,
                float(tr.threshold[node]),
                int(tr.children_left[node]),
                int(tr.children_right[node]),
                (w if leg else -w) / total,
            )
    return _graph(ids, 0.0, len(FEATURES) if columns is not None else len(cols), "adaboost")


def gbdt_to_onnx(model: Any, columns: list[int] | None = None) -> Any:
    """A binary ``HistGradientBoostingClassifier`` (see the module docstring). Its splits send
    x <= threshold left, and a missing value (NaN) where scikit-learn sends it."""
    if len(model.classes_) != 2:
        raise ParameterError("the gradient boosting export needs exactly two classes")
    cols = _columns(model, columns)
    ids: dict[str, list[Any]] = {k: [] for k in (*_FIELDS, "nodes_missing_value_tracks_true")}
    for t, (predictor,) in enumerate(model._predictors):
        for node, nd in enumerate(predictor.nodes):
            leaf = bool(nd["is_leaf"])
            if not leaf and bool(nd["is_categorical"]):
                raise ParameterError("the gradient boosting export takes numeric splits only")
            _node(
                ids,
                t,
                node,
                leaf,
                cols[int(nd["feature_idx"])] if not leaf else 0,
                float(nd["num_threshold"]),
                int(nd["left"]),
                int(nd["right"]),
                float(nd["value"]),
            )
            ids["nodes_missing_value_tracks_true"].append(
                int(not leaf and nd["missing_go_to_left"])
            )
    base = float(np.ravel(model._baseline_prediction)[0])
    return _graph(ids, base, len(FEATURES) if columns is not None else len(cols), "gbdt")


def _columns(model: Any, columns: list[int] | None) -> list[int]:
    n = int(model.n_features_in_)
    cols = list(range(n)) if columns is None else list(columns)
    if len(cols) != n:
        raise ParameterError(f"{len(cols)} columns for a model of {n} features")
    return cols


def _node(
    ids: dict[str, list[Any]],
    tree: int,
    node: int,
    leaf: bool,
    feature: int,
    threshold: float,
    left: int,
    right: int,
    value: float,
) -> None:
    """One node of the ensemble: a branch (x[feature] <= threshold: left) or a leaf (value)."""
    ids["nodes_treeids"].append(tree)
    ids["nodes_nodeids"].append(node)
    ids["nodes_featureids"].append(feature)
    ids["nodes_values"].append(0.0 if leaf else threshold)
    ids["nodes_modes"].append("LEAF" if leaf else "BRANCH_LEQ")
    ids["nodes_truenodeids"].append(0 if leaf else left)
    ids["nodes_falsenodeids"].append(0 if leaf else right)
    if leaf:
        ids["target_treeids"].append(tree)
        ids["target_nodeids"].append(node)
        ids["target_ids"].append(0)
        ids["target_weights"].append(value)


def _graph(ids: dict[str, list[Any]], base: float, n_features: int, kind: str) -> Any:
    from onnx import TensorProto, helper

    nodes = [
        helper.make_node(
            "TreeEnsembleRegressor",
            ["features"],
            ["decision"],
            domain="ai.onnx.ml",
            n_targets=1,
            aggregate_function="SUM",
            post_transform="NONE",
            base_values=[base],
            **ids,  # type: ignore[arg-type]
        ),
        helper.make_node("Sigmoid", ["decision"], ["p_leg"]),
        helper.make_node("Neg", ["p_leg"], ["minus_p"]),
        helper.make_node("Constant", [], ["one"], value_float=1.0),
        helper.make_node("Add", ["minus_p", "one"], ["p_other"]),
        helper.make_node("Concat", ["p_other", "p_leg"], ["probabilities"], axis=1),
    ]
    graph = helper.make_graph(
        nodes,
        f"harstream_legs_{kind}",
        [helper.make_tensor_value_info("features", TensorProto.FLOAT, [None, n_features])],
        [helper.make_tensor_value_info("probabilities", TensorProto.FLOAT, [None, 2])],
    )
    return helper.make_model(
        graph,
        opset_imports=[helper.make_opsetid("", 17), helper.make_opsetid("ai.onnx.ml", 3)],
        producer_name="harstream",
    )
