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

This module reads and verifies model files and runs them (the runtime side, no training library);
:mod:`legdet.learn.export` writes them from fitted scikit-learn pipelines.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from legdet.errors import FeatureError, ModelFileError
from legdet.model.cache import has_trees
from legdet.model.onnxproto import METADATA_FIELD, OnnxFile, parse_onnx, without_field
from legdet.version import legdet_version

if TYPE_CHECKING:
    import onnxruntime as ort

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
    "model_digest",
    "open_session",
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


_OPTIONAL_FIELDS = frozenset({"thresholds_by_step", "history_features", "history_speed"})
"""Manifest fields a file may lack (written before they existed): they take their defaults."""


def _steps(value: object) -> tuple[tuple[float, float], ...]:
    """Check and normalise ``thresholds_by_step``: (step > 0 degrees, threshold in [0, 1])."""

    def number(x: object) -> bool:
        return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)

    if not isinstance(value, list | tuple):
        msg = f"manifest: thresholds_by_step must be a list of [step, threshold], got {value!r}"
        raise ModelFileError(msg)
    pairs = []
    for pair in value:
        if (
            not isinstance(pair, list | tuple)
            or len(pair) != 2
            or not all(number(x) for x in pair)
            or pair[0] <= 0
            or not 0.0 <= pair[1] <= 1.0
        ):
            msg = (
                "manifest: thresholds_by_step: each entry must be [angle step > 0 degrees, "
                f"threshold in [0, 1]], got {pair!r}"
            )
            raise ModelFileError(msg)
        pairs.append((float(pair[0]), float(pair[1])))
    if any(b[0] <= a[0] for a, b in itertools.pairwise(pairs)):
        msg = f"manifest: thresholds_by_step: steps must rise, got {[p[0] for p in pairs]}"
        raise ModelFileError(msg)
    return tuple(pairs)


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
        thresholds_by_step: The threshold for scanners coarser than the training data's:
            (angle step in degrees, threshold) pairs, steps rising, the first the training
            data's own (at ``threshold``). Empty: ``threshold`` at every resolution. A file
            written before this field existed reads as empty.
        history_features: Scans the model's history columns average each feature over
            (:mod:`legdet.detect.history`: ``columns`` are the feature set's, then their
            ``history_`` columns); 0: one scan's features only. A file written before this field
            existed reads as 0.
        history_speed: Scans the model's last column, the segment's speed
            (:data:`legdet.detect.history.SPEED_COLUMN`), is measured over; 0: no such column.
            A file written before this field existed reads as 0.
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
    thresholds_by_step: tuple[tuple[float, float], ...] = ()
    history_features: int = 0
    history_speed: int = 0
    legdet_version: str = field(default_factory=legdet_version)
    format_version: int = FORMAT_VERSION

    def __post_init__(self) -> None:
        for name in ("model_name", "feature_set", "legdet_version"):
            if not isinstance(getattr(self, name), str) or not getattr(self, name):
                msg = f"manifest: {name} must be a non-empty string, got {getattr(self, name)!r}"
                raise ModelFileError(msg)
        for name in ("feature_set_version", "format_version", "history_features", "history_speed"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                msg = f"manifest: {name} must be a non-negative integer, got {value!r}"
                raise ModelFileError(msg)
        if self.format_version != FORMAT_VERSION:
            msg = f"manifest: format_version {self.format_version}; expected {FORMAT_VERSION}"
            raise ModelFileError(msg)
        for name in ("history_features", "history_speed"):
            if getattr(self, name) == 1:
                msg = f"manifest: {name} must be 0 (none) or at least 2 scans, got 1"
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
        object.__setattr__(self, "thresholds_by_step", _steps(self.thresholds_by_step))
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
        if missing := sorted(known - set(data) - _OPTIONAL_FIELDS):
            msg = f"manifest: missing fields {', '.join(missing)}"
            raise ModelFileError(msg)
        if not isinstance(data["columns"], list):
            msg = f"manifest: columns must be a list, got {data['columns']!r}"
            raise ModelFileError(msg)
        return cls(**data)


def model_digest(data: bytes, manifest_json: str) -> str:
    """Return the checksum of a model file: SHA-256 of the model, a NUL byte and the manifest.

    Args:
        data: The serialized ONNX model (``ModelProto.SerializeToString()``, or a file's bytes);
            its metadata records are left out of the hash.
        manifest_json: The manifest as JSON text.

    Returns:
        The hex digest stored under :data:`DIGEST_KEY`.

    Raises:
        ValueError: If ``data`` is not a serialized protobuf message.
    """
    digest = hashlib.sha256(without_field(data, METADATA_FIELD))
    digest.update(b"\0")
    digest.update(manifest_json.encode("utf-8"))
    return digest.hexdigest()


def _session(data: bytes) -> ort.InferenceSession:
    import onnxruntime as ort  # noqa: PLC0415 - half a second, paid only where it runs a model

    options = ort.SessionOptions()
    options.intra_op_num_threads = 1
    options.inter_op_num_threads = 1
    options.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    options.log_severity_level = 3
    return ort.InferenceSession(data, options, providers=["CPUExecutionProvider"])


class LoadedModel:
    """A model file ready to classify: its manifest and a single-threaded onnxruntime session.

    The session is opened by :func:`load_model` (which so checks that onnxruntime runs the file),
    except for a file whose compiled trees are in the cache (:mod:`legdet.model.cache`: the same
    bytes passed that check before); then it is opened on the first :meth:`predict_proba`.

    Attributes:
        path: The file it was read from.
        manifest: Its manifest.
        onnx: What legdet reads of the file (metadata, graph nodes), parsed once.
        sha256: SHA-256 (hex) of the file's bytes.
    """

    def __init__(
        self,
        path: Path,
        manifest: Manifest,
        onnx: OnnxFile,
        data: bytes,
        session: ort.InferenceSession | None = None,
    ) -> None:
        self.path = path
        self.manifest = manifest
        self.onnx = onnx
        self.sha256 = hashlib.sha256(data).hexdigest()
        self._data = data
        self._opened = session

    def session(self) -> ort.InferenceSession:
        """Return the file's onnxruntime session, opened on first use.

        Raises:
            ModelFileError: If onnxruntime cannot run the file (see :func:`open_session`).
        """
        if self._opened is None:
            self._opened = open_session(self.path, self._data, self.n_features)
        return self._opened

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
                (proba,) = self.session().run([OUTPUT_NAME], {INPUT_NAME: batch})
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


def _read(path: Path) -> tuple[Manifest, bytes, OnnxFile]:
    """Read and verify a model file: its ONNX bytes parse, the manifest and checksum hold."""
    try:
        data = path.read_bytes()
    except OSError as err:
        msg = f"{path}: cannot read the model file: {err.strerror or err}"
        raise ModelFileError(msg) from err
    try:
        model = parse_onnx(data)
    except ValueError as err:
        msg = f"{path}: not a readable ONNX model (truncated or another kind of file): {err}"
        raise ModelFileError(msg) from err
    if model.external:
        msg = (
            f"{path}: the model refers to external data ({', '.join(model.external[:3])}); a "
            "legdet model file holds everything itself, and nothing outside it is read"
        )
        raise ModelFileError(msg)
    meta = model.metadata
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
    actual = model_digest(data, text)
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
    return manifest, data, model


def open_session(path: Path, data: bytes, n_features: int) -> ort.InferenceSession:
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
    manifest, data, parsed = _read(path)
    model = LoadedModel(path, manifest, parsed, data)
    if not has_trees(model.sha256):
        model.session()  # opened now: onnxruntime must run a file not seen before
    _check_fit(path, manifest, feature_set, columns, sensor)
    return model
