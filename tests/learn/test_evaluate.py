"""Evaluation: metrics on cases worked by hand, range bands, best F1, errors, tables and figures."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread

from legdet.errors import FeatureError
from legdet.learn.evaluate import (
    PAPER_TABLE1,
    PAPER_TABLE2,
    PAPER_TABLE2_METRICS,
    PAPER_TABLE2_TIMING,
    RANGE_BANDS,
    Metrics,
    best_f1,
    evaluate,
    format_table,
    pr_curve,
)
from legdet.plot.metrics import plot_confusion, plot_f1_by_range, plot_importances, plot_pr_curves

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

Y = np.array([1, 1, 0, 0], np.int8)
P = np.array([0.9, 0.4, 0.6, 0.1])
R = np.array([1.0, 3.0, 5.0, 7.0])


def _metrics(f1: float, accuracy: float = 0.9, roc_auc: float | None = 0.95) -> Metrics:
    """Scores with chosen headline figures (the rest fixed)."""
    return Metrics(
        n=10,
        positives=5,
        accuracy=accuracy,
        precision=0.8,
        recall=0.7,
        f1=f1,
        roc_auc=roc_auc,
        pr_auc=roc_auc,
        confusion=((4, 1), (1, 4)),
        f1_by_range={"0-2": 0.9, "2-4": None, "4-6": 0.5, ">6": 0.0},
        range_counts={"0-2": 4, "2-4": 2, "4-6": 3, ">6": 1},
        threshold=0.5,
    )


def test_hand_worked_case() -> None:
    m = evaluate(Y, P, R)
    assert m.confusion == ((1, 1), (1, 1))
    assert (m.n, m.positives) == (4, 2)
    assert m.accuracy == pytest.approx(0.5)
    assert m.precision == pytest.approx(0.5)
    assert m.recall == pytest.approx(0.5)
    assert m.f1 == pytest.approx(0.5)
    # pairs (pos, neg) ranked right: (.9,.6) (.9,.1) (.4,.1) of 4
    assert m.roc_auc == pytest.approx(0.75)
    # precision at each leg's rank: 1/1 at .9, 2/3 at .4
    assert m.pr_auc == pytest.approx((1.0 + 2 / 3) / 2)
    assert m.threshold == 0.5


def test_range_bands() -> None:
    m = evaluate(Y, P, R)
    assert m.range_counts == {"0-2": 1, "2-4": 1, "4-6": 1, ">6": 1}
    # 0-2: a hit; 2-4: a miss; 4-6: a false alarm; >6: a true negative (undefined)
    assert m.f1_by_range == {"0-2": 1.0, "2-4": 0.0, "4-6": 0.0, ">6": None}
    assert [name for name, _, _ in RANGE_BANDS] == list(m.f1_by_range)


def test_band_edges_are_half_open() -> None:
    y = np.array([1, 1, 1, 1, 1], np.int8)
    m = evaluate(y, np.ones(5), np.array([0.0, 2.0, 4.0, 6.0, 60.0]))
    assert m.range_counts == {"0-2": 1, "2-4": 1, "4-6": 1, ">6": 2}


def test_threshold_is_inclusive() -> None:
    m = evaluate(Y, P, R, threshold=0.4)
    assert m.confusion == ((1, 1), (0, 2))
    assert m.f1 == pytest.approx(0.8)


def test_single_class_has_no_auc() -> None:
    m = evaluate(np.zeros(3, np.int8), np.array([0.1, 0.2, 0.7]), np.ones(3))
    assert m.roc_auc is None
    assert m.pr_auc is None
    assert m.confusion == ((2, 1), (0, 0))
    assert (m.precision, m.recall, m.f1) == (0.0, 0.0, 0.0)
    assert m.f1_by_range["0-2"] == 0.0
    assert m.f1_by_range["2-4"] is None


def test_as_dict_is_json() -> None:
    d = evaluate(Y, P, R).as_dict()
    back = json.loads(json.dumps(d))
    assert back["confusion"] == [[1, 1], [1, 1]]
    assert back["f1_by_range"][">6"] is None


def test_best_f1_and_curve() -> None:
    precision, recall, thresholds = pr_curve(Y, P)
    assert thresholds.tolist() == pytest.approx([0.1, 0.4, 0.6, 0.9])
    assert precision.tolist() == pytest.approx([0.5, 2 / 3, 0.5, 1.0, 1.0])
    assert recall.tolist() == pytest.approx([1.0, 1.0, 0.5, 0.5, 0.0])
    f1, threshold = best_f1(Y, P)
    assert f1 == pytest.approx(0.8)
    assert threshold == pytest.approx(0.4)
    assert evaluate(Y, P, R, threshold=threshold).f1 == pytest.approx(f1)


def test_best_f1_perfect_separation() -> None:
    f1, threshold = best_f1(np.array([0, 0, 1, 1], np.int8), np.array([0.1, 0.2, 0.7, 0.8]))
    assert f1 == pytest.approx(1.0)
    assert threshold == pytest.approx(0.7)


@pytest.mark.parametrize(
    ("y", "p", "r", "match"),
    [
        (Y, P[:3], R, "y_true has 4 samples, proba has 3"),
        (Y, P, R[:3], "ranges_m has 3 values"),
        (np.array([1, -1, 0, 0]), P, R, "label -1 at index 1"),
        (Y, np.array([0.9, 1.2, 0.6, 0.1]), R, r"proba 1\.2 at index 1"),
        (Y, np.array([0.9, np.nan, 0.6, 0.1]), R, "proba nan at index 1"),
        (Y, np.column_stack([1 - P, P]), R, r"1-D array.*predict_proba\(X\)\[:, 1\]"),
        (Y, P, np.array([1.0, -1.0, 2.0, 3.0]), r"range -1\.0 m at index 1"),
        (Y, P, np.array([1.0, np.inf, 2.0, 3.0]), "range inf m"),
        (np.array([], np.int8), np.array([]), np.array([]), "non-empty 1-D"),
    ],
)
def test_evaluate_errors(y: np.ndarray, p: np.ndarray, r: np.ndarray, match: str) -> None:
    with pytest.raises(FeatureError, match=match):
        evaluate(y, p, r)


def test_threshold_error() -> None:
    with pytest.raises(FeatureError, match=r"threshold 1\.5"):
        evaluate(Y, P, R, threshold=1.5)


def test_curve_needs_legs() -> None:
    with pytest.raises(FeatureError, match="best_f1: no legs"):
        best_f1(np.zeros(3, np.int8), np.array([0.1, 0.5, 0.9]))
    with pytest.raises(FeatureError, match="pr_curve: label 2 at index 0"):
        pr_curve(np.array([2, 0]), np.array([0.1, 0.5]))


def test_paper_tables() -> None:
    assert list(PAPER_TABLE1) == [
        "XGBoost",
        "Random Forest",
        "KNN",
        "SVM (kernel=rbf)",
        "AdaBoost",
        "SVM (kernel=linear)",
        "SVM (kernel=poly)",
    ]
    assert PAPER_TABLE1["Random Forest"] == (0.992, 0.990, 0.995, 0.992)
    assert set(PAPER_TABLE2) == {"XGBoost", "Random Forest", "KNN", "SVM (kernel=rbf)"}
    assert PAPER_TABLE2_METRICS["XGBoost"] == (0.9944, 0.9946, 0.9943, 0.9944)
    assert PAPER_TABLE2_TIMING["SVM (kernel=rbf)"] == (343.1, 12.7)


def test_format_table_sorts_and_bolds() -> None:
    rows = [
        ("KNN", _metrics(0.90, accuracy=0.95)),
        ("XGBoost", _metrics(0.99, roc_auc=None)),
        ("AdaBoost", _metrics(0.80)),
    ]
    text = format_table(rows, None)
    lines = text.splitlines()
    assert lines[0] == "| Model | Accuracy | Precision | Recall | F1-Score | ROC-AUC | PR-AUC |"
    body = [line for line in lines[2:] if line.startswith("| ")]
    assert [line.split(" | ")[0] for line in body] == ["| XGBoost", "| KNN", "| AdaBoost"]
    xgb, knn, ada = (line.split(" | ") for line in body)
    assert xgb[1:5] == ["0.900", "**0.800**", "**0.700**", "**0.990**"]
    assert knn[1] == "**0.950**"
    assert xgb[5] == "n/a"
    assert knn[5] == "**0.950**"
    assert ada[5] == "**0.950**"  # ties are all bold
    assert "paper" not in text


def test_format_table_with_paper() -> None:
    rows = [("XGBoost", _metrics(0.994)), ("Mine", _metrics(0.5))]
    text = format_table(rows, PAPER_TABLE1)
    xgb = next(line for line in text.splitlines() if line.startswith("| XGBoost"))
    assert "**0.994** (paper 0.994)" in xgb
    assert "(paper 0.993)" in xgb
    mine = next(line for line in text.splitlines() if line.startswith("| Mine"))
    assert "paper" not in mine
    four = format_table(rows, PAPER_TABLE2_METRICS, digits=4)
    assert "(paper 0.9944)" in four


def test_format_table_needs_rows() -> None:
    with pytest.raises(FeatureError, match="no rows"):
        format_table([], None)


def _check_png(path: Path) -> None:
    assert path.read_bytes()[:8] == PNG_SIGNATURE
    height, width = imread(path).shape[:2]
    assert height > 100
    assert width > 100
    assert [p.name for p in path.parent.iterdir()] == [path.name]  # no temporary left


def test_plots_write_pngs(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    y = rng.integers(0, 2, 200).astype(np.int8)
    scores = {
        "good": np.clip(y * 0.6 + rng.uniform(0, 0.4, 200), 0, 1),
        "bad": rng.uniform(0, 1, 200),
    }
    ranges = rng.uniform(0, 8, 200)
    by_model = {name: evaluate(y, p, ranges) for name, p in scores.items()}
    by_model["empty band"] = _metrics(0.5)
    curves = {name: pr_curve(y, p)[:2] for name, p in scores.items()}
    outputs = {
        "confusion": plot_confusion(by_model, tmp_path / "a" / "confusion.png"),
        "pr": plot_pr_curves(curves, tmp_path / "b" / "pr.png"),
        "range": plot_f1_by_range(by_model, tmp_path / "c" / "range.png"),
        "importance": plot_importances(
            {"forest": {"width": 0.5, "girth": 0.3, "n_points": 0.2}, "xgb": {"width": 1.0}},
            tmp_path / "d" / "importance.png",
        ),
    }
    for path in outputs.values():
        _check_png(path)


def test_plot_errors(tmp_path: Path) -> None:
    with pytest.raises(FeatureError, match="plot_confusion: nothing to plot"):
        plot_confusion({}, tmp_path / "x.png")
    with pytest.raises(FeatureError, match="a: precision"):
        plot_pr_curves({"a": (np.ones(3), np.ones(2))}, tmp_path / "x.png")
    with pytest.raises(FeatureError, match="m: non-finite importance w=nan"):
        plot_importances({"m": {"w": float("nan")}}, tmp_path / "x.png")
    with pytest.raises(FeatureError, match="m: no features"):
        plot_importances({"m": {}}, tmp_path / "x.png")
    assert not list(tmp_path.iterdir())
