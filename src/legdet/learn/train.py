"""Training: a grid search with 5-fold stratified cross-validation per model, then one refit.

The search scores F1 (the paper sorts its tables by it) on a seeded ``StratifiedKFold(5)``. Where
a model is slow to fit (the SVMs), the search may run on a seeded stratified subsample of the
training rows (``max_search_rows``); the chosen settings are then refitted on all training rows.
Both the grid size and the rows searched are recorded with the result.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from sklearn.base import clone
from sklearn.model_selection import GridSearchCV, ParameterGrid, StratifiedKFold, train_test_split
from sklearn.pipeline import Pipeline

from legdet.errors import FeatureError
from legdet.learn.models import ModelSpec

__all__ = ["CV_FOLDS", "SEARCH_ROWS", "FitResult", "fit_model", "importances"]

CV_FOLDS = 5
"""Folds of every grid search (stratified): each class needs at least this many rows."""

log = logging.getLogger(__name__)

SEARCH_ROWS: dict[str, int] = {
    "svm_rbf": 4000,
    "svm_linear": 4000,
    "svm_poly": 4000,
    "knn": 8000,
    "random_forest": 4000,
    "adaboost": 4000,
}
"""Most training rows the grid search of a model uses (a seeded stratified subsample); the
chosen settings are refitted on every row. Chosen so that the full paper-scale run
(``legdet reproduce``) fits 15 minutes on a 2-core machine twice as slow as the one it was
measured on: the forests' and AdaBoost's searches on all 18,600 rows took 45% of it (595 s in
all), on 8,000 rows 476 s."""


@dataclass(frozen=True)
class FitResult:
    """A fitted model and how it was chosen."""

    name: str
    label: str
    estimator: Pipeline
    best_params: dict[str, Any]
    cv_f1: float
    grid_size: int
    search_rows: int
    train_rows: int
    seconds: float
    cv_results: dict[str, list[Any]] = field(default_factory=dict)


def _subsample(
    X: NDArray[np.float32], y: NDArray[np.int8], rows: int | None, seed: int
) -> tuple[NDArray[np.float32], NDArray[np.int8]]:
    if rows is None or len(y) <= rows:
        return X, y
    keep, _ = train_test_split(
        np.arange(len(y)), train_size=rows, stratify=y, random_state=seed, shuffle=True
    )
    keep = np.sort(keep)
    return X[keep], y[keep]


def fit_model(
    spec: ModelSpec,
    X: NDArray[np.float32],
    y: NDArray[np.int8],
    *,
    quick: bool = False,
    seed: int = 0,
    n_jobs: int = 2,
    max_search_rows: int | None = None,
    progress: Callable[[str], None] | None = None,
) -> FitResult:
    """Grid-search a model with 5-fold stratified CV on F1, then refit the best on all rows.

    Args:
        spec: The model.
        X: Training features, shape (n, n_features), float32.
        y: Training labels (0 or 1), shape (n,).
        quick: Use the model's tiny grid instead of the full one.
        seed: Seed of the folds, the subsample and the estimator.
        n_jobs: Parallel fits of the search (the estimators themselves run on one thread).
        max_search_rows: Search on at most this many rows (default: :data:`SEARCH_ROWS`).
        progress: Called with a short message when the search starts.

    Returns:
        The fitted model.

    Raises:
        FeatureError: If a class has fewer than :data:`CV_FOLDS` rows (the message gives the
            counts and what is needed).
    """
    counts = {
        name: int(np.count_nonzero(y == label)) for name, label in (("legs", 1), ("not_legs", 0))
    }
    if min(counts.values()) < CV_FOLDS:
        msg = (
            f"{spec.label}: {len(y)} training rows (legs={counts['legs']}, "
            f"not_legs={counts['not_legs']}); {CV_FOLDS}-fold cross-validation needs at least "
            f"{CV_FOLDS} rows of each class"
        )
        raise FeatureError(msg)
    grid = spec.quick_grid if quick else spec.grid
    rows = max_search_rows if max_search_rows is not None else SEARCH_ROWS.get(spec.name)
    Xs, ys = _subsample(X, y, rows, seed)
    n_grid = len(ParameterGrid(grid))
    if progress is not None:
        progress(f"{spec.label}: {n_grid} settings x 5 folds on {len(ys)} rows")
    t0 = time.perf_counter()
    folds = StratifiedKFold(n_splits=CV_FOLDS, shuffle=True, random_state=seed)
    search = GridSearchCV(
        spec.build(seed), grid, scoring="f1", cv=folds, n_jobs=n_jobs, refit=False
    )
    search.fit(Xs, ys)
    best = dict(search.best_params_)
    estimator = clone(spec.build(seed)).set_params(**best)
    estimator.fit(X, y)
    seconds = time.perf_counter() - t0
    log.info("%s: best %s (cv F1 %.4f) in %.1f s", spec.name, best, search.best_score_, seconds)
    return FitResult(
        name=spec.name,
        label=spec.label,
        estimator=estimator,
        best_params=best,
        cv_f1=float(search.best_score_),
        grid_size=n_grid,
        search_rows=len(ys),
        train_rows=len(y),
        seconds=seconds,
        cv_results={
            "params": [str(p) for p in search.cv_results_["params"]],
            "mean_test_score": [float(v) for v in search.cv_results_["mean_test_score"]],
        },
    )


def importances(estimator: Pipeline, columns: tuple[str, ...]) -> dict[str, float] | None:
    """Feature importances of a fitted tree model (normalised to sum 1), None for other models.

    Args:
        estimator: A fitted pipeline whose last step is ``clf``.
        columns: Feature names in column order.

    Returns:
        Importance per feature, or None when the model has no ``feature_importances_``.
    """
    clf = estimator.named_steps["clf"]
    values = getattr(clf, "feature_importances_", None)
    if values is None:
        return None
    v = np.asarray(values, np.float64)
    total = float(v.sum())
    if total <= 0.0:
        return None
    return {c: float(x / total) for c, x in zip(columns, v, strict=True)}
