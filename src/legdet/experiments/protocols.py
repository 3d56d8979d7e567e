"""The experiments of the report: the paper's Table 1 protocol, honest splits, sim-to-real.

* :func:`paper_table` follows the paper (sections 5.4, 6.3, 6.4): balance every labelled row,
  split 75/25 stratified, grid-search each model with 5-fold CV, evaluate on the balanced test
  side, and time inference (1,000 samples, 19 splits of the balanced set, one thread).
* :func:`transfer` trains on one table and tests on another, reporting both the balanced test (the
  paper's view) and the natural class distribution (what a user sees): the honest protocol within
  one data set (split first, stratified or grouped by recording), or sim-to-real across data sets.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from sklearn.base import clone
from sklearn.model_selection import StratifiedKFold, cross_val_predict

from legdet.errors import FeatureError
from legdet.experiments.timing import InferenceTime, inference_time
from legdet.features.table import FeatureTable
from legdet.learn.datasets import (
    PAPER_TEST_SIZE,
    GroupBy,
    Split,
    balance,
    class_counts,
    grouped_split,
    honest_protocol,
    labelled,
    paper_protocol,
    stratified_split,
    xy,
)
from legdet.learn.evaluate import Metrics, best_f1, evaluate, pr_curve
from legdet.learn.models import model_spec
from legdet.learn.train import CV_FOLDS, FitResult, fit_model, importances

__all__ = [
    "HELD_OUT_TITLES",
    "ModelResult",
    "NaturalFit",
    "TransferResult",
    "finest_grouping",
    "held_out",
    "natural_fit",
    "paper_table",
    "transfer",
    "within",
]

Progress = Callable[[str], None]


@dataclass(frozen=True)
class ModelResult:
    """One model of Table 1: how it was fitted, its test metrics, curve, timing, importances."""

    fit: FitResult
    metrics: Metrics
    precision: NDArray[np.float64]
    recall: NDArray[np.float64]
    timing: InferenceTime | None
    importance: dict[str, float] | None
    test_proba: NDArray[np.float64]


@dataclass(frozen=True)
class TransferResult:
    """A model trained on one set of rows and tested on another."""

    title: str
    model: str
    train_counts: dict[str, int]
    test_counts: dict[str, int]
    balanced: Metrics
    natural: Metrics
    natural_best_f1: float
    natural_best_threshold: float
    precision: NDArray[np.float64]
    recall: NDArray[np.float64]


def _proba(fit: FitResult, X: NDArray[np.float32]) -> NDArray[np.float64]:
    proba: NDArray[np.float64] = np.asarray(fit.estimator.predict_proba(X), np.float64)[:, 1]
    return np.clip(proba, 0.0, 1.0)


def _require_cv_rows(table: FeatureTable) -> None:
    """Raise unless the balanced training side (75%) has :data:`CV_FOLDS` rows of each class."""
    counts = class_counts(table)
    need = 1
    while (2 * need - math.ceil(PAPER_TEST_SIZE * 2 * need)) // 2 < CV_FOLDS:
        need += 1
    if 0 < min(counts["legs"], counts["not_legs"]) < need:  # none at all: balance says so
        msg = (
            f"train: {counts['legs']} legs and {counts['not_legs']} not legs labelled; the paper's "
            f"protocol ({1 - PAPER_TEST_SIZE:.0%} training side, {CV_FOLDS}-fold cross-validation) "
            f"needs at least {need} rows of each class"
        )
        raise FeatureError(msg)


def paper_table(
    table: FeatureTable,
    models: Sequence[str],
    *,
    quick: bool = False,
    seed: int = 0,
    n_jobs: int = 2,
    time_inference: bool = True,
    progress: Progress | None = None,
) -> tuple[dict[str, ModelResult], Split]:
    """Run the paper's protocol for each model.

    Args:
        table: A labelled feature table (rows labelled -1 are left out).
        models: Model names (see :data:`legdet.learn.models.MODELS`).
        quick: Use the tiny grids.
        seed: Seed of the balancing, split, folds and estimators.
        n_jobs: Parallel fits of each grid search.
        time_inference: Also run the inference-time protocol.
        progress: Called with a short message before each step.

    Returns:
        Results by model name, and the split used.

    Raises:
        FeatureError: If a class has too few rows for the split and the cross-validation (the
            message says how many of each class are needed).
    """
    say = progress or (lambda _m: None)
    _require_cv_rows(table)
    split = paper_protocol(labelled(table), seed)
    X, y = xy(split.train)
    Xt, yt = xy(split.test)
    X_all = np.concatenate([X, Xt])
    results = {}
    for name in models:
        spec = model_spec(name)
        fit = fit_model(spec, X, y, quick=quick, seed=seed, n_jobs=n_jobs, progress=say)
        proba = _proba(fit, Xt)
        precision, recall, _ = pr_curve(yt, proba)
        timing = None
        if time_inference:
            say(f"{spec.label}: inference time")
            timing = inference_time(fit.estimator.predict_proba, X_all, spec.label, seed=seed)
        results[name] = ModelResult(
            fit=fit,
            metrics=evaluate(yt, proba, split.test.range),
            precision=precision,
            recall=recall,
            timing=timing,
            importance=importances(fit.estimator, table.columns),
            test_proba=proba,
        )
    return results, split


def transfer(
    title: str,
    train: FeatureTable,
    test: FeatureTable,
    model: str = "xgboost",
    *,
    quick: bool = False,
    seed: int = 0,
    n_jobs: int = 2,
    progress: Progress | None = None,
) -> TransferResult:
    """Train on balanced ``train`` rows, test on ``test`` both balanced and as it is.

    Args:
        title: What the experiment is, for the report.
        train: Labelled training rows (balanced here).
        test: Labelled test rows (natural distribution; also balanced for the paper's view).
        model: Model name.
        quick: Use the tiny grid.
        seed: Seed of everything.
        n_jobs: Parallel fits of the grid search.
        progress: Called with a short message before each step.

    Returns:
        The metrics on both test views.
    """
    say = progress or (lambda _m: None)
    say(f"{title}: training {model}")
    train_rows = balance(labelled(train), seed)
    X, y = xy(train_rows)
    fit = fit_model(model_spec(model), X, y, quick=quick, seed=seed, n_jobs=n_jobs)
    return _score(title, fit, train_rows, labelled(test), seed, threshold=0.5)


def _score(
    title: str,
    fit: FitResult,
    train_rows: FeatureTable,
    natural: FeatureTable,
    seed: int,
    threshold: float,
) -> TransferResult:
    """Score a fitted model on a natural test side and on its balanced version."""
    Xn, yn = xy(natural)
    proba_n = _proba(fit, Xn)
    balanced_test = balance(natural, seed)
    Xb, yb = xy(balanced_test)
    f1, best_threshold = best_f1(yn, proba_n)
    precision, recall, _ = pr_curve(yn, proba_n)
    return TransferResult(
        title=title,
        model=fit.label,
        train_counts=class_counts(train_rows),
        test_counts=class_counts(natural),
        balanced=evaluate(yb, _proba(fit, Xb), balanced_test.range, threshold=threshold),
        natural=evaluate(yn, proba_n, natural.range, threshold=threshold),
        natural_best_f1=f1,
        natural_best_threshold=best_threshold,
        precision=precision,
        recall=recall,
    )


def within(
    title: str,
    table: FeatureTable,
    model: str = "xgboost",
    *,
    grouped: bool,
    quick: bool = False,
    seed: int = 0,
    n_jobs: int = 2,
    progress: Progress | None = None,
    group_by: GroupBy = "recording",
) -> TransferResult:
    """The honest protocol inside one data set: split first (stratified or grouped), then balance.

    Args:
        title: What the experiment is, for the report.
        table: Labelled rows.
        model: Model name.
        grouped: Keep each recording on one side of the split.
        quick: Use the tiny grid.
        seed: Seed of everything.
        n_jobs: Parallel fits of the grid search.
        progress: Called with a short message before each step.
        group_by: The groups of a grouped split: recordings, or blocks of scans.

    Returns:
        The metrics on the balanced and the natural test side.
    """
    split, natural = honest_protocol(labelled(table), seed, grouped, group_by=group_by)
    return transfer(
        title, split.train, natural, model, quick=quick, seed=seed, n_jobs=n_jobs, progress=progress
    )


def held_out(
    table: FeatureTable,
    model: str = "xgboost",
    *,
    quick: bool = False,
    seed: int = 0,
    n_jobs: int = 2,
    progress: Progress | None = None,
) -> TransferResult:
    """The honest protocol grouped as finely as the table allows (``legdet train``'s check).

    By whole recordings when there are several and some choice of them puts both classes on
    both sides (:func:`legdet.learn.datasets.grouped_split`); else by blocks of contiguous scans
    of each recording (a single recording, or legs and not-legs in separate recordings):
    :func:`finest_grouping`.

    Args:
        table: Labelled rows (unknown ones are left out).
        model: Model name.
        quick: Use the tiny grid.
        seed: Seed of everything.
        n_jobs: Parallel fits of the grid search.
        progress: Called with a short message before each step.

    Returns:
        The metrics on the balanced and the natural test side; its title says how it was split.
    """
    group_by = finest_grouping(table, seed)
    return within(
        HELD_OUT_TITLES[group_by],
        labelled(table),
        model,
        grouped=True,
        quick=quick,
        seed=seed,
        n_jobs=n_jobs,
        progress=progress,
        group_by=group_by,
    )


@dataclass(frozen=True)
class NaturalFit:
    """A model fitted on the natural class distribution, its threshold and held-out scores.

    Attributes:
        fit: The model, fitted on the training side of ``split``.
        threshold: Its decision threshold, chosen on the training side only.
        split: The split (its test side at the natural class distribution).
        scores: The test side's scores at ``threshold``, as it is and balanced.
    """

    fit: FitResult
    threshold: float
    split: Split
    scores: TransferResult


def natural_fit(
    title: str,
    table: FeatureTable,
    model: str = "xgboost",
    *,
    grouped: bool,
    quick: bool = False,
    seed: int = 0,
    n_jobs: int = 2,
    progress: Progress | None = None,
    group_by: GroupBy = "recording",
) -> NaturalFit:
    """Train on the natural class distribution and pick the threshold on the training side.

    What a user deploying a detector should do: split first, keep the training side as it is
    (legs a minority, as on the robot), grid-search on F1, then choose the decision threshold
    that maximises F1 on 5-fold out-of-fold predictions of the training rows, never looking at
    the test side. The test side is scored at that threshold, as it is and balanced.

    Args:
        title: What the experiment is, for the report.
        table: Labelled rows.
        model: Model name.
        grouped: Keep each group (``group_by``) on one side of the split.
        quick: Use the tiny grid.
        seed: Seed of everything.
        n_jobs: Parallel fits of the grid search and the out-of-fold predictions.
        progress: Called with a short message before each step.
        group_by: The groups of a grouped split: recordings, or blocks of scans.

    Returns:
        The fitted model, its threshold, the split and the held-out scores.
    """
    say = progress or (lambda _m: None)
    say(f"{title}: training {model} on the natural distribution")
    rows = labelled(table)
    if grouped:
        split = grouped_split(rows, seed=seed, group_by=group_by)
    else:
        split = stratified_split(rows, seed=seed)
    X, y = xy(split.train)
    fit = fit_model(model_spec(model), X, y, quick=quick, seed=seed, n_jobs=n_jobs)
    folds = StratifiedKFold(n_splits=5, shuffle=True, random_state=seed)
    oof = cross_val_predict(
        clone(fit.estimator), X, y, cv=folds, method="predict_proba", n_jobs=n_jobs
    )[:, 1]
    _, threshold = best_f1(y, np.clip(oof, 0.0, 1.0))
    scores = _score(title, fit, split.train, split.test, seed, threshold)
    return NaturalFit(fit, threshold, split, scores)


def finest_grouping(table: FeatureTable, seed: int = 0) -> GroupBy:
    """How a table is best held out: by recording where it can, else by blocks of scans.

    By recording when there are several recordings and some choice of whole ones puts both
    classes on both sides of the split.

    Args:
        table: Labelled rows (unknown ones are left out).
        seed: Seed of the split that is tried.

    Returns:
        ``recording`` or ``scan_block``.
    """
    rows = labelled(table)
    if np.unique(rows.recording).size < 2:
        return "scan_block"
    try:
        grouped_split(rows, seed=seed)
    except FeatureError:
        return "scan_block"  # no choice of whole recordings has both classes on both sides
    return "recording"


HELD_OUT_TITLES: dict[str, str] = {
    "recording": "held out by recording",
    "scan_block": "held out by blocks of scans",
}
"""The title of a held-out experiment by its grouping (:func:`finest_grouping`)."""
