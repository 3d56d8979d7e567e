"""The compiled tree predictor gives onnxruntime's probabilities, or steps aside."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import onnx
import onnxruntime as ort
import pytest
from numpy.typing import NDArray
from onnx import TensorProto, helper
from sklearn.ensemble import RandomForestClassifier
from sklearn.linear_model import LogisticRegression
from xgboost import XGBClassifier

from legdet.config import SegmentConfig
from legdet.errors import FeatureError
from legdet.features.paper import PAPER
from legdet.features.registry import feature_set
from legdet.learn.export import save_model
from legdet.model.default import simulator_model_path
from legdet.model.file import LoadedModel, Manifest, load_model
from legdet.model.onnxproto import OnnxFile, parse_onnx
from legdet.model.trees import (
    AGREEMENT_TOLERANCE,
    CompiledTrees,
    TreeEnsemble,
    compiled_classifier,
    tree_ensemble,
)
from legdet.segment.segmenter import segment_scan
from legdet.sensors.laser import Scan


def _parsed(model: onnx.ModelProto) -> OnnxFile:
    return parse_onnx(model.SerializeToString())


def _ensemble(
    modes: list[str], post_transform: str = "LOGISTIC", ids: tuple[int, int, int] = (0, 1, 2)
) -> onnx.ModelProto:
    """Two trees over two features: tree 0 two deep, tree 1 one deep (padded when compiled).

    ``ids``: the node ids of tree 1's root and two leaves.
    """
    r, a, b = ids
    # tree 0: f0 (mode 0) 0.5 ? leaf 1.0 : (f1 (mode 1) 0.25 ? leaf 2.0 : leaf -1.0)
    # tree 1: f1 (mode 2) 0.0 ? leaf 0.5 : leaf -0.5
    node = helper.make_node(
        "TreeEnsembleClassifier",
        ["features"],
        ["label", "probabilities"],
        domain="ai.onnx.ml",
        classlabels_int64s=[0, 1],
        nodes_treeids=[0, 0, 0, 0, 0, 1, 1, 1],
        nodes_nodeids=[0, 1, 2, 3, 4, r, a, b],
        nodes_featureids=[0, 0, 1, 0, 0, 1, 0, 0],
        nodes_values=[0.5, 0.0, 0.25, 0.0, 0.0, 0.0, 0.0, 0.0],
        nodes_modes=[modes[0], "LEAF", modes[1], "LEAF", "LEAF", modes[2], "LEAF", "LEAF"],
        nodes_truenodeids=[1, 0, 3, 0, 0, a, 0, 0],
        nodes_falsenodeids=[2, 0, 4, 0, 0, b, 0, 0],
        nodes_missing_value_tracks_true=[0] * 8,
        class_treeids=[0, 0, 0, 1, 1],
        class_nodeids=[1, 3, 4, a, b],
        class_ids=[0, 0, 0, 0, 0],
        class_weights=[1.0, 2.0, -1.0, 0.5, -0.5],
        base_values=[0.1],
        post_transform=post_transform,
    )
    graph = helper.make_graph(
        [node],
        "trees",
        [helper.make_tensor_value_info("features", TensorProto.FLOAT, [None, 2])],
        [
            helper.make_tensor_value_info("label", TensorProto.INT64, [None]),
            helper.make_tensor_value_info("probabilities", TensorProto.FLOAT, [None, 2]),
        ],
    )
    opsets = [helper.make_opsetid("", 17), helper.make_opsetid("ai.onnx.ml", 3)]
    return helper.make_model(graph, opset_imports=opsets, ir_version=8)


def _onnxruntime(model: onnx.ModelProto, X: NDArray[np.float64]) -> NDArray[np.float32]:
    session = ort.InferenceSession(model.SerializeToString(), providers=["CPUExecutionProvider"])
    (proba,) = session.run(["probabilities"], {"features": X.astype(np.float32)})
    return np.asarray(proba)[:, 1]


# Values at, below and above every threshold, and the rows that run into the padding.
_EDGES = np.array([-1.0, 0.0, 0.25, 0.5, 0.75, np.nextafter(np.float32(0.5), np.float32(1.0))])
_GRID = np.array(np.meshgrid(_EDGES, _EDGES)).reshape(2, -1).T


@pytest.mark.parametrize(
    "modes",
    [
        ["BRANCH_LEQ", "BRANCH_GT", "BRANCH_GTE"],
        ["BRANCH_LT", "BRANCH_GTE", "BRANCH_GT"],
        ["BRANCH_GT", "BRANCH_LEQ", "BRANCH_LT"],
    ],
)
@pytest.mark.parametrize("post_transform", ["LOGISTIC", "NONE"])
def test_every_test_mode_matches_onnxruntime_at_the_thresholds(
    modes: list[str], post_transform: str
) -> None:
    model = _ensemble(modes, post_transform)
    trees = tree_ensemble(_parsed(model))
    assert trees is not None
    assert trees.depth == 2
    got = CompiledTrees(trees, 2).predict_proba(_GRID)
    want = np.clip(_onnxruntime(model, _GRID), 0.0, 1.0)
    np.testing.assert_allclose(got, want, atol=1e-6)


def test_a_tree_whose_root_is_not_node_0() -> None:
    model = _ensemble(["BRANCH_LT", "BRANCH_LT", "BRANCH_LT"], ids=(2, 0, 1))
    trees = tree_ensemble(_parsed(model))
    assert trees is not None
    np.testing.assert_allclose(
        CompiledTrees(trees, 2).predict_proba(_GRID), _onnxruntime(model, _GRID), atol=1e-6
    )


def test_equality_tests_and_deep_trees_are_left_to_onnxruntime(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    assert tree_ensemble(_parsed(_ensemble(["BRANCH_EQ", "BRANCH_LT", "BRANCH_LT"]))) is None
    monkeypatch.setattr("legdet.model.trees.MAX_DEPTH", 1)
    assert tree_ensemble(_parsed(_ensemble(["BRANCH_LT", "BRANCH_LT", "BRANCH_LT"]))) is None


def test_default_model_compiles_and_agrees_with_onnxruntime(lms_scans: list[Scan]) -> None:
    model = load_model(simulator_model_path())
    fast = compiled_classifier(model)
    assert isinstance(fast, CompiledTrees)
    assert fast.trees.feature.shape == (200, 63)  # 200 trees of depth 6
    X = _model_features(model, lms_scans)
    worst = np.max(np.abs(fast.predict_proba(X) - model.predict_proba(X)))
    assert worst <= AGREEMENT_TOLERANCE
    for n in (0, 1, 7, 8, 9, 23):  # around the kernel's blocks of eight rows
        rows = X[:n]
        np.testing.assert_allclose(fast.predict_proba(rows), model.predict_proba(rows), atol=1e-5)


def _model_features(model: LoadedModel, scans: list[Scan]) -> NDArray[np.float64]:
    """The model's own features of every segment of the scans."""
    features = feature_set(model.manifest.feature_set)
    return np.concatenate([features.compute(segment_scan(s, SegmentConfig())) for s in scans])


