from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import onnx
import pytest
from numpy.typing import NDArray
from sklearn.datasets import make_classification
from sklearn.pipeline import Pipeline

from legdet.errors import FeatureError, ModelFileError
from legdet.learn.export import manifest_for, save_model
from legdet.learn.models import MODELS
from legdet.model.file import (
    CHUNK_ROWS,
    DIGEST_KEY,
    FORMAT_VERSION,
    INPUT_NAME,
    MANIFEST_KEY,
    OUTPUT_NAME,
    Manifest,
    load_model,
)

COLUMNS = (
    "depth",
    "width",
    "perimeter",
    "radius",
    "sigma",
    "area",
    "distance",
    "n_points",
    "angles",
)
SMALL: dict[str, dict[str, Any]] = {
    "xgboost": {"clf__n_estimators": 20},
    "random_forest": {"clf__n_estimators": 10},
    "adaboost": {"clf__n_estimators": 10},
    "lightgbm": {"clf__n_estimators": 20},
}

Data = tuple[NDArray[np.float32], NDArray[np.int64], NDArray[np.float32]]


@pytest.fixture(scope="module")
def data() -> Data:
    X, y = make_classification(300, 9, n_informative=6, random_state=0)
    X_new, _ = make_classification(CHUNK_ROWS + 300, 9, n_informative=6, random_state=1)
    return X.astype(np.float32), y, X_new.astype(np.float32)


def fitted(name: str, data: Data, **params: Any) -> Pipeline:
    X, y, _ = data
    return MODELS[name].build(0).set_params(**{**SMALL.get(name, {}), **params}).fit(X, y)


def manifest(name: str = "xgboost", **changes: Any) -> Manifest:
    base = Manifest(
        model_name=name,
        feature_set="paper",
        feature_set_version=1,
        columns=COLUMNS,
        sensor="sick_lms200",
        segmentation={"method": "jump", "jump_distance_m": 0.13},
        training={"rows": 300, "legs": 150, "not_legs": 150, "seed": 0, "split": "stratified"},
        hyper_parameters={"clf__max_depth": None, "clf__n_estimators": np.int64(20)},
        metrics={"f1": np.float32(0.5), "confusion": ((1, 2), (3, 4))},
    )
    return replace(base, **changes)


