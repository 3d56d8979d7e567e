"""The paper's inference-time protocol (section 6.4, Table 2).

The time to classify a batch of 1,000 samples, measured on 19 distinct splits of the balanced data
set: mean and standard deviation over the splits, in milliseconds. Each split is one
``predict_proba`` call timed with :func:`time.perf_counter`, after a few warm-up calls.

Everything runs on one thread: the calls sit inside ``threadpoolctl.threadpool_limits(1)``, which
caps the BLAS and OpenMP pools that numpy, scikit-learn and XGBoost use. Estimators with their own
thread settings must also be built single-threaded (``n_jobs=1`` for scikit-learn and XGBoost,
``nthread=1``), and ONNX Runtime sessions with one intra-op and one inter-op thread, or the
figures are not comparable across models.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

from legdet.errors import ConfigError, FeatureError
from legdet.experiments.bench.machine import machine

__all__ = ["PAPER_MACHINE", "InferenceTime", "format_timing", "inference_time", "split_batches"]

_log = logging.getLogger(__name__)

PAPER_MACHINE = (
    "Intel Core i7-12650H laptop (10 cores, 16 threads, up to 4.70 GHz, 24 MB L3), 16 GB DDR5-4800"
)
"""The machine of the paper's Table 2 (its GPU was not used)."""

SAMPLING_DISJOINT = "disjoint"
SAMPLING_OVERLAPPING = "overlapping"
SAMPLING_REPLACEMENT = "with replacement"


@dataclass(frozen=True)
class InferenceTime:
    """Time to classify one batch, over several splits.

    Attributes:
        model: Model label.
        mean_ms: Mean time of one ``predict_proba`` call on a batch (ms).
        std_ms: Sample standard deviation (ddof=1) of that time over the splits (ms).
        n_splits: Number of timed batches.
        batch: Rows per batch.
        machine: Description of the machine (:func:`legdet.experiments.bench.machine.machine`).
        sampling: How the batches were drawn: ``disjoint`` (no row in two batches),
            ``overlapping`` (each batch of distinct rows, batches share rows: too few rows for
            disjoint splits) or ``with replacement`` (fewer rows than one batch).
    """

    model: str
    mean_ms: float
    std_ms: float
    n_splits: int
    batch: int
    machine: dict[str, str]
    sampling: str = SAMPLING_DISJOINT

    def as_dict(self) -> dict[str, object]:
        """Return the figures as plain data, for JSON."""
        return asdict(self)


def split_batches(
    n_rows: int, n_splits: int, batch: int, seed: int
) -> tuple[list[NDArray[np.intp]], str]:
    """Draw the row indices of the timed batches.

    With at least ``n_splits * batch`` rows the batches are disjoint chunks of one seeded
    permutation; with at least ``batch`` rows each batch is a seeded sample without replacement
    (batches may share rows); with fewer rows each batch samples with replacement.

    Args:
        n_rows: Rows available.
        n_splits: Number of batches.
        batch: Rows per batch.
        seed: Seed of the draw.

    Returns:
        The index arrays, each of ``batch`` entries, and how they were drawn (see
        :class:`InferenceTime`).
    """
    rng = np.random.default_rng(seed)
    if n_rows >= n_splits * batch:
        order = rng.permutation(n_rows)[: n_splits * batch]
        return list(order.reshape(n_splits, batch)), SAMPLING_DISJOINT
    if n_rows >= batch:
        return [rng.choice(n_rows, batch, replace=False) for _ in range(n_splits)], (
            SAMPLING_OVERLAPPING
        )
    return [rng.integers(0, n_rows, batch) for _ in range(n_splits)], SAMPLING_REPLACEMENT


