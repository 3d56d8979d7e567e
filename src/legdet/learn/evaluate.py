"""Evaluation of a leg classifier: the paper's metrics (Table 1), per-range F1, tables and figures.

A sample is predicted a leg when its probability is at least the threshold (``proba >= t``), the
rule of :func:`sklearn.metrics.precision_recall_curve`, so a threshold from :func:`best_f1` gives
the same F1 in :func:`evaluate`. (scikit-learn's and XGBoost's ``predict`` call a probability of
exactly 0.5 "not a leg"; only such ties differ.)

The plot helpers import matplotlib when called, so the evaluation itself never does.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray
from sklearn import metrics as skm

from legdet.errors import FeatureError

if TYPE_CHECKING:
    from matplotlib.figure import Figure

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
    "plot_confusion",
    "plot_f1_by_range",
    "plot_importances",
    "plot_pr_curves",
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
"""Table 2's inference times (mean ms, std ms), for :func:`legdet.learn.timing.format_timing`."""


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


def _new_figure(size_in: tuple[float, float]) -> Figure:
    """Make an empty figure on an Agg canvas (no pyplot state)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: PLC0415
    from matplotlib.figure import Figure  # noqa: PLC0415

    from legdet.plot.map import DPI  # noqa: PLC0415

    fig = Figure(figsize=size_in, dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Figure, out: Path) -> Path:
    """Write the figure as PNG at ``out``, atomically (``legdet.io.atomic.atomic_write``)."""
    from legdet.plot.map import save_png  # noqa: PLC0415

    return save_png(fig, Path(out))


def _require(items: dict[str, object], where: str) -> None:
    if not items:
        msg = f"{where}: nothing to plot; expected at least one model"
        raise FeatureError(msg)


def plot_confusion(metrics_by_model: dict[str, Metrics], out: Path) -> Path:
    """Draw one small confusion matrix per model (colour: fraction of the true class).

    Args:
        metrics_by_model: Model label -> scores.
        out: PNG file to write; missing folders are created.

    Returns:
        ``out``.

    Raises:
        FeatureError: If there are no models.
        DataFileError: If the file cannot be written.
    """
    _require(dict(metrics_by_model), "plot_confusion")
    n = len(metrics_by_model)
    ncols = min(n, 4)
    nrows = math.ceil(n / ncols)
    fig = _new_figure((2.8 * ncols, 2.7 * nrows))
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
    for ax, (name, m) in zip(axes, metrics_by_model.items(), strict=False):
        counts = np.array(m.confusion, dtype=np.float64)
        totals = counts.sum(axis=1, keepdims=True)
        share = np.divide(counts, totals, out=np.zeros_like(counts), where=totals > 0)
        ax.imshow(share, cmap="Blues", vmin=0.0, vmax=1.0)
        for (i, j), count in np.ndenumerate(counts):
            colour = "white" if share[i, j] > 0.5 else "black"
            ax.text(j, i, f"{int(count)}", ha="center", va="center", color=colour)
        ax.set_xticks([0, 1], ["not leg", "leg"])
        ax.set_yticks([0, 1], ["not leg", "leg"])
        ax.set_xlabel("predicted")
        ax.set_ylabel("true")
        ax.set_title(f"{name}\nF1 {m.f1:.3f}", fontsize="medium")
    for ax in axes[n:]:
        ax.set_axis_off()
    return _save(fig, out)


def plot_pr_curves(
    curves: dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]], out: Path
) -> Path:
    """Draw precision-recall curves, in full and zoomed on the top-right corner.

    The zoom reaches down to just below the lowest precision or recall at any curve's peak F1.

    Args:
        curves: Model label -> (precision, recall), the first two arrays of :func:`pr_curve`.
        out: PNG file to write; missing folders are created.

    Returns:
        ``out``.

    Raises:
        FeatureError: If there are no curves or a curve's arrays differ in shape.
        DataFileError: If the file cannot be written.
    """
    _require(dict(curves), "plot_pr_curves")
    fig = _new_figure((10.0, 4.5 + 0.22 * len(curves)))
    full, zoom = fig.subplots(1, 2)
    low = 1.0
    for name, (precision, recall) in curves.items():
        p, r = np.asarray(precision, np.float64), np.asarray(recall, np.float64)
        if p.ndim != 1 or p.size == 0 or p.shape != r.shape:
            msg = f"plot_pr_curves: {name}: precision {p.shape} and recall {r.shape} differ"
            raise FeatureError(msg)
        for ax in (full, zoom):
            ax.step(r, p, where="post", label=name)
        peak = int(np.argmax(2 * p * r / np.maximum(p + r, 1e-12)))
        low = min(low, float(p[peak]), float(r[peak]))
    low = max(0.0, math.floor((low - 0.02) * 50) / 50)
    for ax, lim, title in ((full, 0.0, "precision-recall"), (zoom, low, "zoom at peak F1")):
        ax.set_xlim(lim, 1.005)
        ax.set_ylim(lim, 1.005)
        ax.set_xlabel("recall")
        ax.set_ylabel("precision")
        ax.set_title(title)
        ax.grid(visible=True, color="0.9")
    handles, labels = full.get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", fontsize="small")
    return _save(fig, out)


def plot_f1_by_range(metrics_by_model: dict[str, Metrics], out: Path) -> Path:
    """Draw F1 per range band, one bar per model in each band ("n/a" where undefined).

    Args:
        metrics_by_model: Model label -> scores.
        out: PNG file to write; missing folders are created.

    Returns:
        ``out``.

    Raises:
        FeatureError: If there are no models.
        DataFileError: If the file cannot be written.
    """
    _require(dict(metrics_by_model), "plot_f1_by_range")
    bands = [name for name, _, _ in RANGE_BANDS]
    n = len(metrics_by_model)
    width = 0.8 / n
    fig = _new_figure((max(6.0, 1.2 + 0.5 * n * len(bands)), 4.5))
    ax = fig.add_subplot()
    x = np.arange(len(bands), dtype=np.float64)
    for k, (name, m) in enumerate(metrics_by_model.items()):
        offset = x - 0.4 + width * (k + 0.5)
        f1 = [m.f1_by_range.get(band) for band in bands]
        heights = [math.nan if v is None else v for v in f1]
        bars = ax.bar(offset, heights, width, label=name)
        labels = ["" if v is None else f"{v:.3f}" for v in f1]
        ax.bar_label(bars, labels=labels, rotation=90, fontsize="x-small", padding=2)
        for xi, v in zip(offset, f1, strict=True):
            if v is None:
                ax.text(xi, 0.01, "n/a", rotation=90, ha="center", va="bottom", fontsize="x-small")
    counts = {tuple(m.range_counts.get(b, 0) for b in bands) for m in metrics_by_model.values()}
    ticks = [f"{band} m" for band in bands]
    if len(counts) == 1:
        ticks = [f"{t}\nn={c}" for t, c in zip(ticks, next(iter(counts)), strict=True)]
    ax.set_xticks(x, ticks)
    ax.set_ylim(0.0, 1.15)
    ax.set_ylabel("F1")
    ax.set_title("F1 by range from the sensor")
    ax.legend(loc="lower left", fontsize="small", ncols=min(n, 4))
    return _save(fig, out)


def plot_importances(importances: dict[str, dict[str, float]], out: Path) -> Path:
    """Draw feature importances as horizontal bars, one panel per model, largest on top.

    Args:
        importances: Model label -> (feature name -> importance).
        out: PNG file to write; missing folders are created.

    Returns:
        ``out``.

    Raises:
        FeatureError: If there are no models, a model has no features or an importance is not
            finite.
        DataFileError: If the file cannot be written.
    """
    _require(dict(importances), "plot_importances")
    n = len(importances)
    n_features = max(len(v) for v in importances.values())
    fig = _new_figure((3.6 * n + 1.0, 1.2 + 0.32 * n_features))
    axes = fig.subplots(1, n, squeeze=False).ravel()
    for ax, (name, by_feature) in zip(axes, importances.items(), strict=True):
        if not by_feature:
            msg = f"plot_importances: {name}: no features"
            raise FeatureError(msg)
        bad = [f"{k}={v}" for k, v in by_feature.items() if not math.isfinite(v)]
        if bad:
            msg = f"plot_importances: {name}: non-finite importance {bad[0]}"
            raise FeatureError(msg)
        ordered = sorted(by_feature.items(), key=lambda kv: kv[1])
        ax.barh([k for k, _ in ordered], [v for _, v in ordered], color="tab:blue")
        ax.set_title(name)
        ax.set_xlabel("importance")
        ax.grid(visible=True, axis="x", color="0.9")
        ax.set_axisbelow(True)
    return _save(fig, out)
