"""The model zoo: the paper's classifiers as scikit-learn pipelines, with their search grids.

Every model is a :class:`~sklearn.pipeline.Pipeline` whose last step is named ``clf``; the distance
and kernel methods (KNN, SVM) standardise first (step ``scale``), trees take the features as they
are. Grids are over pipeline step parameters (``clf__max_depth``) and always contain the paper's
chosen settings (section 6.4). Every estimator is deterministic given the seed and runs on one
thread: parallelism belongs to the grid search (``GridSearchCV(n_jobs=...)``) or to the caller,
who may ``set_params(clf__n_jobs=...)`` for a single large fit.

The SVMs need probabilities (PR curves, the detector's threshold). ``SVC(probability=True)`` is
deprecated in scikit-learn 1.9, so each SVM is ``CalibratedClassifierCV(SVC(), ensemble=False)``:
Platt scaling of the decision function fitted on 3 seeded, shuffled folds, then one SVC refitted on
all rows (four SVC fits per fit, against six for ``probability=True`` with its internal 5-fold CV).

Grid sizes and measured times, on 19,600 balanced rows x the 9 ``paper`` features of simulated
``random`` scenes (float32), on the 2-core development machine, which other jobs shared (load 2
to 6, so the times are upper bounds). *One fit*: the default (paper) settings on all 19,600 rows,
one thread. *Search*: ``GridSearchCV`` of the full grid, 5 seeded stratified folds on the 14,700
training rows, F1, ``n_jobs=2``; 693 s for all eight, the SVMs' kernels taking 63% of it
(:data:`legdet.learn.train.SEARCH_ROWS` searches them on a subsample).

=============  =========  ==========  ===========  ==========================================
model          grid       quick grid  one fit (s)  search (s)
=============  =========  ==========  ===========  ==========================================
xgboost        12         2           0.5          11
random_forest  6          2           5.5          117
knn            12         2           0.03         27 (predicting is the cost)
svm_rbf        6          2           24           244
svm_linear     3          1           0.4          1
svm_poly       4          1           26           189
adaboost       6          2           2.6          86
lightgbm       8          2           0.5          17
=============  =========  ==========  ===========  ==========================================

An SVM's fit includes its calibration (four SVC fits). A calibrated ``SVC(kernel="linear")``
(libsvm) took 33 s for one fit, so ``svm_linear`` is a ``LinearSVC`` (liblinear, primal, squared
hinge): the same kind of linear decision rule (test F1 0.848 against 0.835), 90 times faster.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from lightgbm import LGBMClassifier
from sklearn.calibration import CalibratedClassifierCV
from sklearn.ensemble import AdaBoostClassifier, RandomForestClassifier
from sklearn.model_selection import StratifiedKFold
from sklearn.neighbors import KNeighborsClassifier
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC, LinearSVC
from sklearn.tree import DecisionTreeClassifier
from xgboost import XGBClassifier

from legdet.errors import ConfigError

__all__ = [
    "MODELS",
    "PAPER_MODELS",
    "REAL_WORLD_MODELS",
    "ModelSpec",
    "model_spec",
]

SVM_CALIBRATION_FOLDS = 3
"""Folds of the Platt scaling of every SVM."""


@dataclass(frozen=True)
class ModelSpec:
    """One classifier of the zoo: how to build it and where to search its hyper-parameters.

    Attributes:
        name: Stable snake_case name (``xgboost``, ``random_forest``, ...), used in files and CLI.
        label: The name in the paper's tables (``XGBoost``, ``SVM (kernel=rbf)``).
        build: Make the unfitted pipeline for a seed; its defaults are :attr:`paper_params`.
        grid: Parameter grid over pipeline step parameters, for a grid search; it contains
            every value of :attr:`paper_params`.
        quick_grid: A tiny grid (one or two points) for quick runs and smoke tests.
        paper_params: The settings the paper reports for its final model (section 6.4), as
            pipeline step parameters; empty where the paper gives none.
    """

    name: str
    label: str
    build: Callable[[int], Pipeline]
    grid: dict[str, list[Any]]
    quick_grid: dict[str, list[Any]]
    paper_params: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        settings = [("paper", k, v) for k, v in self.paper_params.items()]
        settings += [("quick grid", k, v) for k, vs in self.quick_grid.items() for v in vs]
        for kind, key, value in settings:
            if value not in self.grid.get(key, []):
                msg = f"model {self.name!r}: {kind} setting {key}={value!r} is not in its grid"
                raise ConfigError(msg)


def _scaled(clf: object) -> Pipeline:
    return Pipeline([("scale", StandardScaler()), ("clf", clf)])


def _bare(clf: object) -> Pipeline:
    return Pipeline([("clf", clf)])


def _calibrated(svm: object, seed: int) -> Pipeline:
    folds = StratifiedKFold(n_splits=SVM_CALIBRATION_FOLDS, shuffle=True, random_state=seed)
    return _scaled(CalibratedClassifierCV(svm, method="sigmoid", cv=folds, ensemble=False))


def _svm_rbf(seed: int) -> Pipeline:
    return _calibrated(SVC(kernel="rbf", C=10.0, gamma="scale", cache_size=500), seed)


def _svm_poly(seed: int) -> Pipeline:
    return _calibrated(SVC(kernel="poly", C=1.0, degree=3, cache_size=500), seed)


def _svm_linear(seed: int) -> Pipeline:
    return _calibrated(LinearSVC(C=1.0, dual=False, random_state=seed), seed)


def _xgboost(seed: int) -> Pipeline:
    return _bare(
        XGBClassifier(
            n_estimators=200,
            max_depth=6,
            learning_rate=0.3,
            tree_method="hist",
            n_jobs=1,
            random_state=seed,
        )
    )


def _random_forest(seed: int) -> Pipeline:
    return _bare(
        RandomForestClassifier(
            n_estimators=100,
            criterion="entropy",
            max_depth=12,
            max_features="sqrt",
            n_jobs=1,
            random_state=seed,
        )
    )


def _knn(seed: int) -> Pipeline:
    # KNN has no randomness: the seed is not needed.
    return _scaled(
        KNeighborsClassifier(n_neighbors=11, weights="distance", algorithm="ball_tree", p=1)
    )


def _adaboost(seed: int) -> Pipeline:
    return _bare(
        AdaBoostClassifier(
            DecisionTreeClassifier(max_depth=1, random_state=seed),
            n_estimators=100,
            learning_rate=1.0,
            random_state=seed,
        )
    )


def _lightgbm(seed: int) -> Pipeline:
    return _bare(
        LGBMClassifier(
            n_estimators=200,
            num_leaves=31,
            learning_rate=0.1,
            deterministic=True,
            force_row_wise=True,
            n_jobs=1,
            random_state=seed,
            verbose=-1,
        )
    )


_SPECS = (
    ModelSpec(
        name="xgboost",
        label="XGBoost",
        build=_xgboost,
        grid={
            "clf__max_depth": [3, 6, 9],
            "clf__n_estimators": [100, 200],
            "clf__learning_rate": [0.1, 0.3],
        },
        quick_grid={"clf__max_depth": [3, 6], "clf__n_estimators": [200]},
        paper_params={"clf__max_depth": 6, "clf__n_estimators": 200},
    ),
    ModelSpec(
        name="random_forest",
        label="Random Forest",
        build=_random_forest,
        grid={
            "clf__criterion": ["gini", "entropy"],
            "clf__max_depth": [8, 12, None],
            "clf__n_estimators": [100],
            "clf__max_features": ["sqrt"],
        },
        quick_grid={"clf__criterion": ["entropy"], "clf__max_depth": [8, 12]},
        paper_params={
            "clf__criterion": "entropy",
            "clf__max_depth": 12,
            "clf__n_estimators": 100,
            "clf__max_features": "sqrt",
        },
    ),
    ModelSpec(
        name="knn",
        label="KNN",
        build=_knn,
        grid={
            "clf__n_neighbors": [5, 11, 21],
            "clf__weights": ["uniform", "distance"],
            "clf__p": [1, 2],
            "clf__algorithm": ["ball_tree"],
        },
        quick_grid={"clf__n_neighbors": [5, 11]},
        paper_params={
            "clf__algorithm": "ball_tree",
            "clf__n_neighbors": 11,
            "clf__weights": "distance",
            "clf__p": 1,
        },
    ),
    ModelSpec(
        name="svm_rbf",
        label="SVM (kernel=rbf)",
        build=_svm_rbf,
        grid={"clf__estimator__C": [1.0, 10.0, 100.0], "clf__estimator__gamma": ["scale", 1.0]},
        quick_grid={"clf__estimator__C": [1.0, 10.0]},
    ),
    ModelSpec(
        name="svm_linear",
        label="SVM (kernel=linear)",
        build=_svm_linear,
        grid={"clf__estimator__C": [0.1, 1.0, 10.0]},
        quick_grid={"clf__estimator__C": [1.0]},
    ),
    ModelSpec(
        name="svm_poly",
        label="SVM (kernel=poly)",
        build=_svm_poly,
        grid={"clf__estimator__C": [1.0, 10.0], "clf__estimator__degree": [2, 3]},
        quick_grid={"clf__estimator__C": [1.0]},
    ),
    ModelSpec(
        name="adaboost",
        label="AdaBoost",
        build=_adaboost,
        grid={"clf__n_estimators": [50, 100, 200], "clf__learning_rate": [0.5, 1.0]},
        quick_grid={"clf__n_estimators": [50, 100]},
    ),
    ModelSpec(
        name="lightgbm",
        label="LightGBM",
        build=_lightgbm,
        grid={
            "clf__num_leaves": [15, 31],
            "clf__n_estimators": [100, 200],
            "clf__learning_rate": [0.05, 0.1],
        },
        quick_grid={"clf__num_leaves": [15, 31]},
    ),
)

MODELS: dict[str, ModelSpec] = {spec.name: spec for spec in _SPECS}
"""Every model of the zoo by name."""

PAPER_MODELS: tuple[str, ...] = (
    "xgboost",
    "random_forest",
    "knn",
    "svm_rbf",
    "adaboost",
    "svm_linear",
    "svm_poly",
)
"""The seven models of the paper's Table 1 (simulated data), in the table's order."""

REAL_WORLD_MODELS: tuple[str, ...] = ("xgboost", "random_forest", "knn", "svm_rbf")
"""The four models the paper kept for real data (F1 >= 0.99 in Table 1), as in its Table 2."""


def model_spec(name: str) -> ModelSpec:
    """Look up a model of the zoo.

    Args:
        name: Its name, e.g. ``xgboost``.

    Returns:
        The model's spec.

    Raises:
        ConfigError: If there is no model of that name (the message lists the models).
    """
    try:
        return MODELS[name]
    except KeyError:
        msg = f"no model {name!r}; models: {', '.join(MODELS)}"
        raise ConfigError(msg) from None
