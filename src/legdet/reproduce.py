"""``legdet reproduce``: the paper's pipeline on the built-in simulator, written up as a report.

What exists so far: the paper's three scenarios simulated (single person, group, objects),
segmentation, both feature sets, labels from the simulator's ground truth, and how well each single
feature separates legs from the rest. Training and Tables 1 and 2 come with the learning issue.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.stats import rankdata

from legdet.config import Config
from legdet.features.table import LABEL_LEG, LABEL_NOT_LEG, LABEL_UNKNOWN, FeatureTable
from legdet.io.atomic import atomic_write
from legdet.io.tables import write_feature_table
from legdet.pipeline import legdet_version
from legdet.sim.labels import labelled_features
from legdet.sim.scenarios import DEFAULT_SCANS, make_scenario
from legdet.sim.simulate import simulate

__all__ = ["ReproduceResult", "feature_auc", "reproduce"]


@dataclass(frozen=True)
class ReproduceResult:
    """What ``reproduce`` wrote and found."""

    report: Path
    tables: dict[str, Path]
    counts: dict[str, int]


def feature_auc(values: NDArray[np.float64], labels: NDArray[np.int8]) -> float:
    """Area under the ROC curve of one feature used alone as a leg score (Mann-Whitney U).

    Args:
        values: Feature value per segment.
        labels: 1 leg, 0 not a leg (other labels are ignored).

    Returns:
        The AUC in [0, 1]; 0.5 means the feature says nothing, far from 0.5 that it separates.
    """
    keep = labels >= 0
    v, y = values[keep], labels[keep]
    n_pos, n_neg = int(np.sum(y == 1)), int(np.sum(y == 0))
    if n_pos == 0 or n_neg == 0:
        return math.nan
    ranks = rankdata(v)
    return float((ranks[y == 1].sum() - n_pos * (n_pos + 1) / 2) / (n_pos * n_neg))


PAPER_SCENARIOS = ("single", "group", "objects")
"""The paper's three simulated scenarios (section 5.1)."""


def _simulate(
    scans: dict[str, int], seed: int, config: Config, progress: Callable[[str], None]
) -> dict[str, FeatureTable]:
    """Simulate the scenarios; return the labelled tables of both feature sets."""
    tables: dict[str, list[FeatureTable]] = {"paper": [], "leigh": []}
    for name, n_scans in scans.items():
        progress(f"simulating {name}: {n_scans} scans")
        recording = simulate(make_scenario(name, seed, n_scans), config.sim)
        for fs, parts in tables.items():
            cfg = config.with_overrides("features", feature_set=fs)
            parts.append(labelled_features(recording, cfg))
    return {fs: FeatureTable.concatenate(parts) for fs, parts in tables.items()}


def reproduce(
    out: Path,
    scale: float = 1.0,
    seed: int = 0,
    config: Config | None = None,
    progress: Callable[[str], None] | None = None,
) -> ReproduceResult:
    """Run the pipeline on the paper's simulated scenarios; write tables and ``report.md``.

    Args:
        out: Output folder (created).
        scale: Fraction of the default scans per scenario (1.0: the paper-sized data set).
        seed: Seed of every random choice.
        config: Settings (default: the defaults).
        progress: Called with a short message before each step.

    Returns:
        Paths written and label counts.
    """
    config = config or Config()
    say = progress or (lambda _msg: None)
    out.mkdir(parents=True, exist_ok=True)
    scans = {name: max(1, round(DEFAULT_SCANS[name] * scale)) for name in PAPER_SCENARIOS}
    tables = _simulate(scans, seed, config, say)
    labels = tables["paper"].label
    paths = {}
    for name, table in tables.items():
        paths[name] = out / f"features_{name}.parquet"
        say(f"writing {paths[name]}")
        write_feature_table(table, paths[name])
    counts = {
        "scans": sum(scans.values()),
        "segments": int(labels.size),
        "legs": int(np.sum(labels == LABEL_LEG)),
        "not_legs": int(np.sum(labels == LABEL_NOT_LEG)),
        "ambiguous": int(np.sum(labels == LABEL_UNKNOWN)),
    }
    report = out / "report.md"
    with atomic_write(report) as tmp:
        tmp.write_text(_report(tables, counts, scans, seed, scale, config), encoding="utf-8")
    return ReproduceResult(report=report, tables=paths, counts=counts)


def _report(
    tables: dict[str, FeatureTable],
    counts: dict[str, int],
    scans: dict[str, int],
    seed: int,
    scale: float,
    config: Config,
) -> str:
    paper = tables["paper"]
    lines = [
        "# legdet reproduce",
        "",
        f"legdet {legdet_version()}; command: `legdet reproduce --scale {scale:g} --seed {seed}`.",
        "",
        "The paper's three simulated scenarios (section 5.1) from legdet's built-in simulator: "
        "SICK LMS200 scans (361 beams, 0.5 deg, 8 m, 30 cm above the floor) with datasheet "
        "noise, grazing-angle losses, mixed pixels and dropouts, each beam fired at its own "
        "time. Labels come from the simulator's per-beam ground truth (ambiguous segments, -1, "
        "are left out of training).",
        "",
        "## Segments",
        "",
        "| scenario | scans | segments | legs (1) | not legs (0) | ambiguous (-1) |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for name, n in scans.items():
        label = paper.label[paper.recording == name]
        lines.append(
            f"| {name} | {n} | {label.size} | {int(np.sum(label == 1))} | "
            f"{int(np.sum(label == 0))} | {int(np.sum(label == -1))} |"
        )
    lines += [
        f"| **all** | {counts['scans']} | {counts['segments']} | {counts['legs']} | "
        f"{counts['not_legs']} | {counts['ambiguous']} |",
        "| paper (section 5.4) | | | 18,890 | 12,536 | |",
        "",
        f"Segmentation: `{json.dumps(config.segment.model_dump())}`",
        "",
    ]
    for name, table in tables.items():
        labels = table.label
        lines += [
            f"## Feature set `{name}`: how well each feature alone separates legs",
            "",
            "ROC-AUC of the feature used alone as a score (0.5: no information; 0 or 1: "
            "perfect). Medians per class.",
            "",
            "| feature | AUC | median, legs | median, not legs |",
            "|---|---:|---:|---:|",
        ]
        for j, column in enumerate(table.columns):
            v = table.values[:, j]
            lines.append(
                f"| {column} | {feature_auc(v, labels):.3f} | "
                f"{np.median(v[labels == 1]) if np.any(labels == 1) else math.nan:.4g} | "
                f"{np.median(v[labels == 0]) if np.any(labels == 0) else math.nan:.4g} |"
            )
        lines.append("")
    n_points = paper.values[:, paper.columns.index("n_points")]
    literal = (n_points - 2.0) * math.pi
    lines += [
        "## Why `angles` is the mean inscribed angle",
        "",
        "The paper's literal 'sum of the interior angles of the polygon' is (n - 2) * pi for any "
        f"simple polygon: its AUC here is {feature_auc(literal, paper.label):.3f}, exactly that of "
        f"`n_points` ({feature_auc(n_points, paper.label):.3f}); it adds nothing. The mean "
        "inscribed angle used by legdet has AUC "
        f"{feature_auc(paper.values[:, paper.columns.index('angles')], paper.label):.3f}.",
        "",
    ]
    return "\n".join(lines)