@pytest.fixture(scope="module")
def saved(data: Data, tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("models")
    return save_model(fitted("xgboost", data), manifest(), folder / "model.legdet.onnx")


@pytest.mark.parametrize("name", list(MODELS))
def test_round_trip_agrees_with_the_pipeline(name: str, data: Data, tmp_path: Path) -> None:
    X, _, X_new = data
    pipe = fitted(name, data)
    path = save_model(pipe, manifest(name), tmp_path / f"{name}.legdet.onnx", check_rows=X)
    loaded = load_model(path, feature_set="paper", columns=COLUMNS, sensor="sick_lms200")
    assert loaded.manifest == manifest(name)
    assert loaded.n_features == 9
    for rows in (X, X_new, X_new[:1], X_new.astype(np.float64)):
        proba = loaded.predict_proba(rows)
        assert proba.dtype == np.float32
        assert proba.shape == (len(rows),)
        np.testing.assert_allclose(proba, pipe.predict_proba(rows)[:, 1], atol=1e-4)
    model = onnx.load(path)
    (inp,) = model.graph.input
    assert inp.name == INPUT_NAME
    assert inp.type.tensor_type.elem_type == onnx.TensorProto.FLOAT
    assert inp.type.tensor_type.shape.dim[1].dim_value == 9
    (out,) = model.graph.output
    assert out.name == OUTPUT_NAME
    assert out.type.tensor_type.shape.dim[1].dim_value == 2


@pytest.mark.parametrize(
    "params",
    [
        {"clf__p": 2, "clf__weights": "uniform"},
        {"clf__p": 2, "clf__weights": "distance", "clf__algorithm": "brute"},
        {"clf__p": 3, "clf__n_neighbors": 5},
        {"clf__metric": "manhattan", "clf__n_neighbors": 1},
    ],
)
def test_knn_variants_agree(params: dict[str, Any], data: Data, tmp_path: Path) -> None:
    _, _, X_new = data
    pipe = fitted("knn", data, **params)
    loaded = load_model(save_model(pipe, manifest("knn"), tmp_path / "knn", check_rows=X_new))
    np.testing.assert_allclose(
        loaded.predict_proba(X_new), pipe.predict_proba(X_new)[:, 1], atol=1e-4
    )


def test_knn_exact_matches_weigh_alone(data: Data, tmp_path: Path) -> None:
    # A query equal to a training row takes that row's label, as scikit-learn does.
    X, y, _ = data
    pipe = fitted("knn", data)
    loaded = load_model(save_model(pipe, manifest("knn"), tmp_path / "knn"))
    np.testing.assert_allclose(loaded.predict_proba(X), y, atol=1e-4)
    np.testing.assert_array_equal(pipe.predict_proba(X)[:, 1], y)


def test_suffix_is_appended(data: Data, tmp_path: Path) -> None:
    path = save_model(fitted("svm_linear", data), manifest(), tmp_path / "linear")
    assert path == tmp_path / "linear.legdet.onnx"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["linear.legdet.onnx"]


def test_threshold_is_honoured(data: Data, tmp_path: Path) -> None:
    _, _, X_new = data
    pipe = fitted("xgboost", data)
    for threshold in (0.0, 0.2, 0.9, 1.0):
        path = save_model(pipe, manifest(threshold=threshold), tmp_path / "t.legdet.onnx")
        loaded = load_model(path)
        labels = loaded.predict(X_new)
        assert labels.dtype == np.int8
        np.testing.assert_array_equal(labels, loaded.predict_proba(X_new) >= threshold)
    assert load_model(path).predict(X_new[:5]).tolist() == [0] * 5


def test_empty_batch(saved: Path) -> None:
    assert load_model(saved).predict_proba(np.zeros((0, 9), np.float32)).shape == (0,)


@pytest.mark.parametrize(
    ("X", "match"),
    [
        (np.zeros((3, 8), np.float32), r"model\.legdet\.onnx: features must have shape \(n, 9\)"),
        (np.zeros(9, np.float32), r"shape \(n, 9\) for columns depth, width.*got shape \(9,\)"),
        (np.zeros((3, 9), np.int64), r"features must be floating point, got dtype int64"),
        (np.full((2, 9), [0] * 4 + [np.nan] + [0] * 4), r"feature sigma of row 0 is nan"),
        (np.full((2, 9), 1e300), r"feature depth of row 0 is inf in float32 \(18 values"),
    ],
)
def test_bad_features_are_refused(saved: Path, X: NDArray[Any], match: str) -> None:
    with pytest.raises(FeatureError, match=match):
        load_model(saved).predict_proba(X)


def test_load_refuses_data_that_does_not_fit(saved: Path) -> None:
    with pytest.raises(
        ModelFileError,
        match=r"model\.legdet\.onnx: trained on feature set 'paper' \(9 columns\), got 'leigh'",
    ):
        load_model(saved, feature_set="leigh")
    with pytest.raises(ModelFileError, match=r"trained on 9 columns \(depth, .*\), got 2 \(a, b\)"):
        load_model(saved, columns=["a", "b"])
    swapped = ("depth", "perimeter", "width", *COLUMNS[3:])
    with pytest.raises(
        ModelFileError,
        match=r"columns differ first at position 1: the model takes 'width', got 'perimeter'",
    ):
        load_model(saved, columns=swapped)
    with pytest.raises(ModelFileError, match=r"trained on sensor 'sick_lms200', got 'hokuyo'"):
        load_model(saved, sensor="hokuyo")


def test_unknown_sensor_fits_any(data: Data, tmp_path: Path) -> None:
    path = save_model(fitted("xgboost", data), manifest(sensor=None), tmp_path / "m")
    assert load_model(path, sensor="hokuyo").manifest.sensor is None


def _edit(path: Path, edit: Any) -> None:
    model = onnx.load(path)
    meta = {p.key: p.value for p in model.metadata_props}
    edit(model, meta)
    del model.metadata_props[:]
    onnx.helper.set_model_props(model, meta)
    onnx.save(model, path)


def _copy(saved: Path, tmp_path: Path) -> Path:
    path = tmp_path / "model.legdet.onnx"
    path.write_bytes(saved.read_bytes())
    return path


def _set_manifest(**changes: Any) -> Any:
    def edit(model: onnx.ModelProto, meta: dict[str, str]) -> None:
        meta[MANIFEST_KEY] = json.dumps({**json.loads(meta[MANIFEST_KEY]), **changes})

    return edit


def _tamper_graph(model: onnx.ModelProto, meta: dict[str, str]) -> None:
    model.graph.node[0].name += "x"


def _drop_digest(model: onnx.ModelProto, meta: dict[str, str]) -> None:
    del meta[DIGEST_KEY]


def _not_json(model: onnx.ModelProto, meta: dict[str, str]) -> None:
    meta[MANIFEST_KEY] = "[1, 2"


def _unknown_field(model: onnx.ModelProto, meta: dict[str, str]) -> None:
    from legdet.model.file import model_digest

    text = json.dumps({**json.loads(meta[MANIFEST_KEY]), "colour": "red"})
    meta[MANIFEST_KEY] = text
    meta[DIGEST_KEY] = model_digest(model.SerializeToString(), text)


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (_set_manifest(threshold=0.1), r"checksum mismatch: the model or its manifest changed"),
        (_tamper_graph, r"checksum mismatch"),
        (_drop_digest, r"checksum mismatch.*legdet\.sha256 missing"),
        (_not_json, r"the manifest is not a JSON object"),
        (_set_manifest(format_version=2), r"format version 2; legdet .* reads version 1"),
        (_unknown_field, r"model\.legdet\.onnx: manifest: unknown fields colour"),
    ],
)
def test_edited_files_are_refused(saved: Path, tmp_path: Path, edit: Any, match: str) -> None:
    path = _copy(saved, tmp_path)
    _edit(path, edit)
    with pytest.raises(ModelFileError, match=match):
        load_model(path)


