"""Model files: a trained classifier as one portable, self-describing ONNX file.

A model file ``NAME.legdet.onnx`` is an ONNX model (opsets up to 17, ``ai.onnx.ml`` up to 3) with
one input, ``features`` (float32, ``[None, n_features]``, columns in the manifest's order), and one
output, ``probabilities`` (float32, ``[None, 2]``, classes 0 not a leg and 1 a leg). Any ONNX
runtime can run it; nothing is unpickled, ever. Two metadata entries make it self-describing:

* ``legdet.manifest``: the :class:`Manifest` as JSON (feature set, ordered columns, threshold,
  sensor, segmentation, training data, hyper-parameters, metrics, legdet version).
* ``legdet.sha256``: SHA-256 of the model serialized without its metadata, followed by a NUL byte
  and the manifest JSON. It detects a damaged or edited file (it is a checksum, not a signature:
  whoever can edit the file can recompute it).

Every model of :mod:`legdet.learn.models` converts: scikit-learn steps through skl2onnx, XGBoost
and LightGBM through onnxmltools' converters registered with skl2onnx (its documented recipe for
pipelines holding them). ``KNeighborsClassifier`` gets a converter of its own, registered the same
way: skl2onnx 1.20's drops distance weights (onnx/sklearn-onnx#1214: the TopK distances are
negated, then clamped to 1e-6, so every neighbour weighs the same) and loops over the training
rows in an ONNX ``Scan`` (55 ms per call with 14,700 training rows, whatever the batch; ours
takes 0.2 ms for one row). These registrations change skl2onnx's converters for the whole process.

Every saved file is opened by onnxruntime before it is written; with ``check_rows`` its
probabilities must also match the pipeline's within 1e-4.
"""

from __future__ import annotations

import hashlib
import json
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field, fields
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import onnx
import onnxruntime as ort
from numpy.typing import ArrayLike, NDArray

from legdet.errors import FeatureError, LegdetError, ModelFileError
from legdet.io.atomic import atomic_write
from legdet.pipeline import legdet_version

if TYPE_CHECKING:
    from sklearn.pipeline import Pipeline

    from legdet.config import Config
    from legdet.features.table import FeatureTable
    from legdet.learn.train import FitResult

__all__ = [
    "AGREEMENT_TOLERANCE",
    "CHUNK_ROWS",
    "DIGEST_KEY",
    "FORMAT_VERSION",
    "INPUT_NAME",
    "MANIFEST_KEY",
    "OUTPUT_NAME",
    "SUFFIX",
    "TARGET_OPSET",
    "LoadedModel",
    "Manifest",
    "load_model",
    "manifest_for",
    "model_digest",
    "save_model",
]

FORMAT_VERSION = 1
"""Version of the model file layout that this legdet writes and reads."""
SUFFIX = ".legdet.onnx"
"""File name ending of a model file."""
MANIFEST_KEY = "legdet.manifest"
"""ONNX metadata key of the manifest JSON."""
DIGEST_KEY = "legdet.sha256"
"""ONNX metadata key of the checksum."""
INPUT_NAME = "features"
"""Name of the model's input tensor."""
OUTPUT_NAME = "probabilities"
"""Name of the model's output tensor."""
TARGET_OPSET: dict[str, int] = {"": 17, "ai.onnx.ml": 3}
"""ONNX opsets the converters target."""
CHUNK_ROWS = 1024
"""Rows per onnxruntime call: bounds the memory of a KNN (rows x training rows floats)."""
AGREEMENT_TOLERANCE = 1e-4
"""Largest difference of probabilities between ONNX and scikit-learn that ``check_rows`` allows."""


