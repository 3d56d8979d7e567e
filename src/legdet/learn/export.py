"""Writing model files: a fitted scikit-learn pipeline converted to a legdet ONNX model file.

Every model of :mod:`legdet.learn.models` converts: scikit-learn steps through skl2onnx, XGBoost
and LightGBM through onnxmltools' converters registered with skl2onnx (its documented recipe for
pipelines holding them). ``KNeighborsClassifier`` gets a converter of its own, registered the same
way: skl2onnx 1.20's drops distance weights (onnx/sklearn-onnx#1214: the TopK distances are
negated, then clamped to 1e-6, so every neighbour weighs the same) and loops over the training
rows in an ONNX ``Scan`` (55 ms per call with 14,700 training rows, whatever the batch; ours
takes 0.2 ms for one row). These registrations change skl2onnx's converters for the whole process.

Every saved file is opened by onnxruntime before it is written; with ``check_rows`` its
probabilities must also match the pipeline's within 1e-4. The file format and its reader are in
:mod:`legdet.model.file`.
"""

from __future__ import annotations

import json
import warnings
from collections.abc import Mapping
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import onnx
from numpy.typing import ArrayLike, NDArray

from legdet.errors import LegdetError, ModelFileError
from legdet.io.atomic import atomic_write
from legdet.model.file import (
    AGREEMENT_TOLERANCE,
    DIGEST_KEY,
    INPUT_NAME,
    MANIFEST_KEY,
    OUTPUT_NAME,
    SUFFIX,
    TARGET_OPSET,
    LoadedModel,
    Manifest,
    model_digest,
    open_session,
)
from legdet.model.onnxproto import parse_onnx

if TYPE_CHECKING:
    from sklearn.pipeline import Pipeline

    from legdet.config import Config
    from legdet.features.table import FeatureTable
    from legdet.learn.train import FitResult

__all__ = ["manifest_for", "save_model"]


@cache
def _register_converters() -> None:
    """Teach skl2onnx XGBoost and LightGBM (onnxmltools' converters) and a faster, correct KNN."""
    from lightgbm import LGBMClassifier  # noqa: PLC0415
    from onnxmltools.convert.lightgbm.operator_converters.LightGbm import (  # noqa: PLC0415
        convert_lightgbm,
    )
    from onnxmltools.convert.xgboost.operator_converters.XGBoost import (  # noqa: PLC0415
        convert_xgboost,
    )
    from skl2onnx import update_registered_converter  # noqa: PLC0415
    from skl2onnx.common.shape_calculator import (  # noqa: PLC0415
        calculate_linear_classifier_output_shapes,
    )
    from sklearn.neighbors import KNeighborsClassifier  # noqa: PLC0415
    from xgboost import XGBClassifier  # noqa: PLC0415

    options = {"nocl": [True, False], "zipmap": [True, False, "columns"]}
    for model, alias, converter in (
        (XGBClassifier, "XGBoostXGBClassifier", convert_xgboost),
        (LGBMClassifier, "LightGbmLGBMClassifier", convert_lightgbm),
        (KNeighborsClassifier, "SklearnKNeighborsClassifier", _convert_knn),
    ):
        update_registered_converter(
            model, alias, calculate_linear_classifier_output_shapes, converter, options=options
        )


