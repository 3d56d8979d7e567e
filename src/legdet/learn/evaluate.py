"""Evaluation of a leg classifier: the paper's metrics (Table 1), per-range F1 and tables.

A sample is predicted a leg when its probability is at least the threshold (``proba >= t``), the
rule of :func:`sklearn.metrics.precision_recall_curve`, so a threshold from :func:`best_f1` gives
the same F1 in :func:`evaluate`. (scikit-learn's and XGBoost's ``predict`` call a probability of
exactly 0.5 "not a leg"; only such ties differ.)

Its figures are drawn by :mod:`legdet.plot.metrics`.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from sklearn import metrics as skm

from legdet.errors import FeatureError

__all__ = [
    "PAPER_TABLE1",
    "PAPER_TABLE2",
    "PAPER_TABLE2_METRICS",
    "PAPER_TABLE2_TIMING",
    "RANGE_BANDS",
    "Metrics",
    "best_f1",
    "evaluate",
    "format_table",
    "pr_curve",
]

RANGE_BANDS: tuple[tuple[str, float, float], ...] = (
    ("0-2", 0.0, 2.0),
    ("2-4", 2.0, 4.0),
    ("4-6", 4.0, 6.0),
    (">6", 6.0, math.inf),
)
"""Range bands (name, low, high) in metres; a band holds ranges ``low <= r < high``."""

PAPER_TABLE1: dict[str, tuple[float, float, float, float]] = {
    "XGBoost": (0.994, 0.994, 0.993, 0.994),
    "Random Forest": (0.992, 0.990, 0.995, 0.992),
    "KNN": (0.992, 0.991, 0.993, 0.992),
    "SVM (kernel=rbf)": (0.990, 0.990, 0.990, 0.990),
    "AdaBoost": (0.981, 0.977, 0.985, 0.981),
    "SVM (kernel=linear)": (0.966, 0.946, 0.989, 0.967),
    "SVM (kernel=poly)": (0.963, 0.957, 0.969, 0.963),
}
"""The paper's Table 1 (simulated data): model -> (accuracy, precision, recall, F1)."""

PAPER_TABLE2: dict[str, tuple[float, float, float, float, float, float]] = {
    "XGBoost": (0.9944, 0.9946, 0.9943, 0.9944, 2.0, 0.4),  # paper: XGB
    "Random Forest": (0.9941, 0.9953, 0.9928, 0.9941, 23.1, 1.6),  # paper: RandomForest
    "KNN": (0.9930, 0.9946, 0.9914, 0.9930, 57.4, 4.8),  # paper: KNeighbors
    "SVM (kernel=rbf)": (0.9914, 0.9960, 0.9867, 0.9913, 343.1, 12.7),  # paper: SVC (kernel=rbf)
}
"""The paper's Table 2 (real data): model -> (accuracy, precision, recall, F1, mean ms, std ms).

The times are per batch of 1,000 samples, on the paper's laptop (Intel Core i7-12650H).
"""

PAPER_TABLE2_METRICS: dict[str, tuple[float, float, float, float]] = {
    name: row[:4] for name, row in PAPER_TABLE2.items()
}
"""Table 2's metrics in Table 1's order, for :func:`format_table`."""

PAPER_TABLE2_TIMING: dict[str, tuple[float, float]] = {
    name: row[4:] for name, row in PAPER_TABLE2.items()
}
"""Table 2's inference times (mean ms, std ms), for
:func:`legdet.experiments.timing.format_timing`."""


@dataclass(frozen=True)
class Metrics:
    """The scores of one classifier on one test set.

    Precision, recall and F1 are 0.0 where undefined (nothing predicted a leg, no legs), as
    scikit-learn's ``zero_division=0``. ROC-AUC and PR-AUC need both classes: they are ``None``
    when the test set holds one class only.

    Attributes:
        n: Number of samples.
        positives: Number of legs (label 1).
        accuracy: Fraction of samples predicted right.
        precision: tp / (tp + fp).
        recall: tp / (tp + fn).
        f1: Harmonic mean of precision and recall.
        roc_auc: Area under the ROC curve, or None with one class only.
        pr_auc: Average precision (area under the precision-recall curve), or None likewise.
        confusion: ((tn, fp), (fn, tp)).
        f1_by_range: F1 per band of :data:`RANGE_BANDS`; None where a band has no legs and no
            predicted legs (then F1 is undefined).
        range_counts: Number of samples per band.
        threshold: Probability at or above which a sample is predicted a leg.
    """

    n: int
    positives: int
    accuracy: float
    precision: float
    recall: float
    f1: float
    roc_auc: float | None
    pr_auc: float | None
    confusion: tuple[tuple[int, int], tuple[int, int]]
    f1_by_range: dict[str, float | None]
    range_counts: dict[str, int]
    threshold: float

    def as_dict(self) -> dict[str, object]:
        """Return the scores as plain data, for JSON."""
        return asdict(self)