def _plain(value: object, what: str) -> Any:  # noqa: ANN401 - JSON data
    """Return ``value`` as plain JSON data (numpy scalars and tuples become numbers and lists)."""

    def default(obj: object) -> object:
        if isinstance(obj, np.generic | np.ndarray):
            return obj.tolist()
        msg = f"{type(obj).__name__} is not JSON data"
        raise TypeError(msg)

    try:
        return json.loads(json.dumps(value, allow_nan=False, default=default))
    except (TypeError, ValueError) as err:
        msg = f"manifest: {what} must be JSON data (finite numbers, no objects): {err}"
        raise ModelFileError(msg) from err


@dataclass(frozen=True)
class Manifest:
    """What a model file says about its classifier.

    The dict fields hold plain JSON data (normalised on construction: tuples become lists, numpy
    scalars numbers), so a manifest read back from a file equals the one that was saved. Treat
    them as read-only.

    Attributes:
        model_name: Name of the model in the zoo (``xgboost``) or another short name.
        feature_set: Name of the feature set the classifier was trained on.
        feature_set_version: Version of that feature set.
        columns: Feature columns, in the order the classifier takes them.
        threshold: Probability at or above which a segment is a leg.
        sensor: Sensor the training data came from (``sick_lms200``), None if unknown.
        segmentation: The segmentation settings of the training data (``SegmentConfig`` fields).
        training: Summary of the training data (rows, legs, not_legs, seed, split, sources).
        hyper_parameters: The chosen hyper-parameters (pipeline step parameters).
        metrics: Test scores.
        legdet_version: Version of legdet that wrote the file.
        format_version: Version of the file layout (:data:`FORMAT_VERSION`).

    Raises:
        ModelFileError: If a field is invalid (empty name, repeated column, threshold outside
            [0, 1], a dict that is not JSON data, another format version).
    """

    model_name: str
    feature_set: str
    feature_set_version: int
    columns: tuple[str, ...]
    threshold: float = 0.5
    sensor: str | None = None
    segmentation: dict[str, Any] = field(default_factory=dict)
    training: dict[str, Any] = field(default_factory=dict)
    hyper_parameters: dict[str, Any] = field(default_factory=dict)
    metrics: dict[str, Any] = field(default_factory=dict)
    legdet_version: str = field(default_factory=legdet_version)
    format_version: int = FORMAT_VERSION

    def __post_init__(self) -> None:
        for name in ("model_name", "feature_set", "legdet_version"):
            if not isinstance(getattr(self, name), str) or not getattr(self, name):
                msg = f"manifest: {name} must be a non-empty string, got {getattr(self, name)!r}"
                raise ModelFileError(msg)
        for name in ("feature_set_version", "format_version"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                msg = f"manifest: {name} must be a non-negative integer, got {value!r}"
                raise ModelFileError(msg)
        if self.format_version != FORMAT_VERSION:
            msg = f"manifest: format_version {self.format_version}; expected {FORMAT_VERSION}"
            raise ModelFileError(msg)
        columns = tuple(self.columns)
        if not columns or not all(isinstance(c, str) and c for c in columns):
            msg = f"manifest: columns must be non-empty strings, got {self.columns!r}"
            raise ModelFileError(msg)
        if len(set(columns)) != len(columns):
            msg = f"manifest: columns repeat a name: {columns}"
            raise ModelFileError(msg)
        object.__setattr__(self, "columns", columns)
        threshold = self.threshold
        if (
            isinstance(threshold, bool)
            or not isinstance(threshold, int | float)
            or not 0.0 <= threshold <= 1.0
        ):
            msg = f"manifest: threshold must be a number in [0, 1], got {threshold!r}"
            raise ModelFileError(msg)
        object.__setattr__(self, "threshold", float(threshold))
        if self.sensor is not None and (not isinstance(self.sensor, str) or not self.sensor):
            msg = f"manifest: sensor must be a non-empty string or None, got {self.sensor!r}"
            raise ModelFileError(msg)
        for name in ("segmentation", "training", "hyper_parameters", "metrics"):
            value = getattr(self, name)
            if not isinstance(value, Mapping):
                msg = f"manifest: {name} must be a dict, got {type(value).__name__}"
                raise ModelFileError(msg)
            object.__setattr__(self, name, _plain(dict(value), name))

    def to_json(self) -> str:
        """Return the manifest as JSON text (sorted keys, indented)."""
        return json.dumps(asdict(self), indent=1, sort_keys=True, allow_nan=False)

    @classmethod
    def from_json(cls, text: str) -> Manifest:
        """Read a manifest from JSON text.

        Args:
            text: JSON object with exactly the fields of :class:`Manifest`.

        Returns:
            The manifest.

        Raises:
            ModelFileError: If the text is not JSON, a field is missing or unknown, or a value
                is invalid.
        """
        try:
            data = json.loads(text)
        except ValueError as err:
            msg = f"manifest: not valid JSON: {err}"
            raise ModelFileError(msg) from err
        if not isinstance(data, dict):
            msg = f"manifest: expected a JSON object, got {type(data).__name__}"
            raise ModelFileError(msg)
        known = {f.name for f in fields(cls)}
        if unknown := sorted(set(data) - known):
            msg = f"manifest: unknown fields {', '.join(unknown)}"
            raise ModelFileError(msg)
        if missing := sorted(known - set(data)):
            msg = f"manifest: missing fields {', '.join(missing)}"
            raise ModelFileError(msg)
        if not isinstance(data["columns"], list):
            msg = f"manifest: columns must be a list, got {data['columns']!r}"
            raise ModelFileError(msg)
        return cls(**data)


def model_digest(model: onnx.ModelProto, manifest_json: str) -> str:
    """Return the checksum of a model file: SHA-256 of the model, a NUL byte and the manifest.

    Args:
        model: The ONNX model; its metadata is left out of the hash.
        manifest_json: The manifest as JSON text.

    Returns:
        The hex digest stored under :data:`DIGEST_KEY`.
    """
    bare = onnx.ModelProto()
    bare.CopyFrom(model)
    del bare.metadata_props[:]
    digest = hashlib.sha256(bare.SerializeToString(deterministic=True))
    digest.update(b"\0")
    digest.update(manifest_json.encode("utf-8"))
    return digest.hexdigest()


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


def _session(data: bytes) -> ort.InferenceSession:
    options = ort.SessionOptions()
    options.intra_op_num_threads = 1
    options.inter_op_num_threads = 1
    options.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    options.log_severity_level = 3
    return ort.InferenceSession(data, options, providers=["CPUExecutionProvider"])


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
    onnx.helper.set_model_props(
        model, {MANIFEST_KEY: manifest_json, DIGEST_KEY: model_digest(model, manifest_json)}
    )
    data = model.SerializeToString()
    session = _open(path, data, len(manifest.columns))
    if check_rows is not None:
        rows = np.asarray(check_rows)
        got = LoadedModel(path, manifest, session).predict_proba(rows)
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


class LoadedModel:
    """A model file ready to classify: its manifest and a single-threaded onnxruntime session.

    Attributes:
        path: The file it was read from.
        manifest: Its manifest.
    """

    def __init__(self, path: Path, manifest: Manifest, session: ort.InferenceSession) -> None:
        self.path = path
        self.manifest = manifest
        self._session = session

    @property
    def n_features(self) -> int:
        """Number of feature columns the model takes."""
        return len(self.manifest.columns)

    def __repr__(self) -> str:
        m = self.manifest
        return f"LoadedModel({str(self.path)!r}, {m.model_name}, {m.feature_set} {m.columns})"

    def predict_proba(self, X: ArrayLike) -> NDArray[np.float32]:
        """Return the probability that each row is a leg.

        Args:
            X: Features, shape (n, n_features), columns in the manifest's order; any floating
                dtype (computed in float32).

        Returns:
            Probability of class 1 (a leg) per row, shape (n,), float32 in [0, 1].

        Raises:
            FeatureError: If X is not a floating-point matrix of n_features columns, or holds a
                value that is not finite (also after the cast to float32).
            ModelFileError: If onnxruntime fails.
        """
        X = np.asarray(X)
        where = str(self.path)
        if X.dtype.kind != "f":
            msg = f"{where}: features must be floating point, got dtype {X.dtype}"
            raise FeatureError(msg)
        if X.ndim != 2 or X.shape[1] != self.n_features:
            msg = (
                f"{where}: features must have shape (n, {self.n_features}) for columns "
                f"{', '.join(self.manifest.columns)}; got shape {X.shape}"
            )
            raise FeatureError(msg)
        with np.errstate(over="ignore"):  # reported below as not finite
            X32 = np.ascontiguousarray(X, dtype=np.float32)
        finite = np.isfinite(X32)
        if not finite.all():
            rows, cols = np.nonzero(~finite)
            msg = (
                f"{where}: feature {self.manifest.columns[cols[0]]} of row {rows[0]} is "
                f"{X32[rows[0], cols[0]]} in float32 ({rows.size} values not finite)"
            )
            raise FeatureError(msg)
        if X32.shape[0] == 0:
            return np.zeros(0, np.float32)
        out = np.empty(X32.shape[0], np.float32)
        for start in range(0, X32.shape[0], CHUNK_ROWS):
            batch = X32[start : start + CHUNK_ROWS]
            try:
                (proba,) = self._session.run([OUTPUT_NAME], {INPUT_NAME: batch})
            except Exception as err:
                msg = f"{where}: onnxruntime failed on rows from {start}: {err}"
                raise ModelFileError(msg) from err
            out[start : start + len(batch)] = np.asarray(proba)[:, 1]
        return np.clip(out, 0.0, 1.0)

    def predict(self, X: ArrayLike) -> NDArray[np.int8]:
        """Return 1 (leg) where the probability reaches the manifest's threshold, else 0.

        Args:
            X: Features, as for :meth:`predict_proba`.

        Returns:
            Labels per row, shape (n,).

        Raises:
            FeatureError: As :meth:`predict_proba`.
        """
        return (self.predict_proba(X) >= self.manifest.threshold).astype(np.int8)


def _read(path: Path) -> tuple[Manifest, bytes]:
    """Read and verify a model file: its ONNX bytes parse, the manifest and checksum hold."""
    try:
        data = path.read_bytes()
    except OSError as err:
        msg = f"{path}: cannot read the model file: {err.strerror or err}"
        raise ModelFileError(msg) from err
    try:
        model = onnx.load_model_from_string(data)
    except Exception as err:
        msg = f"{path}: not a readable ONNX model (truncated or another kind of file): {err}"
        raise ModelFileError(msg) from err
    meta = {p.key: p.value for p in model.metadata_props}
    if MANIFEST_KEY not in meta:
        msg = (
            f"{path}: not a legdet model file: no {MANIFEST_KEY!r} metadata (an ONNX model "
            "written by something else, or a truncated file)"
        )
        raise ModelFileError(msg)
    text = meta[MANIFEST_KEY]
    try:
        version = json.loads(text).get("format_version")
    except (ValueError, AttributeError) as err:
        msg = f"{path}: the manifest is not a JSON object: {err}"
        raise ModelFileError(msg) from err
    if version != FORMAT_VERSION:
        msg = (
            f"{path}: model file format version {version!r}; legdet {legdet_version()} reads "
            f"version {FORMAT_VERSION}"
        )
        raise ModelFileError(msg)
    stored = meta.get(DIGEST_KEY)
    actual = model_digest(model, text)
    if stored != actual:
        seen = "missing" if stored is None else f"{stored[:12]}..."
        msg = (
            f"{path}: checksum mismatch: the model or its manifest changed after saving "
            f"({DIGEST_KEY} {seen}, content {actual[:12]}...)"
        )
        raise ModelFileError(msg)
    try:
        manifest = Manifest.from_json(text)
    except ModelFileError as err:
        msg = f"{path}: {err}"
        raise ModelFileError(msg) from err
    return manifest, data


def _open(path: Path, data: bytes, n_features: int) -> ort.InferenceSession:
    """Open a session on a model and check its input and output names, types and shapes."""
    try:
        session = _session(data)
    except Exception as err:
        msg = f"{path}: onnxruntime cannot load the model: {err}"
        raise ModelFileError(msg) from err
    inputs = [(i.name, i.type, list(i.shape)) for i in session.get_inputs()]
    outputs = {o.name: (o.type, list(o.shape)) for o in session.get_outputs()}
    want = (INPUT_NAME, "tensor(float)", [n_features])
    if len(inputs) != 1 or (inputs[0][0], inputs[0][1], inputs[0][2][-1:]) != want:
        msg = (
            f"{path}: the model's inputs are {inputs}; expected one float tensor "
            f"{INPUT_NAME!r} of shape [n, {n_features}]"
        )
        raise ModelFileError(msg)
    out = outputs.get(OUTPUT_NAME)
    if out is None or out[0] != "tensor(float)" or out[1][-1:] != [2]:
        msg = (
            f"{path}: the model's outputs are {outputs}; expected a float tensor "
            f"{OUTPUT_NAME!r} of shape [n, 2]"
        )
        raise ModelFileError(msg)
    return session


def _check_fit(
    path: Path,
    manifest: Manifest,
    feature_set: str | None,
    columns: Sequence[str] | None,
    sensor: str | None,
) -> None:
    """Refuse, naming the mismatch, where the data's features or sensor differ from training."""
    m = manifest
    if feature_set is not None and feature_set != m.feature_set:
        msg = (
            f"{path}: trained on feature set {m.feature_set!r} ({len(m.columns)} columns), "
            f"got {feature_set!r}"
        )
        raise ModelFileError(msg)
    if columns is not None:
        got = tuple(columns)
        if len(got) != len(m.columns):
            msg = (
                f"{path}: trained on {len(m.columns)} columns ({', '.join(m.columns)}), got "
                f"{len(got)} ({', '.join(got)})"
            )
            raise ModelFileError(msg)
        for i, (want, have) in enumerate(zip(m.columns, got, strict=True)):
            if want != have:
                msg = (
                    f"{path}: columns differ first at position {i}: the model takes {want!r}, "
                    f"got {have!r} (model columns: {', '.join(m.columns)})"
                )
                raise ModelFileError(msg)
    if sensor is not None and m.sensor is not None and sensor != m.sensor:
        msg = f"{path}: trained on sensor {m.sensor!r}, got {sensor!r}"
        raise ModelFileError(msg)


def load_model(
    path: Path | str,
    *,
    feature_set: str | None = None,
    columns: Sequence[str] | None = None,
    sensor: str | None = None,
) -> LoadedModel:
    """Read a model file, verify it and check that it fits the data it will classify.

    Args:
        path: A ``.legdet.onnx`` file written by :func:`save_model`.
        feature_set: Name of the data's feature set; must be the one trained on.
        columns: The data's feature columns; must be the trained ones, in the same order.
        sensor: The data's sensor; must be the one trained on where the manifest names one.

    Returns:
        The model, ready to classify.

    Raises:
        ModelFileError: If the file cannot be read, is not an ONNX model (truncated, random
            bytes), carries no legdet manifest, has another format version, fails its checksum,
            cannot be run by onnxruntime, or does not fit the feature set, columns or sensor
            given (the message names the file and the mismatch).
    """
    path = Path(path)
    manifest, data = _read(path)
    session = _open(path, data, len(manifest.columns))
    _check_fit(path, manifest, feature_set, columns, sensor)
    return LoadedModel(path, manifest, session)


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