def _convert_knn(scope: Any, operator: Any, container: Any) -> None:  # noqa: ANN401 - skl2onnx API
    """Convert a ``KNeighborsClassifier`` (a skl2onnx converter): brute force, Minkowski p.

    skl2onnx's own converter loops over the training rows in an ONNX ``Scan`` (about 55 ms per
    call with 15,000 rows, whatever the batch) and drops distance weights (onnx/sklearn-onnx#1214).
    This one computes all distances at once, one feature column at a time (memory n x rows), and
    weighs as scikit-learn does: ``1 / distance``, or only the exact matches where a distance is 0.
    It reads the training rows from the estimator's ``_fit_X`` and ``_y``, as skl2onnx does: they
    have no public name.
    """
    from onnx import TensorProto  # noqa: PLC0415

    knn = operator.raw_operator
    metric_p = {"manhattan": 1.0, "cityblock": 1.0, "l1": 1.0, "euclidean": 2.0, "l2": 2.0}
    p = float(knn.p) if knn.metric == "minkowski" else metric_p.get(knn.metric)
    if p is None or knn.metric_params or knn.weights not in ("uniform", "distance"):
        msg = f"KNN with metric {knn.metric!r} and weights {knn.weights!r} is not supported"
        raise NotImplementedError(msg)
    classes = np.asarray(knn.classes_)
    if classes.dtype.kind not in "iub":
        msg = f"KNN classes must be integers, got {classes.dtype}"
        raise NotImplementedError(msg)
    train = np.asarray(knn._fit_X, np.float32)
    codes = np.asarray(knn._y, np.int64)
    n_rows, n_cols = train.shape

    def var(base: str) -> str:
        return str(scope.get_unique_variable_name(base))

    def const(base: str, value: NDArray[Any]) -> str:
        name = var(base)
        kind = TensorProto.FLOAT if value.dtype.kind == "f" else TensorProto.INT64
        container.add_initializer(name, kind, list(value.shape), value.ravel().tolist())
        return name

    def node(op: str, inputs: list[str], base: str, **attrs: object) -> str:
        out = var(base)
        container.add_node(op, inputs, [out], name=scope.get_unique_operator_name(op), **attrs)
        return out

    columns = [var("column") for _ in range(n_cols)]
    container.add_node(
        "Split",
        [operator.inputs[0].full_name],
        columns,
        name=scope.get_unique_operator_name("Split"),
        axis=1,
    )
    total = ""
    for j, column in enumerate(columns):
        diff = node("Sub", [column, const("train", train[:, j].reshape(1, n_rows))], "diff")
        if p == 1.0:
            term = node("Abs", [diff], "term")
        elif p == 2.0:
            term = node("Mul", [diff, diff], "term")
        else:
            term = node(
                "Pow", [node("Abs", [diff], "abs"), const("p", np.array(p, np.float32))], "term"
            )
        total = term if j == 0 else node("Add", [total, term], "total")
    if p == 2.0:
        total = node("Sqrt", [total], "dist")
    elif p != 1.0:
        total = node("Pow", [total, const("inv_p", np.array(1.0 / p, np.float32))], "dist")
    dist, index = var("top_dist"), var("top_index")
    k = const("k", np.array([knn.n_neighbors], np.int64))
    container.add_node(
        "TopK",
        [total, k],
        [dist, index],
        name=scope.get_unique_operator_name("TopK"),
        axis=1,
        largest=0,
        sorted=1,
    )
    code = node("Gather", [const("codes", codes), index], "code")
    depth = const("depth", np.array([classes.size], np.int64))
    votes = node(
        "OneHot", [code, depth, const("onoff", np.array([0.0, 1.0], np.float32))], "vote", axis=-1
    )
    if knn.weights == "distance":
        exact = node(
            "Cast",
            [node("Equal", [dist, const("zero", np.array(0.0, np.float32))], "eq")],
            "exact",
            to=TensorProto.FLOAT,
        )
        any_exact = node(
            "Cast",
            [node("ReduceMax", [exact], "any", axes=[1], keepdims=1)],
            "any_exact",
            to=TensorProto.BOOL,
        )
        weight = node("Where", [any_exact, exact, node("Reciprocal", [dist], "inv")], "weight")
        weight = node("Unsqueeze", [weight, const("axis2", np.array([2], np.int64))], "weight3")
        votes = node("Mul", [votes, weight], "weighted")
    axis1 = const("axis1", np.array([1], np.int64))
    per_class = node("ReduceSum", [votes, axis1], "per_class", keepdims=0)
    norm = node("ReduceSum", [per_class, axis1], "norm", keepdims=1)
    container.add_node(
        "Div",
        [per_class, norm],
        [operator.outputs[1].full_name],
        name=scope.get_unique_operator_name("Div"),
    )
    best = node("ArgMax", [operator.outputs[1].full_name], "best", axis=1, keepdims=0)
    container.add_node(
        "Gather",
        [const("classes", classes.astype(np.int64)), best],
        [operator.outputs[0].full_name],
        name=scope.get_unique_operator_name("Gather"),
    )