def test_damaged_files_are_refused(saved: Path, tmp_path: Path) -> None:
    path = tmp_path / "model.legdet.onnx"
    with pytest.raises(ModelFileError, match=r"model\.legdet\.onnx: cannot read the model file"):
        load_model(path)
    data = saved.read_bytes()
    for damaged in (data[: len(data) // 2], data[:-7], b"", np.random.default_rng(0).bytes(999)):
        path.write_bytes(damaged)
        with pytest.raises(ModelFileError, match=r"model\.legdet\.onnx: .*truncated") as info:
            load_model(path)
        assert "Traceback" not in str(info.value)


def test_foreign_onnx_is_refused(tmp_path: Path) -> None:
    x = onnx.helper.make_tensor_value_info("x", onnx.TensorProto.FLOAT, [None, 9])
    y = onnx.helper.make_tensor_value_info("y", onnx.TensorProto.FLOAT, [None, 9])
    graph = onnx.helper.make_graph([onnx.helper.make_node("Identity", ["x"], ["y"])], "g", [x], [y])
    path = tmp_path / "other.legdet.onnx"
    onnx.save(onnx.helper.make_model(graph), path)
    with pytest.raises(ModelFileError, match=r"other\.legdet\.onnx: not a legdet model file"):
        load_model(path)


def test_save_refuses_what_does_not_fit(data: Data, tmp_path: Path) -> None:
    X, y, _ = data
    pipe = fitted("xgboost", data)
    with pytest.raises(ModelFileError, match=r"m\.legdet\.onnx: the classifier is not fitted"):
        save_model(MODELS["xgboost"].build(0), manifest(), tmp_path / "m")
    with pytest.raises(ModelFileError, match=r"takes 9 features, the manifest names 2 columns"):
        save_model(pipe, manifest(columns=("a", "b")), tmp_path / "m")
    three = MODELS["knn"].build(0).fit(X, y % 3 + (X[:, 0] > 0))
    with pytest.raises(ModelFileError, match=r"classes must be \[0, 1\] \(not a leg, leg\), got"):
        save_model(three, manifest(), tmp_path / "m")
    assert list(tmp_path.iterdir()) == []


def test_save_refuses_a_disagreeing_conversion(
    data: Data, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    X, _, _ = data
    pipe = fitted("xgboost", data)
    monkeypatch.setattr(pipe, "predict_proba", lambda rows: np.full((len(rows), 2), 0.5))
    with pytest.raises(ModelFileError, match=r"the ONNX model disagrees .* on 300 rows; not saved"):
        save_model(pipe, manifest(), tmp_path / "m", check_rows=X)
    assert list(tmp_path.iterdir()) == []


def test_manifest_normalises_to_json_data() -> None:
    m = manifest(columns=list(COLUMNS), threshold=1)
    assert m.columns == COLUMNS
    assert m.threshold == 1.0
    assert m.metrics == {"f1": 0.5, "confusion": [[1, 2], [3, 4]]}
    assert m.hyper_parameters == {"clf__max_depth": None, "clf__n_estimators": 20}
    assert m.format_version == FORMAT_VERSION
    assert Manifest.from_json(m.to_json()) == m


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"threshold": 1.5}, r"threshold must be a number in \[0, 1\], got 1\.5"),
        ({"columns": ()}, r"columns must be non-empty strings"),
        ({"columns": ("a", "a")}, r"columns repeat a name"),
        ({"model_name": ""}, r"model_name must be a non-empty string"),
        ({"feature_set_version": -1}, r"feature_set_version must be a non-negative integer"),
        ({"format_version": 2}, r"format_version 2; expected 1"),
        ({"metrics": {"f1": float("nan")}}, r"metrics must be JSON data"),
        ({"training": {"when": object()}}, r"training must be JSON data"),
        ({"sensor": ""}, r"sensor must be a non-empty string or None"),
        ({"thresholds_by_step": ((0.5, 0.4), (0.5, 0.3))}, r"thresholds_by_step: steps must rise"),
        ({"thresholds_by_step": ((0.5, 1.5),)}, r"thresholds_by_step: each entry must be"),
        ({"thresholds_by_step": ((0.0, 0.5),)}, r"angle step > 0 degrees"),
        ({"thresholds_by_step": 0.5}, r"thresholds_by_step must be a list"),
        ({"history_features": 1}, r"history_features must be 0 \(none\) or at least 2"),
        ({"history_features": -2}, r"history_features must be a non-negative integer"),
        ({"history_speed": 1}, r"history_speed must be 0 \(none\) or at least 2"),
        ({"history_speed": True}, r"history_speed must be a non-negative integer"),
    ],
)
def test_manifest_validates(changes: dict[str, Any], match: str) -> None:
    with pytest.raises(ModelFileError, match=match):
        manifest(**changes)