def _check(
    y_true: ArrayLike, proba: ArrayLike, where: str
) -> tuple[NDArray[np.int8], NDArray[np.float64]]:
    """Return labels and probabilities as 1-D arrays, or raise naming what is wrong."""
    y = np.asarray(y_true)
    p = np.asarray(proba)
    if y.ndim != 1 or y.size == 0:
        msg = f"{where}: y_true must be a non-empty 1-D array of labels, got shape {y.shape}"
        raise FeatureError(msg)
    if p.ndim != 1:
        hint = " (pass predict_proba(X)[:, 1])" if p.ndim == 2 else ""
        msg = f"{where}: proba must be a 1-D array (n,), got shape {p.shape}{hint}"
        raise FeatureError(msg)
    if p.size != y.size:
        msg = f"{where}: y_true has {y.size} samples, proba has {p.size}; expected one each"
        raise FeatureError(msg)
    bad = ~np.isin(y, (0, 1))
    if bad.any():
        i = int(np.argmax(bad))
        msg = (
            f"{where}: label {y[i].item()!r} at index {i}; "
            "expected 0 or 1 (drop unknown rows first)"
        )
        raise FeatureError(msg)
    try:
        p = p.astype(np.float64)
    except (TypeError, ValueError) as err:
        msg = f"{where}: proba of dtype {p.dtype} is not numeric"
        raise FeatureError(msg) from err
    bad = ~(np.isfinite(p) & (p >= 0.0) & (p <= 1.0))
    if bad.any():
        i = int(np.argmax(bad))
        msg = f"{where}: proba {p[i]} at index {i}; expected a finite probability in [0, 1]"
        raise FeatureError(msg)
    return y.astype(np.int8), p


def _f1(tp: int, fp: int, fn: int) -> float | None:
    """F1 from counts, None when there are no legs and no predicted legs."""
    denominator = 2 * tp + fp + fn
    return None if denominator == 0 else 2 * tp / denominator


def evaluate(
    y_true: NDArray[np.int8],
    proba: NDArray[np.floating],
    ranges_m: NDArray[np.floating],
    threshold: float = 0.5,
) -> Metrics:
    """Score predicted leg probabilities against the true labels.

    Args:
        y_true: True labels (n,), 1 leg and 0 not a leg.
        proba: Predicted probability of a leg (n,), in [0, 1].
        ranges_m: Distance of each segment from the sensor (n,), metres (``FeatureTable.range``).
        threshold: Probability at or above which a sample is predicted a leg, in [0, 1].

    Returns:
        The scores (see :class:`Metrics` for the undefined cases).

    Raises:
        FeatureError: If the arrays differ in length or shape, a label is not 0 or 1, a
            probability is not finite in [0, 1], a range is negative or not finite, or the
            threshold is outside [0, 1].
    """
    y, p = _check(y_true, proba, "evaluate")
    r = np.asarray(ranges_m, dtype=np.float64).reshape(-1)
    if r.size != y.size:
        msg = f"evaluate: ranges_m has {r.size} values, y_true has {y.size}; expected one each"
        raise FeatureError(msg)
    bad = ~(np.isfinite(r) & (r >= 0.0))
    if bad.any():
        i = int(np.argmax(bad))
        msg = f"evaluate: range {r[i]} m at index {i}; expected a finite distance >= 0"
        raise FeatureError(msg)
    if not 0.0 <= threshold <= 1.0:
        msg = f"evaluate: threshold {threshold}; expected a probability in [0, 1]"
        raise FeatureError(msg)
    pred = (p >= threshold).astype(np.int8)
    (tn, fp), (fn, tp) = skm.confusion_matrix(y, pred, labels=[0, 1]).tolist()
    has_both = 0 < int(y.sum()) < y.size
    f1_by_range: dict[str, float | None] = {}
    range_counts: dict[str, int] = {}
    for name, low, high in RANGE_BANDS:
        band = (r >= low) & (r < high)
        yb, pb = y[band] == 1, pred[band] == 1
        range_counts[name] = int(band.sum())
        f1_by_range[name] = _f1(int((yb & pb).sum()), int((~yb & pb).sum()), int((yb & ~pb).sum()))
    return Metrics(
        n=int(y.size),
        positives=int(y.sum()),
        accuracy=float(skm.accuracy_score(y, pred)),
        precision=float(skm.precision_score(y, pred, zero_division=0.0)),
        recall=float(skm.recall_score(y, pred, zero_division=0.0)),
        f1=float(skm.f1_score(y, pred, zero_division=0.0)),
        roc_auc=float(skm.roc_auc_score(y, p)) if has_both else None,
        pr_auc=float(skm.average_precision_score(y, p)) if has_both else None,
        confusion=((int(tn), int(fp)), (int(fn), int(tp))),
        f1_by_range=f1_by_range,
        range_counts=range_counts,
        threshold=float(threshold),
    )