def _to_onnx(pipeline: Pipeline, n_features: int) -> onnx.ModelProto:
    """Convert a fitted classifier pipeline to ONNX with the model file's input and output."""
    from skl2onnx import convert_sklearn  # noqa: PLC0415
    from skl2onnx.common.data_types import FloatTensorType  # noqa: PLC0415
    from sklearn.pipeline import Pipeline  # noqa: PLC0415

    _register_converters()
    final = pipeline.steps[-1][1] if isinstance(pipeline, Pipeline) else pipeline
    with warnings.catch_warnings():
        # skl2onnx reads SVC.probA_/probB_, deprecated with SVC(probability=True); unused here.
        warnings.filterwarnings("ignore", r"Attribute `prob[AB]_` was deprecated", FutureWarning)
        model = convert_sklearn(
            pipeline,
            initial_types=[(INPUT_NAME, FloatTensorType([None, n_features]))],
            target_opset=TARGET_OPSET,
            options={id(final): {"zipmap": False}},
        )
    # Keep only the probabilities: the label output ignores the manifest's threshold.
    outputs = [o for o in model.graph.output if o.name == OUTPUT_NAME]
    del model.graph.output[:]
    model.graph.output.extend(outputs)
    # Some converters import the same opset twice.
    opsets = {(o.domain, o.version) for o in model.opset_import}
    del model.opset_import[:]
    for domain, version in sorted(opsets):
        model.opset_import.append(onnx.helper.make_opsetid(domain, version))
    model.doc_string = "legdet leg classifier; manifest in metadata 'legdet.manifest'"
    # skl2onnx names the graph with a random UUID; a fixed name keeps rebuilt files identical.
    model.graph.name = "legdet_classifier"
    onnx.checker.check_model(model)
    return model  # type: ignore[no-any-return]


def _check_pipeline(pipeline: Pipeline, manifest: Manifest, where: str) -> None:
    from sklearn.exceptions import NotFittedError  # noqa: PLC0415
    from sklearn.utils.validation import check_is_fitted  # noqa: PLC0415

    try:
        check_is_fitted(pipeline)
    except NotFittedError as err:
        msg = f"{where}: the classifier is not fitted"
        raise ModelFileError(msg) from err
    n_in = getattr(pipeline, "n_features_in_", None)
    if n_in != len(manifest.columns):
        msg = (
            f"{where}: the classifier takes {n_in} features, the manifest names "
            f"{len(manifest.columns)} columns ({', '.join(manifest.columns)})"
        )
        raise ModelFileError(msg)
    classes = [int(c) for c in getattr(pipeline, "classes_", [])]
    if classes != [0, 1]:
        msg = f"{where}: classes must be [0, 1] (not a leg, leg), got {classes}"
        raise ModelFileError(msg)