def test_thresholds_by_step_round_trip_and_may_be_absent_from_older_files() -> None:
    m = manifest(thresholds_by_step=[[0.35, 0.5], [0.7, 0.4], [1.05, 0.3]])
    assert m.thresholds_by_step == ((0.35, 0.5), (0.7, 0.4), (1.05, 0.3))
    assert Manifest.from_json(m.to_json()) == m
    older = json.loads(manifest().to_json())
    del older["thresholds_by_step"]  # a file written before the field existed
    del older["history_features"]
    del older["history_speed"]
    assert Manifest.from_json(json.dumps(older)).thresholds_by_step == ()
    assert Manifest.from_json(json.dumps(older)).history_features == 0
    assert Manifest.from_json(json.dumps(older)).history_speed == 0


def test_manifest_from_json_names_missing_and_unknown_fields() -> None:
    data = json.loads(manifest().to_json())
    del data["sensor"]
    with pytest.raises(ModelFileError, match=r"manifest: missing fields sensor"):
        Manifest.from_json(json.dumps(data))
    with pytest.raises(ModelFileError, match=r"manifest: not valid JSON"):
        Manifest.from_json("{")


def test_manifest_for_a_fit(data: Data) -> None:
    from legdet.features.table import FeatureTable
    from legdet.learn.train import FitResult

    X, y, _ = data
    n = len(y)
    table = FeatureTable(
        feature_set="paper",
        columns=COLUMNS,
        values=X.astype(np.float64),
        source=np.array(["sim"] * n),
        recording=np.array(["random-0", "random-1"] * (n // 2)),
        scan_index=np.arange(n),
        segment_index=np.zeros(n, np.int64),
        stamp=np.zeros(n),
        x=np.ones(n),
        y=np.zeros(n),
        range=np.ones(n),
        label=y.astype(np.int8),
        metadata={"sensor": "sick_lms200", "feature_set_version": "1"},
    )
    fit = FitResult(
        name="xgboost",
        label="XGBoost",
        estimator=fitted("xgboost", data),
        best_params={"clf__max_depth": 6},
        cv_f1=0.9,
        grid_size=12,
        search_rows=n,
        train_rows=n,
        seconds=1.5,
    )
    split = SimpleNamespace(train=table, test=table, kind="stratified", seed=4, is_balanced=True)
    m = manifest_for(fit, table, _config(), split, {"f1": 0.9}, seed=4)
    assert (m.model_name, m.feature_set, m.feature_set_version, m.columns) == (
        "xgboost",
        "paper",
        1,
        COLUMNS,
    )
    assert m.sensor == "sick_lms200"
    assert m.segmentation["jump_distance_m"] == 0.13
    assert m.training["rows"] == n
    assert m.training["legs"] == int(y.sum())
    assert m.training["split"] == "stratified"
    assert m.training["recordings"] == ["random-0", "random-1"]
    assert m.hyper_parameters == {"clf__max_depth": 6}
    assert m.metrics == {"f1": 0.9}


def _config() -> Any:
    from legdet.config import Config

    return Config()


def test_a_model_that_refers_to_external_data_is_refused(saved: Path, tmp_path: Path) -> None:
    path = _copy(saved, tmp_path)
    (tmp_path / "weights.bin").write_bytes(b"\0" * 64)  # what a careless loader would read

    def add_external(model: onnx.ModelProto, meta: dict[str, str]) -> None:
        tensor = onnx.TensorProto(name="w", data_type=onnx.TensorProto.FLOAT, dims=[16])
        tensor.data_location = onnx.TensorProto.EXTERNAL
        tensor.external_data.add(key="location", value="weights.bin")
        model.graph.initializer.append(tensor)

    _edit(path, add_external)
    with pytest.raises(ModelFileError, match=r"model\.legdet\.onnx: the model refers to external"):
        load_model(path)
