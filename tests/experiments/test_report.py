"""Rendering experiments: Markdown tables, plain data for JSON, plots, hard negatives, AUC."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from numpy.typing import NDArray
from sklearn.dummy import DummyClassifier
from sklearn.metrics import roc_auc_score
from sklearn.pipeline import Pipeline

from legdet.config import Config
from legdet.errors import FeatureError
from legdet.experiments.protocols import ModelResult, TransferResult, paper_table, within
from legdet.experiments.report import (
    feature_auc,
    hard_negatives,
    model_results_data,
    plots,
    table1_markdown,
    table2_markdown,
    timing_markdown,
    transfer_data,
    transfer_markdown,
)
from legdet.experiments.timing import InferenceTime
from legdet.features.table import FeatureTable
from legdet.learn.evaluate import PAPER_TABLE1, PAPER_TABLE2, Metrics, evaluate, pr_curve
from legdet.learn.train import FitResult
from legdet.sim.labels import labelled_features
from legdet.sim.scenarios import make_scenario
from legdet.sim.simulate import simulate

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
LABELS = {"xgboost": "XGBoost", "knn": "KNN", "lightgbm": "LightGBM", "adaboost": "AdaBoost"}
Y = np.array([1, 1, 1, 1, 1, 0, 0, 0, 0, 0], np.int8)
RANGES = np.linspace(0.5, 7.5, Y.size)


def _metrics(n_missed: int, y: NDArray[np.int8] = Y) -> Metrics:
    """Scores of a classifier that misses the first ``n_missed`` legs and is right otherwise."""
    proba = np.where(y == 1, 0.9, 0.2)
    proba[np.flatnonzero(y == 1)[:n_missed]] = 0.3
    return evaluate(y, proba, RANGES[: y.size])


def _fit(name: str) -> FitResult:
    return FitResult(
        name=name,
        label=LABELS[name],
        estimator=Pipeline([("clf", DummyClassifier())]),
        best_params={"clf__strategy": "prior"},
        cv_f1=0.5,
        grid_size=1,
        search_rows=10,
        train_rows=10,
        seconds=0.1,
    )


def _timing(label: str, mean_ms: float) -> InferenceTime:
    return InferenceTime(
        model=label,
        mean_ms=mean_ms,
        std_ms=0.25,
        n_splits=19,
        batch=1000,
        machine={"cpu": "Test CPU", "cores": "2"},
    )


def _result(
    name: str, n_missed: int, *, timed: bool = False, importance: dict[str, float] | None = None
) -> ModelResult:
    proba = np.where(Y == 1, 0.9 - 0.1 * n_missed, 0.2)
    precision, recall, _ = pr_curve(Y, proba)
    return ModelResult(
        fit=_fit(name),
        metrics=_metrics(n_missed),
        precision=precision,
        recall=recall,
        timing=_timing(LABELS[name], 1.0 + n_missed) if timed else None,
        importance=importance,
        test_proba=proba,
    )


def _transfer(title: str, legs: int, not_legs: int, natural: Metrics) -> TransferResult:
    precision, recall, _ = pr_curve(Y, np.where(Y == 1, 0.8, 0.3))
    return TransferResult(
        title=title,
        model="XGBoost",
        train_counts={"legs": legs, "not_legs": legs, "unknown": 0},
        test_counts={"legs": legs, "not_legs": not_legs, "unknown": 0},
        balanced=_metrics(0),
        natural=natural,
        natural_best_f1=0.9,
        natural_best_threshold=0.35,
        precision=precision,
        recall=recall,
    )


def _rows(markdown: str) -> list[list[str]]:
    """The cells of each body row of the first Markdown table in ``markdown``."""
    lines = [line for line in markdown.splitlines() if line.startswith("|")]
    return [[c.strip() for c in line.strip("|").split("|")] for line in lines[2:]]


def _header(markdown: str) -> list[str]:
    first = next(line for line in markdown.splitlines() if line.startswith("|"))
    return [c.strip() for c in first.strip("|").split("|")]


def _table(
    columns: tuple[str, ...], values: list[list[float]], label: list[int], feature_set: str
) -> FeatureTable:
    n = len(label)
    return FeatureTable(
        feature_set=feature_set,
        columns=columns,
        values=np.array(values, np.float64).reshape(n, len(columns)),
        source=np.full(n, "sim"),
        recording=np.full(n, "r"),
        scan_index=np.arange(n),
        segment_index=np.zeros(n, np.int64),
        stamp=np.arange(n, dtype=np.float64),
        x=np.ones(n),
        y=np.zeros(n),
        range=np.ones(n),
        label=np.array(label, np.int8),
    )


# --- Table 1 and timing ---------------------------------------------------------------------


def test_table1_sorts_by_f1_and_gives_the_papers_figures() -> None:
    results = {
        "knn": _result("knn", 3),
        "xgboost": _result("xgboost", 1),
        "lightgbm": _result("lightgbm", 0),
    }
    text = table1_markdown(results)
    rows = _rows(text)
    assert [r[0] for r in rows] == ["LightGBM", "XGBoost", "KNN"]
    by_label = {r[0]: " | ".join(r[1:]) for r in rows}
    for label in ("XGBoost", "KNN"):
        for figure in PAPER_TABLE1[label]:
            assert f"(paper {figure:.3f})" in by_label[label]
    assert "paper" not in by_label["LightGBM"]  # not in the paper's table
    f1 = {r[0]: r[4] for r in rows}
    assert f1["KNN"].startswith(f"{results['knn'].metrics.f1:.3f}")
    assert f1["LightGBM"] == "**1.000**"


def test_table1_needs_a_model() -> None:
    with pytest.raises(FeatureError, match="no rows"):
        table1_markdown({})


def test_timing_gives_ours_beside_the_papers() -> None:
    results = {
        "xgboost": _result("xgboost", 0, timed=True),
        "lightgbm": _result("lightgbm", 1, timed=True),
        "knn": _result("knn", 2),
    }
    text = timing_markdown(results)
    rows = _rows(text)
    assert [r[0] for r in rows] == ["XGBoost", "LightGBM"]  # KNN was not timed
    assert rows[0][1] == "**1.0** (paper 2.0)"
    assert rows[0][2] == "**0.2** (paper 0.4)"
    assert "paper" not in rows[1][1]
    assert "19 batches of 1,000 rows" in text
    assert "Test CPU, 2 cores" in text


def test_table2_has_the_papers_layout_and_figures() -> None:
    results = {
        "knn": _result("knn", 2, timed=True),
        "xgboost": _result("xgboost", 0, timed=True),
        "lightgbm": _result("lightgbm", 1),
    }
    text = table2_markdown(results)
    assert _header(text) == [
        "Model", "F1-Score", "Accuracy", "Precision", "Recall", "Mean (ms)", "STD (ms)"
    ]  # fmt: skip
    rows = _rows(text)
    assert [r[0] for r in rows] == ["XGBoost", "LightGBM", "KNN"]  # by F1
    accuracy, _, _, f1, mean_ms, std_ms = PAPER_TABLE2["XGBoost"]
    assert rows[0][1] == f"**1.0000** (paper {f1:.4f})"
    assert rows[0][2] == f"**1.0000** (paper {accuracy:.4f})"
    assert rows[0][5] == f"**1.0** (paper {mean_ms:.1f})"  # the fastest is bold
    assert rows[0][6] == f"**0.2** (paper {std_ms:.1f})"
    assert rows[2][5] == "3.0 (paper 57.4)"
    assert rows[1][5] == "n/a"  # LightGBM was not timed, and is not in the paper's table
    assert "paper" not in rows[1][1]
    with pytest.raises(FeatureError, match="no results"):
        table2_markdown({})


def test_timing_without_measurements_says_so() -> None:
    assert timing_markdown({"knn": _result("knn", 0)}) == "(inference time not measured)"


# --- transfers -------------------------------------------------------------------------------


def test_transfer_markdown_has_one_row_per_experiment() -> None:
    one_class = _metrics(0, np.ones(4, np.int8))
    assert one_class.pr_auc is None
    results = [
        _transfer("sim to real", 1234, 56789, _metrics(2)),
        _transfer("real, grouped", 12, 30, one_class),
        _transfer("real, stratified", 40, 400, _metrics(1)),
    ]
    text = transfer_markdown(results)
    header = _header(text)
    rows = _rows(text)
    assert [r[0] for r in rows] == ["sim to real", "real, grouped", "real, stratified"]
    for row in rows:
        assert len(row) == len(header)
        assert row[1] == "XGBoost"
    assert rows[0][2] == "1,234 / 1,234"
    assert rows[0][3] == "1,234 / 56,789"
    assert f"{results[0].natural.f1:.3f}" in rows[0]
    assert f"{results[0].balanced.f1:.3f}" in rows[0]
    assert "0.900 (0.35)" in rows[0]
    assert "n/a" in rows[1]  # PR-AUC of a test side with one class


def test_transfer_markdown_of_nothing_is_the_header() -> None:
    assert len(transfer_markdown([]).splitlines()) == 2


# --- plain data for metrics.json --------------------------------------------------------------


@pytest.fixture(scope="module")
def fitted() -> tuple[dict[str, ModelResult], list[TransferResult]]:
    """Real results of a tiny run: Table 1 with two models, one honest-protocol experiment."""
    config = Config()
    table = FeatureTable.concatenate(
        [
            labelled_features(simulate(make_scenario(name, 0, 20), config.sim), config)
            for name in ("group", "objects")
        ]
    )
    results, _ = paper_table(table, ["xgboost", "knn"], quick=True, n_jobs=1)
    transfers = [within("sim", table, "knn", grouped=False, quick=True, n_jobs=1)]
    return results, transfers


def test_model_results_data_is_json(
    fitted: tuple[dict[str, ModelResult], list[TransferResult]],
) -> None:
    results, _ = fitted
    data = json.loads(json.dumps(model_results_data(results)))
    assert list(data) == ["xgboost", "knn"]
    xgb = data["xgboost"]
    assert xgb["label"] == "XGBoost"
    assert xgb["paper"] == dict(
        zip(("accuracy", "precision", "recall", "f1"), PAPER_TABLE1["XGBoost"], strict=True)
    )
    assert xgb["metrics"]["f1"] == results["xgboost"].metrics.f1
    assert xgb["metrics"]["confusion"] == [list(r) for r in results["xgboost"].metrics.confusion]
    assert xgb["inference_time"]["n_splits"] == 19
    assert xgb["grid_size"] == 2
    assert xgb["train_rows"] == results["xgboost"].fit.train_rows
    assert set(xgb["best_params"]) == set(results["xgboost"].fit.best_params)
    assert sum(xgb["importance"].values()) == pytest.approx(1.0)
    assert data["knn"]["importance"] is None


def test_model_results_data_of_models_outside_table1() -> None:
    data = json.loads(json.dumps(model_results_data({"lightgbm": _result("lightgbm", 0)})))
    assert data["lightgbm"]["paper"] is None
    assert data["lightgbm"]["inference_time"] is None


def test_transfer_data_is_json(
    fitted: tuple[dict[str, ModelResult], list[TransferResult]],
) -> None:
    _, transfers = fitted
    data = json.loads(json.dumps(transfer_data(transfers)))
    assert len(data) == 1
    (row,) = data
    assert row["title"] == "sim"
    assert row["model"] == "KNN"
    assert row["test_counts"] == transfers[0].test_counts
    assert row["natural"]["n"] == transfers[0].natural.n
    assert row["balanced"]["f1"] == transfers[0].balanced.f1
    assert 0.0 <= row["natural_best_f1"] <= 1.0


# --- plots -----------------------------------------------------------------------------------


def test_plots_writes_png_files(tmp_path: Path) -> None:
    results = {
        "xgboost": _result("xgboost", 0, importance={"width": 0.7, "radius": 0.3}),
        "knn": _result("knn", 2),
    }
    transfers = [_transfer("sim to real", 10, 100, _metrics(1))]
    files = plots(results, transfers, tmp_path / "figures")
    assert set(files) == {"confusion", "pr_curves", "f1_by_range", "importances", "pr_natural"}
    for path in files.values():
        assert path.parent == tmp_path / "figures"
        assert path.suffix == ".png"
        assert path.read_bytes().startswith(PNG_SIGNATURE)


def test_plots_leave_out_what_is_missing(tmp_path: Path) -> None:
    files = plots({"knn": _result("knn", 1)}, [], tmp_path)
    assert set(files) == {"confusion", "pr_curves", "f1_by_range"}
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in files.values())


def test_plots_of_nothing_is_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(FeatureError, match="nothing to plot"):
        plots({}, [], tmp_path)


# --- hard negatives --------------------------------------------------------------------------

PAPER_LIKE = ("width", "radius", "n_points")


def test_hard_negatives_counts_leg_like_not_legs() -> None:
    table = _table(
        PAPER_LIKE,
        [
            [0.10, 0.05, 5],  # not a leg, leg-like
            [0.05, 0.20, 5],  # not a leg, leg-like at both bounds
            [0.25, 0.03, 5],  # not a leg, leg-like at the other bounds
            [0.50, 0.05, 5],  # not a leg, too wide
            [0.10, 0.50, 5],  # not a leg, too flat
            [0.04, 0.05, 5],  # not a leg, too narrow
            [0.10, 0.05, 5],  # a leg
            [0.10, 0.05, 5],  # unknown, leg-like
        ],
        [0, 0, 0, 0, 0, 0, 1, -1],
        "paper",
    )
    assert hard_negatives(table) == {"not_legs": 6, "leg_like_not_legs": 3, "legs": 1}


def test_hard_negatives_of_other_features_is_empty() -> None:
    table = _table(("a", "b"), [[0.1, 0.05], [0.2, 0.1]], [0, 1], "custom")
    assert hard_negatives(table) == {}


# --- feature AUC -----------------------------------------------------------------------------


def test_feature_auc_of_a_perfect_feature() -> None:
    labels = np.array([0, 0, 0, 1, 1], np.int8)
    values = np.array([0.1, 0.2, 0.3, 0.4, 0.5])
    assert feature_auc(values, labels) == 1.0
    assert feature_auc(-values, labels) == 0.0


def test_feature_auc_of_a_constant_is_one_half() -> None:
    labels = np.array([0, 1, 0, 1, 1], np.int8)
    assert feature_auc(np.full(5, 3.0), labels) == 0.5


def test_feature_auc_of_one_class_is_nan() -> None:
    assert math.isnan(feature_auc(np.arange(4.0), np.ones(4, np.int8)))
    assert math.isnan(feature_auc(np.arange(4.0), np.array([0, 0, -1, -1], np.int8)))


def test_feature_auc_by_hand_and_ignoring_unknown_rows() -> None:
    values = np.array([1.0, 2.0, 3.0, 4.0, 100.0, -100.0])
    labels = np.array([0, 1, 0, 1, -1, -1], np.int8)
    # legs at ranks 2 and 4 of the four labelled rows: (2 + 4 - 3) / (2 * 2)
    assert feature_auc(values, labels) == 0.75


def test_feature_auc_agrees_with_sklearn() -> None:
    rng = np.random.default_rng(1)
    labels = rng.integers(0, 2, 300).astype(np.int8)
    values = rng.normal(size=300) + labels + np.round(rng.normal(size=300))  # with ties
    values = np.round(values, 1)
    assert feature_auc(values, labels) == pytest.approx(roc_auc_score(labels, values))
