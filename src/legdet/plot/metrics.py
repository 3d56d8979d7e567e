"""Figures of a classifier's evaluation: confusion matrices, PR curves, F1 by range, importances.

Drawn on an Agg canvas without pyplot state, written as PNG atomically; the numbers come from
:mod:`legdet.learn.evaluate`.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from numpy.typing import NDArray

from legdet.errors import FeatureError
from legdet.learn.evaluate import RANGE_BANDS, Metrics
from legdet.plot.map import DPI, save_png

__all__ = ["plot_confusion", "plot_f1_by_range", "plot_importances", "plot_pr_curves"]


def _new_figure(size_in: tuple[float, float]) -> Figure:
    """Make an empty figure on an Agg canvas (no pyplot state)."""
    fig = Figure(figsize=size_in, dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Figure, out: Path) -> Path:
    """Write the figure as PNG at ``out``, atomically (``legdet.io.atomic.atomic_write``)."""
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
