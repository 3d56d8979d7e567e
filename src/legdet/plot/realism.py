"""Histograms of features, simulated against real: one small panel per feature, one PNG.

Drawn on an Agg canvas without pyplot state, written as PNG atomically; the numbers come from
:mod:`legdet.experiments.bench.realism`.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from numpy.typing import NDArray

from legdet.errors import FeatureError
from legdet.plot.map import DPI, save_png

__all__ = ["plot_feature_histograms"]

N_BINS = 30
"""Bins of each histogram."""

CLIP_PERCENTILES = (1.0, 99.0)
"""Each panel spans these percentiles of both samples together (long tails left out)."""


def _check(name: str, values: NDArray[np.float64], n_columns: int) -> None:
    if values.ndim != 2 or values.shape[1] != n_columns or values.shape[0] == 0:
        msg = (
            f"plot_feature_histograms: {name} has shape {values.shape}; "
            f"expected (n > 0, {n_columns})"
        )
        raise FeatureError(msg)


def plot_feature_histograms(
    columns: tuple[str, ...],
    sim: NDArray[np.float64],
    real: NDArray[np.float64],
    out: Path,
    *,
    sim_weight: NDArray[np.float64] | None = None,
    real_weight: NDArray[np.float64] | None = None,
    title: str = "",
) -> Path:
    """Draw each feature's histogram (density), simulated against real, in a grid of panels.

    Args:
        columns: Feature names, one panel each, in order.
        sim: Simulated rows, shape (n, len(columns)).
        real: Real rows, shape (m, len(columns)).
        out: PNG file to write; missing folders are created.
        sim_weight: Weight of each simulated row, shape (n,) (default: all 1).
        real_weight: Weight of each real row, shape (m,) (default: all 1).
        title: Title of the whole figure.

    Returns:
        ``out``.

    Raises:
        FeatureError: If there are no columns, a sample is empty or its shape does not match the
            columns.
        DataFileError: If the file cannot be written.
    """
    if not columns:
        msg = "plot_feature_histograms: no columns; expected at least one feature"
        raise FeatureError(msg)
    sim = np.asarray(sim, np.float64)
    real = np.asarray(real, np.float64)
    _check("sim", sim, len(columns))
    _check("real", real, len(columns))
    ncols = min(len(columns), 5)
    nrows = math.ceil(len(columns) / ncols)
    fig = Figure(figsize=(2.6 * ncols, 2.0 * nrows + 0.4), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False).ravel()
    for k, (ax, name) in enumerate(zip(axes, columns, strict=False)):
        both = np.concatenate([sim[:, k], real[:, k]])
        lo, hi = np.percentile(both, CLIP_PERCENTILES)
        if hi <= lo:
            lo, hi = lo - 0.5, hi + 0.5
        edges = np.linspace(lo, hi, N_BINS + 1)
        for values, weight, colour, label in (
            (sim[:, k], sim_weight, "tab:orange", "simulated"),
            (real[:, k], real_weight, "tab:blue", "real"),
        ):
            ax.hist(
                np.clip(values, lo, hi),
                bins=edges,
                weights=weight,
                density=True,
                histtype="step",
                color=colour,
                label=label,
            )
        ax.set_title(name, fontsize="small")
        ax.tick_params(labelsize="x-small")
        ax.set_yticks([])
        if k == 0:
            ax.legend(fontsize="x-small")
    for ax in axes[len(columns) :]:
        ax.set_axis_off()
    if title:
        fig.suptitle(title, fontsize="medium")
    return save_png(fig, Path(out))