def save_model(
    pipeline: Pipeline,
    manifest: Manifest,
    path: Path | str,
    *,
    check_rows: ArrayLike | None = None,
) -> Path:
    """Write a fitted classifier and its manifest as one ONNX model file, atomically.

    Args:
        pipeline: A fitted binary classifier (a pipeline of the zoo), classes 0 and 1, taking
            the manifest's columns.
        manifest: What to record about it.
        path: Target path; ``.legdet.onnx`` is appended if the name does not end with it.
        check_rows: Feature rows (n, n_features) on which the ONNX model must give the
            pipeline's probabilities within :data:`AGREEMENT_TOLERANCE`, or nothing is written.

    Returns:
        The path written.

    Raises:
        ModelFileError: If the classifier is not fitted, does not fit the manifest, cannot be
            converted, disagrees with its ONNX form on ``check_rows``, or the file cannot be
            written.
    """
    path = Path(path)
    if not path.name.endswith(SUFFIX):
        path = path.with_name(path.name + SUFFIX)
    _check_pipeline(pipeline, manifest, str(path))
    try:
        model = _to_onnx(pipeline, len(manifest.columns))
    except Exception as err:
        msg = f"{path}: cannot convert {type(pipeline).__name__} to ONNX: {err}"
        raise ModelFileError(msg) from err
    manifest_json = manifest.to_json()
    digest = model_digest(model.SerializeToString(), manifest_json)
    onnx.helper.set_model_props(model, {MANIFEST_KEY: manifest_json, DIGEST_KEY: digest})
    data = model.SerializeToString()
    session = open_session(path, data, len(manifest.columns))
    if check_rows is not None:
        rows = np.asarray(check_rows)
        got = LoadedModel(path, manifest, parse_onnx(data), data, session).predict_proba(rows)
        want = pipeline.predict_proba(rows)[:, 1]
        worst = float(np.max(np.abs(got - want), initial=0.0))
        if worst > AGREEMENT_TOLERANCE:
            msg = (
                f"{path}: the ONNX model disagrees with the classifier by up to {worst:.2g} "
                f"(allowed {AGREEMENT_TOLERANCE:g}) on {len(rows)} rows; not saved"
            )
            raise ModelFileError(msg)
    try:
        with atomic_write(path) as tmp:
            tmp.write_bytes(data)
    except LegdetError:
        raise
    except OSError as err:
        msg = f"{path}: cannot write the model file: {err.strerror or err}"
        raise ModelFileError(msg) from err
    return path


def manifest_for(
    fit: FitResult,
    table: FeatureTable,
    config: Config,
    split: object,
    metrics: object,
    seed: int,
    *,
    threshold: float = 0.5,
) -> Manifest:
    """Describe a model trained by :func:`legdet.learn.train.fit_model` on a feature table.

    Args:
        fit: The fitted model and its chosen hyper-parameters.
        table: The labelled feature table the split was made from.
        config: The configuration of the run; its segmentation is recorded unless the table's
            metadata holds the one its features were extracted with.
        split: The :class:`~legdet.learn.datasets.Split` trained and tested on.
        metrics: Test scores: a :class:`~legdet.learn.evaluate.Metrics` or a dict.
        seed: Seed of the run.
        threshold: Probability at or above which a segment is a leg.

    Returns:
        The manifest.
    """
    from legdet.features.registry import feature_set as lookup  # noqa: PLC0415

    meta = table.metadata
    try:
        segmentation = json.loads(meta["config"])["segment"]
    except (KeyError, TypeError, ValueError):
        segmentation = config.segment.model_dump(mode="json")
    version = meta.get("feature_set_version")
    train = getattr(split, "train", table)
    labels = np.asarray(train.label)
    scores = dict(metrics) if isinstance(metrics, Mapping) else getattr(metrics, "as_dict")()  # noqa: B009
    return Manifest(
        model_name=fit.name,
        feature_set=table.feature_set,
        feature_set_version=int(version) if version else lookup(table.feature_set).version,
        columns=tuple(table.columns),
        threshold=threshold,
        sensor=meta.get("sensor") or None,
        segmentation=segmentation,
        training={
            "rows": int(labels.size),
            "legs": int(np.count_nonzero(labels == 1)),
            "not_legs": int(np.count_nonzero(labels == 0)),
            "seed": seed,
            "split": getattr(split, "kind", None),
            "split_seed": getattr(split, "seed", None),
            "is_balanced": getattr(split, "is_balanced", None),
            "test_rows": getattr(getattr(split, "test", None), "n_rows", None),
            "sources": sorted({str(s) for s in np.unique(train.source)}),
            "recordings": sorted({str(r) for r in np.unique(train.recording)}),
            "search_rows": fit.search_rows,
            "grid_size": fit.grid_size,
            "cv_f1": fit.cv_f1,
            "seconds": fit.seconds,
        },
        hyper_parameters=dict(fit.best_params),
        metrics=scores,
    )