def _walk(trees: TreeEnsemble, rows: NDArray[np.float64]) -> NDArray[np.float32]:
    """The definition of the heap-order trees, one row and one tree at a time."""
    out = np.empty(len(rows), np.float32)
    n_branches = trees.threshold.shape[1]
    for i, row in enumerate(rows.astype(np.float32)):
        score = trees.base
        for t in range(trees.threshold.shape[0]):
            k = 0
            for _ in range(trees.depth):
                k = 2 * k + 1 + int(row[trees.feature[t, k]] >= trees.threshold[t, k])
            score += float(trees.leaf[t, k - n_branches])
        out[i] = 1.0 / (1.0 + np.exp(-score)) if trees.is_logistic else min(max(score, 0.0), 1.0)
    return out


def test_the_compiled_walk_equals_the_definition_exactly(lms_scans: list[Scan]) -> None:
    model = load_model(simulator_model_path())
    fast = compiled_classifier(model)
    assert isinstance(fast, CompiledTrees)
    X = _model_features(model, lms_scans)
    for n in (1, 3, 7, 8, 9, 12, 16, 20):  # around the blocks of eight rows
        np.testing.assert_array_equal(fast.predict_proba(X[:n]), _walk(fast.trees, X[:n]))


def _saved(estimator: object, tmp_path: Path, name: str) -> LoadedModel:
    rng = np.random.default_rng(0)
    X = rng.normal(size=(300, 9))
    y = (X[:, 0] + X[:, 1] ** 2 > 0.5).astype(int)
    estimator.fit(X, y)  # type: ignore[attr-defined]
    manifest = Manifest(name, "paper", 1, PAPER.columns)
    return load_model(save_model(estimator, manifest, tmp_path / name))


@pytest.mark.parametrize(
    "estimator",
    [
        RandomForestClassifier(n_estimators=5, max_depth=4, random_state=0),
        XGBClassifier(n_estimators=5, max_depth=3, base_score=0.3, n_jobs=1),
    ],
    ids=["forest", "xgboost"],
)
def test_other_tree_models_compile(estimator: object, tmp_path: Path) -> None:
    model = _saved(estimator, tmp_path, "trees")
    fast = compiled_classifier(model)
    assert isinstance(fast, CompiledTrees)
    X = np.random.default_rng(1).normal(size=(50, 9))
    np.testing.assert_allclose(fast.predict_proba(X), model.predict_proba(X), atol=1e-5)


def test_a_model_that_is_not_trees_runs_on_onnxruntime(tmp_path: Path) -> None:
    model = _saved(LogisticRegression(), tmp_path, "linear")
    assert compiled_classifier(model) is model


def test_bad_features_are_refused() -> None:
    model = load_model(simulator_model_path())
    fast = compiled_classifier(model)
    assert isinstance(fast, CompiledTrees)
    width = len(model.manifest.columns)
    with pytest.raises(FeatureError, match=rf"shape \(n, {width}\)"):
        fast.predict_proba(np.zeros((3, 4)))
    rows = np.ones((3, width))
    rows[1, 2] = np.nan
    with pytest.raises(FeatureError, match="not finite"):
        fast.predict_proba(rows)
    rows[1, 2] = 1e39  # finite in float64, not in float32
    with pytest.raises(FeatureError, match="not finite"):
        fast.predict_proba(rows)
