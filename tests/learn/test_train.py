"""Training: the grid search, the subsampled search with a refit on every row, importances."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.typing import NDArray
from sklearn.model_selection import ParameterGrid
from sklearn.neighbors import KNeighborsClassifier
from sklearn.pipeline import Pipeline
from sklearn.tree import DecisionTreeClassifier
from sklearn.utils.validation import check_is_fitted

from legdet.config import Config
from legdet.errors import FeatureError
from legdet.features.table import FeatureTable
from legdet.learn.datasets import labelled, xy
from legdet.learn.models import model_spec
from legdet.learn.train import SEARCH_ROWS, FitResult, fit_model, importances
from legdet.sim.labels import labelled_features
from legdet.sim.scenarios import make_scenario
from legdet.sim.simulate import simulate

Data = tuple[FeatureTable, NDArray[np.float32], NDArray[np.int8]]


@pytest.fixture(scope="module")
def data() -> Data:
    """Labelled paper-feature rows of a small group scene (legs) and an objects scene."""
    config = Config()
    parts = [
        labelled_features(simulate(make_scenario(name, 0, 40), config.sim), config)
        for name in ("group", "objects")
    ]
    table = labelled(FeatureTable.concatenate(parts))
    X, y = xy(table)
    assert 200 < int(y.sum()) < y.size - 200  # both classes, a few hundred each
    return table, X, y


@pytest.fixture(scope="module")
def xgboost_fit(data: Data) -> FitResult:
    _, X, y = data
    return fit_model(model_spec("xgboost"), X, y, quick=True, seed=5, n_jobs=1)


@pytest.fixture(scope="module")
def knn_fit(data: Data) -> FitResult:
    _, X, y = data
    return fit_model(model_spec("knn"), X, y, quick=True, n_jobs=1)


def test_fit_returns_a_fitted_pipeline_with_probabilities(
    data: Data, xgboost_fit: FitResult
) -> None:
    _, X, y = data
    fit = xgboost_fit
    check_is_fitted(fit.estimator)
    assert (fit.name, fit.label) == ("xgboost", "XGBoost")
    proba = fit.estimator.predict_proba(X)
    assert proba.shape == (y.size, 2)
    assert np.all((proba >= 0.0) & (proba <= 1.0))
    np.testing.assert_allclose(proba.sum(axis=1), 1.0, rtol=1e-5)
    assert np.mean((proba[:, 1] >= 0.5) == y) > 0.9  # it learned the training rows
    assert 0.5 < fit.cv_f1 <= 1.0
    assert fit.seconds > 0.0


def test_best_params_come_from_the_grid_and_are_set(knn_fit: FitResult) -> None:
    spec = model_spec("knn")
    fit = knn_fit
    assert fit.grid_size == len(ParameterGrid(spec.quick_grid)) == 2
    assert fit.best_params in list(ParameterGrid(spec.quick_grid))
    params = fit.estimator.get_params()
    for key, value in fit.best_params.items():
        assert params[key] == value
    assert len(fit.cv_results["params"]) == fit.grid_size
    assert len(fit.cv_results["mean_test_score"]) == fit.grid_size
    assert fit.cv_f1 == pytest.approx(max(fit.cv_results["mean_test_score"]))


def test_full_grid_is_searched_without_quick(data: Data) -> None:
    _, X, y = data
    spec = model_spec("knn")
    fit = fit_model(spec, X, y, n_jobs=1)
    assert fit.grid_size == len(ParameterGrid(spec.grid)) == 12
    assert fit.best_params in list(ParameterGrid(spec.grid))
    assert len(fit.cv_results["params"]) == 12


def test_max_search_rows_subsamples_the_search_but_refits_on_all_rows(data: Data) -> None:
    _, X, y = data
    messages: list[str] = []
    fit = fit_model(
        model_spec("knn"), X, y, quick=True, n_jobs=1, max_search_rows=200, progress=messages.append
    )
    assert (fit.search_rows, fit.train_rows) == (200, y.size)
    clf = fit.estimator.named_steps["clf"]
    assert isinstance(clf, KNeighborsClassifier)
    assert clf.n_samples_fit_ == y.size  # the refit saw every row
    assert len(messages) == 1
    assert "KNN" in messages[0]
    assert "on 200 rows" in messages[0]


def test_search_rows_default_comes_from_search_rows(
    data: Data, monkeypatch: pytest.MonkeyPatch
) -> None:
    _, X, y = data
    monkeypatch.setitem(SEARCH_ROWS, "knn", 150)
    fit = fit_model(model_spec("knn"), X, y, quick=True, n_jobs=1)
    assert (fit.search_rows, fit.train_rows) == (150, y.size)


def test_a_cap_above_the_rows_searches_every_row(data: Data) -> None:
    _, X, y = data
    fit = fit_model(model_spec("knn"), X, y, quick=True, n_jobs=1, max_search_rows=10 * y.size)
    assert fit.search_rows == fit.train_rows == y.size


def test_the_subsample_is_seeded(data: Data) -> None:
    _, X, y = data
    a = fit_model(model_spec("knn"), X, y, quick=True, n_jobs=1, max_search_rows=200, seed=3)
    b = fit_model(model_spec("knn"), X, y, quick=True, n_jobs=1, max_search_rows=200, seed=3)
    c = fit_model(model_spec("knn"), X, y, quick=True, n_jobs=1, max_search_rows=200, seed=4)
    assert a.cv_results == b.cv_results
    assert a.cv_results["mean_test_score"] != c.cv_results["mean_test_score"]


def test_fit_is_deterministic_under_a_seed(data: Data, xgboost_fit: FitResult) -> None:
    _, X, y = data
    spec = model_spec("xgboost")
    a = xgboost_fit
    b = fit_model(spec, X, y, quick=True, seed=5, n_jobs=1)
    c = fit_model(spec, X, y, quick=True, seed=6, n_jobs=1)
    assert a.best_params == b.best_params
    assert a.cv_results == b.cv_results
    np.testing.assert_array_equal(a.estimator.predict_proba(X), b.estimator.predict_proba(X))
    assert a.cv_results["mean_test_score"] != c.cv_results["mean_test_score"]  # other folds


@pytest.mark.parametrize("name", ["xgboost", "lightgbm"])
def test_importances_of_trees_sum_to_one(data: Data, xgboost_fit: FitResult, name: str) -> None:
    table, X, y = data
    fit = (
        xgboost_fit
        if name == "xgboost"
        else fit_model(model_spec(name), X, y, quick=True, n_jobs=1)
    )
    imp = importances(fit.estimator, table.columns)
    assert imp is not None
    assert tuple(imp) == table.columns
    assert all(v >= 0.0 for v in imp.values())
    assert sum(imp.values()) == pytest.approx(1.0)
    assert max(imp.values()) < 1.0  # more than one feature is used


def test_importances_of_knn_are_none(data: Data, knn_fit: FitResult) -> None:
    assert importances(knn_fit.estimator, data[0].columns) is None


def test_importances_name_the_feature_that_decides() -> None:
    rng = np.random.default_rng(0)
    X = rng.normal(size=(200, 3))
    y = (X[:, 1] > 0).astype(np.int8)
    pipe = Pipeline([("clf", DecisionTreeClassifier(max_depth=1, random_state=0))]).fit(X, y)
    assert importances(pipe, ("a", "b", "c")) == {"a": 0.0, "b": 1.0, "c": 0.0}


def test_importances_of_a_tree_that_never_splits_are_none() -> None:
    X = np.zeros((20, 2))
    y = np.array([0, 1] * 10, np.int8)
    pipe = Pipeline([("clf", DecisionTreeClassifier(random_state=0))]).fit(X, y)
    assert importances(pipe, ("a", "b")) is None


def test_fit_model_needs_a_fold_of_rows_per_class() -> None:
    X = np.zeros((12, 2), np.float32)
    y = np.array([1] * 4 + [0] * 8, np.int8)
    with pytest.raises(FeatureError, match=r"legs=4, not_legs=8\); 5-fold .* at least 5 rows"):
        fit_model(model_spec("xgboost"), X, y, quick=True)