def inference_time(
    predict_proba: Callable[[NDArray[np.float32]], object],
    X: NDArray[np.float32],
    name: str,
    n_splits: int = 19,
    batch: int = 1000,
    seed: int = 0,
    warmup: int = 3,
) -> InferenceTime:
    """Time a classifier on batches of rows, the paper's way, on one thread.

    The batches are copied out of ``X`` (C-contiguous float32) before timing, so only the call
    is timed. The warm-up calls reuse the first batches and are not timed.

    Args:
        predict_proba: The classifier's probability function, called once per batch; built
            single-threaded (see the module docstring).
        X: Feature rows (n_rows, n_features); other float dtypes are converted to float32.
        name: Model label.
        n_splits: Number of timed batches, at least 2 (for the standard deviation).
        batch: Rows per batch, at least 1.
        seed: Seed of the batch draw.
        warmup: Untimed calls before the timed ones, at least 0.

    Returns:
        The mean and standard deviation of the per-batch time. If ``X`` has fewer rows than
        ``n_splits * batch``, batches share rows (``sampling`` says how; a warning is logged).

    Raises:
        ConfigError: If ``n_splits``, ``batch`` or ``warmup`` is out of range.
        FeatureError: If ``X`` is not a non-empty 2-D array of numbers.
    """
    if n_splits < 2 or batch < 1 or warmup < 0:
        msg = (
            f"inference_time: n_splits={n_splits}, batch={batch}, warmup={warmup}; "
            "expected n_splits >= 2, batch >= 1, warmup >= 0"
        )
        raise ConfigError(msg)
    try:
        data = np.ascontiguousarray(X, dtype=np.float32)
    except (TypeError, ValueError) as err:
        msg = f"inference_time: {name}: X is not numeric: {err}"
        raise FeatureError(msg) from err
    if data.ndim != 2 or data.shape[0] == 0:
        msg = (
            f"inference_time: {name}: X must have shape (n_rows >= 1, n_features), got {data.shape}"
        )
        raise FeatureError(msg)
    indices, sampling = split_batches(data.shape[0], n_splits, batch, seed)
    if sampling != SAMPLING_DISJOINT:
        _log.warning(
            "inference_time: %s: %d rows for %d batches of %d: sampling %s",
            name,
            data.shape[0],
            n_splits,
            batch,
            sampling,
        )
    batches = [np.ascontiguousarray(data[i]) for i in indices]
    seconds = np.empty(n_splits, np.float64)
    with threadpool_limits(limits=1):
        for k in range(warmup):
            predict_proba(batches[k % n_splits])
        for k, rows in enumerate(batches):
            start = time.perf_counter()
            predict_proba(rows)
            seconds[k] = time.perf_counter() - start
    ms = seconds * 1e3
    return InferenceTime(
        model=name,
        mean_ms=float(ms.mean()),
        std_ms=float(ms.std(ddof=1)),
        n_splits=n_splits,
        batch=batch,
        machine=machine(),
        sampling=sampling,
    )


def _describe(info: dict[str, str]) -> str:
    """One line naming a machine (:func:`legdet.experiments.bench.machine.machine`)."""
    parts = [info.get("cpu", "unknown CPU")]
    if "cores" in info:
        parts.append(f"{info['cores']} cores")
    parts += [f"{key} {info[key]}" for key in ("python", "numpy", "platform") if key in info]
    return ", ".join(parts)


def format_timing(
    rows: list[InferenceTime], paper: dict[str, tuple[float, float]] | None = None
) -> str:
    """Write inference times as a Markdown table in the layout of the paper's Table 2.

    Rows keep their order; the lowest value of each column is bold (compared as printed). With
    ``paper``, the paper's figure follows ours in parentheses for each model it lists.

    Args:
        rows: The figures, one per model.
        paper: Model label -> the paper's (mean ms, std ms), e.g.
            :data:`legdet.learn.evaluate.PAPER_TABLE2_TIMING`.

    Returns:
        The table, then lines naming the protocol and the machine(s).

    Raises:
        FeatureError: If there are no rows.
    """
    if not rows:
        msg = "format_timing: no rows to tabulate; expected at least one InferenceTime"
        raise FeatureError(msg)
    best = [min(round(r.mean_ms, 1) for r in rows), min(round(r.std_ms, 1) for r in rows)]
    lines = ["| Model | Mean (ms) | STD (ms) |", "|---|---:|---:|"]
    for row in rows:
        theirs = paper.get(row.model) if paper else None
        cells = []
        for c, value in enumerate((row.mean_ms, row.std_ms)):
            text = f"{value:.1f}"
            if round(value, 1) == best[c]:
                text = f"**{text}**"
            if theirs is not None:
                text += f" (paper {theirs[c]:.1f})"
            cells.append(text)
        lines.append(f"| {row.model} | " + " | ".join(cells) + " |")
    protocols = sorted({(r.n_splits, r.batch, r.sampling) for r in rows})
    described = ", ".join(f"{n} batches of {b:,} rows ({s})" for n, b, s in protocols)
    lines += ["", f"Time of one predict_proba call per batch, one thread; {described}."]
    machines = []
    for r in rows:
        line = _describe(r.machine)
        if line not in machines:
            machines.append(line)
    lines += [f"Machine: {m}." for m in machines]
    if paper:
        lines.append(f"Paper (in parentheses): 19 batches of 1,000 rows on an {PAPER_MACHINE}.")
    return "\n".join(lines) + "\n"