def _pr_curve(
    y_true: ArrayLike, proba: ArrayLike, where: str
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Do the work of :func:`pr_curve`, naming ``where`` in errors."""
    y, p = _check(y_true, proba, where)
    if not y.any():
        msg = f"{where}: no legs (label 1) among {y.size} samples; recall is undefined"
        raise FeatureError(msg)
    precision, recall, thresholds = skm.precision_recall_curve(y, p)
    return (
        np.asarray(precision, np.float64),
        np.asarray(recall, np.float64),
        np.asarray(thresholds, np.float64),
    )


def pr_curve(
    y_true: NDArray[np.int8], proba: NDArray[np.floating]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Compute the precision-recall curve (``sklearn.metrics.precision_recall_curve``).

    Args:
        y_true: True labels (n,), 1 leg and 0 not a leg.
        proba: Predicted probability of a leg (n,), in [0, 1].

    Returns:
        Precision (k + 1,), recall (k + 1,) and the increasing thresholds (k,): entry ``i`` holds
        for ``proba >= thresholds[i]``; the last point is precision 1, recall 0.

    Raises:
        FeatureError: If the inputs are invalid (as in :func:`evaluate`) or hold no legs.
    """
    return _pr_curve(y_true, proba, "pr_curve")


def best_f1(y_true: NDArray[np.int8], proba: NDArray[np.floating]) -> tuple[float, float]:
    """Find the peak F1 over all thresholds.

    Args:
        y_true: True labels (n,), 1 leg and 0 not a leg.
        proba: Predicted probability of a leg (n,), in [0, 1].

    Returns:
        The peak F1 and the lowest threshold reaching it (use it as ``proba >= threshold``).

    Raises:
        FeatureError: If the inputs are invalid or hold no legs (see :func:`pr_curve`).
    """
    precision, recall, thresholds = _pr_curve(y_true, proba, "best_f1")
    p, r = precision[:-1], recall[:-1]
    total = p + r
    f1 = np.divide(2 * p * r, total, out=np.zeros_like(total), where=total > 0)
    i = int(np.argmax(f1))
    return float(f1[i]), float(thresholds[i])


def format_table(
    rows: list[tuple[str, Metrics]],
    paper: dict[str, tuple[float, float, float, float]] | None = None,
    *,
    digits: int = 3,
) -> str:
    """Write the scores as a Markdown table in the layout of the paper's Table 1.

    Rows are sorted by F1, best first (ties keep their order); the best value of each column is
    bold (compared as printed). With ``paper``, the paper's figure follows ours in parentheses
    for each model it lists, e.g. ``**0.994** (paper 0.994)``.

    Args:
        rows: (model label, scores) pairs.
        paper: Model label -> the paper's (accuracy, precision, recall, F1), e.g.
            :data:`PAPER_TABLE1`; labels it lacks get ours alone.
        digits: Decimals printed.

    Returns:
        The table, then a line explaining the marks.

    Raises:
        FeatureError: If there are no rows.
    """
    if not rows:
        msg = "format_table: no rows to tabulate; expected at least one (model, Metrics) pair"
        raise FeatureError(msg)
    ordered = sorted(rows, key=lambda row: -row[1].f1)
    columns = ("Accuracy", "Precision", "Recall", "F1-Score", "ROC-AUC", "PR-AUC")
    values: list[tuple[float | None, ...]] = [
        (m.accuracy, m.precision, m.recall, m.f1, m.roc_auc, m.pr_auc) for _, m in ordered
    ]
    best = [
        max((round(v, digits) for v in column if v is not None), default=None)
        for column in zip(*values, strict=True)
    ]
    lines = [
        "| Model | " + " | ".join(columns) + " |",
        "|---|" + "---:|" * len(columns),
    ]
    for (name, _), row in zip(ordered, values, strict=True):
        theirs = paper.get(name) if paper else None
        cells = []
        for c, value in enumerate(row):
            if value is None:
                cells.append("n/a")
                continue
            text = f"{value:.{digits}f}"
            if round(value, digits) == best[c]:
                text = f"**{text}**"
            if theirs is not None and c < len(theirs):
                text += f" (paper {theirs[c]:.{digits}f})"
            cells.append(text)
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    note = "Sorted by F1; bold: the best of each column"
    if paper:
        note += "; in parentheses: the paper's figure"
    lines += ["", note + "; n/a: undefined with one class only."]
    return "\n".join(lines) + "\n"
