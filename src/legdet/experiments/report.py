"""Rendering experiments: Markdown tables for report.md, plain data for metrics.json, PNG plots."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from legdet.errors import FeatureError
from legdet.experiments.protocols import ModelResult, TransferResult
from legdet.experiments.timing import format_timing
from legdet.features.table import FeatureTable
from legdet.learn.evaluate import (
    PAPER_TABLE1,
    PAPER_TABLE2,
    PAPER_TABLE2_TIMING,
    Metrics,
    format_table,
)
from legdet.plot.metrics import plot_confusion, plot_f1_by_range, plot_importances, plot_pr_curves

__all__ = [
    "HELD_OUT_CAPTION",
    "NATURAL_CAPTION",
    "auc_within_counts",
    "errors_by_recording",
    "feature_auc",
    "model_results_data",
    "plots",
    "table1_markdown",
    "table2_markdown",
    "timing_markdown",
    "transfer_data",
    "transfer_markdown",
]


def feature_auc(values: NDArray[np.float64], labels: NDArray[np.int8]) -> float:
    """Area under the ROC curve of one feature used alone as a leg score (Mann-Whitney U).

    Args:
        values: Feature value per segment.
        labels: 1 leg, 0 not a leg (other labels are ignored).

    Returns:
        The AUC in [0, 1]; 0.5 means the feature says nothing; NaN without both classes.
    """
    from scipy.stats import rankdata  # noqa: PLC0415

    keep = labels >= 0
    v, y = values[keep], labels[keep]
    n_pos, n_neg = int(np.sum(y == 1)), int(np.sum(y == 0))
    if n_pos == 0 or n_neg == 0:
        return math.nan
    ranks = rankdata(v)
    return float((ranks[y == 1].sum() - n_pos * (n_pos + 1) / 2) / (n_pos * n_neg))


def auc_within_counts(
    values: NDArray[np.float64], n_points: NDArray[np.float64], labels: NDArray[np.int8]
) -> float:
    """How well a feature separates legs among segments of the same point count.

    The mean of ``max(AUC, 1 - AUC)`` over point counts with at least 20 rows of each class,
    weighted by rows: 0.5 for a feature that only restates the point count (such as the literal
    sum of a polygon's interior angles), more the more it adds.

    Args:
        values: Feature value per segment.
        n_points: Points per segment.
        labels: 1 leg, 0 not a leg (others ignored).

    Returns:
        The weighted separation; NaN when no point count has enough rows.
    """
    total = weight = 0.0
    for k in np.unique(n_points):
        rows = (n_points == k) & (labels >= 0)
        if np.sum(labels[rows] == 1) >= 20 and np.sum(labels[rows] == 0) >= 20:
            auc = feature_auc(values[rows], labels[rows])
            total += rows.sum() * max(auc, 1.0 - auc)
            weight += rows.sum()
    return total / weight if weight else math.nan


def table1_markdown(results: dict[str, ModelResult]) -> str:
    """Table 1 in the paper's layout, our figures beside the paper's."""
    rows = [(r.fit.label, r.metrics) for r in results.values()]
    return format_table(rows, PAPER_TABLE1)


def table2_markdown(results: dict[str, ModelResult]) -> str:
    """Table 2 in the paper's layout: F1, accuracy, precision, recall and inference time.

    Rows are sorted by F1; the best of each column is bold (the highest score, the lowest time,
    compared as printed); the paper's figure follows ours in parentheses.

    Args:
        results: The models' results, with their inference times.

    Returns:
        The table and a line on the marks.

    Raises:
        FeatureError: If there are no results.
    """
    if not results:
        msg = "table2_markdown: no results to tabulate; expected at least one ModelResult"
        raise FeatureError(msg)
    lines = [
        "| Model | F1-Score | Accuracy | Precision | Recall | Mean (ms) | STD (ms) |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    rows = []
    for r in sorted(results.values(), key=lambda r: -r.metrics.f1):
        m, t = r.metrics, r.timing
        times = (math.nan, math.nan) if t is None else (t.mean_ms, t.std_ms)
        rows.append((r.fit.label, (m.f1, m.accuracy, m.precision, m.recall, *times)))
    digits = (4, 4, 4, 4, 1, 1)
    paper_order = (3, 0, 1, 2, 4, 5)  # PAPER_TABLE2 holds accuracy, precision, recall, F1, times
    best = []
    for c, d in enumerate(digits):
        column = [round(v[c], d) for _, v in rows if not math.isnan(v[c])]
        best.append((max(column) if c < 4 else min(column)) if column else None)
    for label, values in rows:
        theirs = PAPER_TABLE2.get(label)
        cells = []
        for c, (value, d) in enumerate(zip(values, digits, strict=True)):
            text = "n/a" if math.isnan(value) else f"{value:.{d}f}"
            if not math.isnan(value) and round(value, d) == best[c]:
                text = f"**{text}**"
            if theirs is not None:
                text += f" (paper {theirs[paper_order[c]]:.{d}f})"
            cells.append(text)
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "Sorted by F1; bold: the best of each column (highest score, lowest time); in "
        "parentheses: the paper's figure (its times on an i7-12650H laptop).",
    ]
    return "\n".join(lines) + "\n"


def timing_markdown(results: dict[str, ModelResult]) -> str:
    """Table 2's last two columns: inference time of 1,000 samples, ours beside the paper's."""
    rows = [r.timing for r in results.values() if r.timing is not None]
    return format_timing(rows, PAPER_TABLE2_TIMING) if rows else "(inference time not measured)"


HELD_OUT_CAPTION = (
    "The table above is the paper's protocol: every labelled row balanced and split at random, "
    "so neighbouring scans of one recording, nearly the same, are on both sides; it flatters. "
    "Here each model is fitted again with the training side split first by whole recordings "
    "(by blocks of scans where no choice of recordings has both classes on both sides, or "
    "there is one recording), the test side at its natural class "
    "distribution (legs a minority, as on a robot) and at the saved model's threshold (0.5): "
    "what a robot sees. The shipped models are judged this way (`legdet bench real`)."
)
"""Caption of ``legdet train``'s held-out table (:func:`transfer_markdown`)."""

NATURAL_CAPTION = (
    "Each model is fitted on the natural class distribution (every labelled row of the training "
    "side, legs a minority, as on a robot), the training side split first by whole recordings "
    "(by blocks of scans where no choice of recordings has both classes on both sides, or "
    "there is one recording); its threshold is the best F1 of 5-fold out-of-fold predictions of "
    "the training rows, and the saved model carries it. The test side is scored at that "
    "threshold at its natural class distribution (what a robot sees) and balanced."
)
"""Caption of ``legdet train --natural``'s table (:func:`transfer_markdown`)."""


def transfer_markdown(results: list[TransferResult]) -> str:
    """One row per experiment: F1 on the balanced and on the natural test side."""
    lines = [
        "| experiment | model | train legs / not legs | test legs / not legs | threshold "
        "| F1 balanced test | F1 natural test | precision / recall natural | PR-AUC natural "
        "| peak F1 natural (at threshold) |",
        "|---|---|---|---|---:|---:|---:|---|---:|---:|",
    ]
    for r in results:
        pr_auc = r.natural.pr_auc
        lines.append(
            f"| {r.title} | {r.model} | {r.train_counts['legs']:,} / {r.train_counts['not_legs']:,}"
            f" | {r.test_counts['legs']:,} / {r.test_counts['not_legs']:,} | "
            f"{r.natural.threshold:.2f} | {r.balanced.f1:.3f} | "
            f"{r.natural.f1:.3f} | {r.natural.precision:.3f} / {r.natural.recall:.3f} | "
            f"{'n/a' if pr_auc is None else f'{pr_auc:.3f}'} | "
            f"{r.natural_best_f1:.3f} ({r.natural_best_threshold:.2f}) |"
        )
    return "\n".join(lines)


def model_results_data(results: dict[str, ModelResult]) -> dict[str, object]:
    """Every figure of Table 1 and the timing, as plain data for metrics.json."""
    return {
        name: {
            "label": r.fit.label,
            "metrics": r.metrics.as_dict(),
            "paper": dict(
                zip(
                    ("accuracy", "precision", "recall", "f1"),
                    PAPER_TABLE1[r.fit.label],
                    strict=True,
                )
            )
            if r.fit.label in PAPER_TABLE1
            else None,
            "best_params": {k: str(v) for k, v in r.fit.best_params.items()},
            "cv_f1": r.fit.cv_f1,
            "grid_size": r.fit.grid_size,
            "search_rows": r.fit.search_rows,
            "train_rows": r.fit.train_rows,
            "fit_seconds": r.fit.seconds,
            "inference_time": None if r.timing is None else r.timing.as_dict(),
            "importance": r.importance,
        }
        for name, r in results.items()
    }


def transfer_data(results: list[TransferResult]) -> list[dict[str, object]]:
    """The transfer experiments as plain data for metrics.json."""
    return [
        {
            "title": r.title,
            "model": r.model,
            "train_counts": r.train_counts,
            "test_counts": r.test_counts,
            "balanced": r.balanced.as_dict(),
            "natural": r.natural.as_dict(),
            "natural_best_f1": r.natural_best_f1,
            "natural_best_threshold": r.natural_best_threshold,
        }
        for r in results
    ]


def plots(
    results: dict[str, ModelResult], transfers: list[TransferResult], out: Path
) -> dict[str, Path]:
    """Draw the report's pictures into ``out``.

    Args:
        results: Table 1 results.
        transfers: The transfer experiments (their natural-distribution PR curves).
        out: Folder for the PNG files.

    Returns:
        The files by name.
    """
    by_label: dict[str, Metrics] = {r.fit.label: r.metrics for r in results.values()}
    files = {
        "confusion": plot_confusion(by_label, out / "confusion.png"),
        "pr_curves": plot_pr_curves(
            {r.fit.label: (r.precision, r.recall) for r in results.values()}, out / "pr_curves.png"
        ),
        "f1_by_range": plot_f1_by_range(by_label, out / "f1_by_range.png"),
    }
    imp = {r.fit.label: r.importance for r in results.values() if r.importance is not None}
    if imp:
        files["importances"] = plot_importances(imp, out / "importances.png")
    if transfers:
        files["pr_natural"] = plot_pr_curves(
            {t.title: (t.precision, t.recall) for t in transfers}, out / "pr_natural.png"
        )
    return files


def errors_by_recording(result: ModelResult, test: FeatureTable) -> str:
    """Where a model errs: missed legs and false alarms per recording (scenario) of the test side.

    Args:
        result: A Table 1 result (its test probabilities line up with ``test``'s rows).
        test: The test side it was scored on.

    Returns:
        A Markdown table.
    """
    predicted = result.test_proba >= result.metrics.threshold
    lines = [
        "| recording | legs | missed (false negatives) | not legs "
        "| false alarms (false positives) |",
        "|---|---:|---:|---:|---:|",
    ]
    for name in sorted(set(test.recording.tolist())):
        rows = test.recording == name
        legs = rows & (test.label == 1)
        negatives = rows & (test.label == 0)
        missed = int(np.sum(legs & ~predicted))
        alarms = int(np.sum(negatives & predicted))
        lines.append(
            f"| {name} | {int(legs.sum()):,} | {missed:,} ({missed / max(int(legs.sum()), 1):.1%}) "
            f"| {int(negatives.sum()):,} | {alarms:,} "
            f"({alarms / max(int(negatives.sum()), 1):.1%}) |"
        )
    return "\n".join(lines)


def hard_negatives(table: FeatureTable) -> dict[str, int]:
    """How many not-leg rows look like legs: the hard negatives the test holds.

    A row counts when its width is 5-25 cm and its Taubin radius 3-20 cm (the range of real legs),
    as paper features; other feature sets return an empty dict.
    """
    if "width" not in table.columns or "radius" not in table.columns:
        return {}
    width = table.values[:, table.columns.index("width")]
    radius = table.values[:, table.columns.index("radius")]
    leg_like = (width >= 0.05) & (width <= 0.25) & (radius >= 0.03) & (radius <= 0.2)
    negative = table.label == 0
    return {
        "not_legs": int(negative.sum()),
        "leg_like_not_legs": int((negative & leg_like).sum()),
        "legs": int((table.label == 1).sum()),
    }
