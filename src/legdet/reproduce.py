"""``legdet reproduce``: the paper's pipeline on the built-in simulator, written up as a report.

What exists so far: seeded simulated LMS200 scans of rooms with people and leg-like clutter,
segmentation, both feature sets, labels from the simulator's ground truth, and how well each single
feature separates legs from the rest. Training and Tables 1 and 2 come with the learning issue.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.stats import rankdata

from legdet.config import Config
from legdet.features.table import LABEL_LEG, LABEL_NOT_LEG, LABEL_UNKNOWN, FeatureTable
from legdet.io.atomic import atomic_write
from legdet.io.tables import write_feature_table
from legdet.pipeline import extract_features, legdet_version
from legdet.scan import sensor
from legdet.sim.labels import label_segments
from legdet.sim.scenes import random_room, simulate_scan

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


def _simulate(
    n_scans: int, seed: int, config: Config, feature_set: str
) -> tuple[FeatureTable, NDArray[np.int8]]:
    spec = sensor("sick_lms200")
    rng = np.random.default_rng(seed)
    scans, ids, classes = [], [], []
    for k in range(n_scans):
        scene = random_room(seed * 1_000_003 + k, n_people=4, n_clutter=12)
        scan, beam_ids, beam_classes = simulate_scan(scene, spec, rng, stamp=k / 75.0)
        scans.append(scan)
        ids.append(beam_ids)
        classes.append(beam_classes)
    cfg = config.with_overrides("features", feature_set=feature_set)
    segments, table = extract_features(scans, cfg, source="sim", recording="random_room")
    labels = label_segments(segments, np.stack(ids), np.stack(classes))
    meta = {**table.metadata, "seed": str(seed), "scenario": "random_room", "sensor": spec.name}
    return replace(table.with_labels(labels), metadata=meta), labels


def reproduce(
    out: Path,
    n_scans: int = 2000,
    seed: int = 0,
    config: Config | None = None,
    progress: Callable[[str], None] | None = None,
) -> ReproduceResult:
    """Run the pipeline on simulated scans and write feature tables and ``report.md`` to ``out``.

    Args:
        out: Output folder (created).
        n_scans: Simulated scans.
        seed: Seed of every random choice.
        config: Segmentation and feature settings (default: the defaults).
        progress: Called with a short message before each step.

    Returns:
        Paths written and label counts.
    """
    config = config or Config()
    say = progress or (lambda _msg: None)
    out.mkdir(parents=True, exist_ok=True)
    tables: dict[str, FeatureTable] = {}
    for name in ("paper", "leigh"):
        say(f"simulating {n_scans} scans, features {name}")
        tables[name], labels = _simulate(n_scans, seed, config, name)
    paths = {}
    for name, table in tables.items():
        paths[name] = out / f"features_{name}.parquet"
        say(f"writing {paths[name]}")
        write_feature_table(table, paths[name])
    counts = {
        "scans": n_scans,
        "segments": int(labels.size),
        "legs": int(np.sum(labels == LABEL_LEG)),
        "not_legs": int(np.sum(labels == LABEL_NOT_LEG)),
        "ambiguous": int(np.sum(labels == LABEL_UNKNOWN)),
    }
    report = out / "report.md"
    with atomic_write(report) as tmp:
        tmp.write_text(_report(tables, counts, seed, config), encoding="utf-8")
    return ReproduceResult(report=report, tables=paths, counts=counts)


def _report(
    tables: dict[str, FeatureTable], counts: dict[str, int], seed: int, config: Config
) -> str:
    lines = [
        "# legdet reproduce",
        "",
        f"legdet {legdet_version()}; command: `legdet reproduce --scans {counts['scans']} "
        f"--seed {seed}`.",
        "",
        "Simulated SICK LMS200 scans (361 beams, 0.5 deg, 8 m, datasheet noise) of seeded rooms "
        "with 4 standing people and 12 pieces of clutter each (poles, table and chair legs, "
        "bins, boxes). Labels come from the simulator's per-beam ground truth.",
        "",
        "## Segments",
        "",
        "| scans | segments | legs (1) | not legs (0) | ambiguous (-1) |",
        "|---:|---:|---:|---:|---:|",
        f"| {counts['scans']} | {counts['segments']} | {counts['legs']} | {counts['not_legs']} "
        f"| {counts['ambiguous']} |",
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
    paper = tables["paper"]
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
