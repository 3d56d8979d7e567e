from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray
from sklearn.datasets import make_classification
from sklearn.model_selection import ParameterGrid
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler

from legdet.errors import ConfigError
from legdet.learn.models import MODELS, PAPER_MODELS, REAL_WORLD_MODELS, ModelSpec, model_spec

# Fewer trees keep the tests fast; every other setting is the spec's default.
SMALL: dict[str, dict[str, Any]] = {
    "xgboost": {"clf__n_estimators": 20},
    "random_forest": {"clf__n_estimators": 10},
    "adaboost": {"clf__n_estimators": 10},
    "lightgbm": {"clf__n_estimators": 20},
}


@pytest.fixture(scope="module")
def data() -> tuple[NDArray[np.float32], NDArray[np.int64]]:
    X, y = make_classification(400, 9, n_informative=6, random_state=0)
    return X.astype(np.float32), y


def small(name: str, seed: int = 0) -> Pipeline:
    return MODELS[name].build(seed).set_params(**SMALL.get(name, {}))


@pytest.mark.parametrize("name", list(MODELS))
def test_every_model_fits_and_gives_probabilities(
    name: str, data: tuple[NDArray[np.float32], NDArray[np.int64]]
) -> None:
    X, y = data
    pipe = small(name).fit(X, y)
    proba = pipe.predict_proba(X)
    assert proba.shape == (400, 2)
    assert np.all((proba >= 0) & (proba <= 1))
    np.testing.assert_allclose(proba.sum(axis=1), 1.0, atol=1e-6)
    assert list(pipe.classes_) == [0, 1]
    assert np.mean(pipe.predict(X) == y) > 0.7


@pytest.mark.parametrize("name", list(MODELS))
def test_same_seed_same_predictions(
    name: str, data: tuple[NDArray[np.float32], NDArray[np.int64]]
) -> None:
    X, y = data
    a = small(name, seed=3).fit(X, y).predict_proba(X)
    b = small(name, seed=3).fit(X, y).predict_proba(X)
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("name", list(MODELS))
def test_grids_are_valid_and_hold_the_paper_settings(name: str) -> None:
    spec = MODELS[name]
    params = spec.build(0).get_params()
    for grid in (spec.grid, spec.quick_grid):
        assert set(grid) <= set(params)
        assert 1 <= len(ParameterGrid(grid)) <= 12
    for key, value in spec.paper_params.items():
        assert value in spec.grid[key]
        assert params[key] == value  # the default build is the paper's model
    for key, values in spec.quick_grid.items():
        assert set(values) <= set(spec.grid[key])


def test_paper_settings_are_the_papers() -> None:
    assert MODELS["random_forest"].paper_params == {
        "clf__criterion": "entropy",
        "clf__max_depth": 12,
        "clf__n_estimators": 100,
        "clf__max_features": "sqrt",
    }
    assert MODELS["xgboost"].paper_params == {"clf__max_depth": 6, "clf__n_estimators": 200}
    assert MODELS["knn"].paper_params == {
        "clf__algorithm": "ball_tree",
        "clf__n_neighbors": 11,
        "clf__weights": "distance",
        "clf__p": 1,
    }


@pytest.mark.parametrize("name", list(MODELS))
def test_distance_and_kernel_methods_are_scaled(name: str) -> None:
    pipe = MODELS[name].build(0)
    assert pipe.steps[-1][0] == "clf"
    is_scaled = isinstance(pipe.steps[0][1], StandardScaler)
    assert is_scaled == (name == "knn" or name.startswith("svm"))


def test_paper_tables_order() -> None:
    assert [MODELS[n].label for n in PAPER_MODELS] == [
        "XGBoost",
        "Random Forest",
        "KNN",
        "SVM (kernel=rbf)",
        "AdaBoost",
        "SVM (kernel=linear)",
        "SVM (kernel=poly)",
    ]
    assert set(REAL_WORLD_MODELS) <= set(PAPER_MODELS)
    assert set(MODELS) == {*PAPER_MODELS, "lightgbm"}
    assert all(spec.name == key for key, spec in MODELS.items())


def test_model_spec_lookup() -> None:
    assert model_spec("knn") is MODELS["knn"]
    with pytest.raises(ConfigError, match=r"no model 'xgbost'; models: xgboost, random_forest"):
        model_spec("xgbost")


def test_spec_refuses_settings_outside_its_grid() -> None:
    build = MODELS["xgboost"].build
    with pytest.raises(ConfigError, match=r"paper setting clf__max_depth=7 is not in its grid"):
        ModelSpec("x", "X", build, {"clf__max_depth": [6]}, {}, {"clf__max_depth": 7})
    with pytest.raises(ConfigError, match=r"quick grid setting clf__max_depth=3 is not in"):
        ModelSpec("x", "X", build, {"clf__max_depth": [6]}, {"clf__max_depth": [3]})
