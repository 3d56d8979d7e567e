"""Table 2 (paper, section 6): the four best models trained on auto-labelled data.

The paper labels its real recordings automatically from a camera and a pose model, balances them
to 19,632 samples and runs Table 1's protocol on the four models with F1 >= 0.99 there. Here the
simulator plays the robot: fresh scenes (seed + 1) are simulated with the camera
(:mod:`legdet.sim.camera`), labelled by the labelling rule from the synthetic pose model's
keypoints (:func:`legdet.experiments.label_quality.autolabel_with_quality`, which also counts
the labels against the simulator's truth), balanced, split and fitted by :func:`paper_table`. The
fitted
models are also scored on held-out scans with the simulator's own labels.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from legdet.config import Config
from legdet.experiments.label_quality import LabelQuality, autolabel_with_quality, quality_markdown
from legdet.experiments.protocols import ModelResult, paper_table
from legdet.experiments.report import model_results_data, table2_markdown
from legdet.features.table import LABEL_LEG, LABEL_NOT_LEG, LABEL_UNKNOWN, FeatureTable
from legdet.learn.datasets import balance, labelled, xy
from legdet.learn.evaluate import PAPER_TABLE2_METRICS, Metrics, evaluate, format_table
from legdet.learn.models import REAL_WORLD_MODELS
from legdet.sim.scenarios import make_scenario
from legdet.sim.simulate import simulate

__all__ = [
    "TABLE2_SAMPLES",
    "TABLE2_SCANS",
    "Table2",
    "autolabelled_table",
    "table2_experiment",
    "table2_section",
]

TABLE2_SCANS = {"single": 4900, "group": 1200, "objects": 770, "random": 2600}
"""Scans of Table 2's auto-labelled data set at scale 1 (seed + 1: other scans than Table 1's).

The paper's three scenarios, plus furnished rooms (``random``): inside the camera's 70 deg view
the paper's scenes alone hold too few non-legs for the paper's balanced 19,632 samples."""

TABLE2_SAMPLES = 19_632
"""Balanced samples of the paper's auto-labelled real data set (section 6.3), at scale 1."""


@dataclass(frozen=True)
class Table2:
    """Table 2: the four best models trained on auto-labelled data."""

    scans: dict[str, int]
    quality: list[tuple[str, LabelQuality]]
    counts: dict[str, int]
    results: dict[str, ModelResult]
    truth: dict[str, Metrics]
    truth_rows: int

    def as_dict(self) -> dict[str, object]:
        """Every figure, as plain data for metrics.json."""
        return {
            "scans": self.scans,
            "counts": self.counts,
            "models": model_results_data(self.results),
            "truth": {name: m.as_dict() for name, m in self.truth.items()},
            "truth_rows": self.truth_rows,
            "label_quality": {name: q.as_dict() for name, q in self.quality},
        }


def autolabelled_table(
    scans: dict[str, int], seed: int, config: Config, progress: Callable[[str], None]
) -> tuple[FeatureTable, list[tuple[str, LabelQuality]]]:
    """Simulate scenarios with the camera, auto-label them (synthetic pose model), count quality.

    Args:
        scans: Scans per scenario.
        seed: Seed of the scenarios and of the synthetic backend.
        config: Settings.
        progress: Called with a short message before each scenario.

    Returns:
        The auto-labelled table (paper features) and each scenario's label quality.
    """
    cfg = config.with_overrides("features", feature_set="paper")
    parts, quality = [], []
    for name, n_scans in scans.items():
        progress(f"auto-labelling {name}: {n_scans} scans")
        recording = simulate(make_scenario(name, seed, n_scans), cfg.sim)
        auto, _, counts = autolabel_with_quality(recording, cfg, seed=seed)
        parts.append(auto)
        quality.append((name, counts))
    return FeatureTable.concatenate(parts), quality


def table2_experiment(
    scale: float,
    seed: int,
    config: Config,
    held_out: FeatureTable,
    *,
    quick: bool = False,
    n_jobs: int = 2,
    progress: Callable[[str], None] | None = None,
) -> tuple[Table2, FeatureTable]:
    """Auto-label fresh scans, keep about 19,632 balanced samples, run the paper's protocol.

    Args:
        scale: Fraction of :data:`TABLE2_SCANS` (and of :data:`TABLE2_SAMPLES`).
        seed: Seed of everything; the scenes use ``seed + 1``.
        config: Settings (segmentation, the auto-labelling rule, the synthetic backend).
        held_out: Rows with the simulator's labels, never auto-labelled or trained on (Table
            1's table); the models are also scored on them, balanced.
        quick: Tiny grids.
        n_jobs: Parallel fits of each grid search.
        progress: Called with a short message before each step.

    Returns:
        The results, and the whole auto-labelled table (unknown rows included).
    """
    say = progress or (lambda _msg: None)
    scans = {name: max(1, round(n * scale)) for name, n in TABLE2_SCANS.items()}
    auto, quality = autolabelled_table(scans, seed + 1, config, say)
    rows = labelled(auto)
    legs = np.flatnonzero(rows.label == LABEL_LEG)
    keep = max(1, round(TABLE2_SAMPLES * scale / 2))
    if legs.size > keep:  # at most half the samples legs, so that balancing gives about 19,632
        drop = np.random.default_rng(seed).choice(legs, legs.size - keep, replace=False)
        mask = np.ones(rows.n_rows, bool)
        mask[drop] = False
        rows = rows.select(mask)
    say("Table 2")
    results, split = paper_table(
        rows, list(REAL_WORLD_MODELS), quick=quick, seed=seed, n_jobs=n_jobs, progress=say
    )
    truth_rows = balance(labelled(held_out), seed)
    X, y = xy(truth_rows)
    truth = {}
    for name, r in results.items():
        proba = np.clip(np.asarray(r.fit.estimator.predict_proba(X), np.float64)[:, 1], 0.0, 1.0)
        truth[name] = evaluate(y, proba, truth_rows.range)
    counts = {
        "segments": auto.n_rows,
        "legs": int(np.sum(auto.label == LABEL_LEG)),
        "not_legs": int(np.sum(auto.label == LABEL_NOT_LEG)),
        "unknown": int(np.sum(auto.label == LABEL_UNKNOWN)),
        "samples": split.train.n_rows + split.test.n_rows,
        "test": split.test.n_rows,
    }
    return Table2(scans, quality, counts, results, truth, truth_rows.n_rows), auto


def table2_section(t2: Table2) -> list[str]:
    """The report's Table 2 section."""
    total = t2.quality[0][1]
    for _, q in t2.quality[1:]:
        total += q
    c = t2.counts
    scans = ", ".join(f"{name} {n:,}" for name, n in t2.scans.items())
    return [
        "## Table 2: auto-labelled data (section 6)",
        "",
        "The paper labels its real recordings automatically from a camera and a pose model. "
        "Here the simulator plays the robot: its camera (640x480, 70 deg, 0.5 m above the "
        "laser, pitched 15 deg down, `legdet.sim.camera`) and the synthetic pose model (the "
        "true knees and ankles projected, with pixel noise, missed keypoints and people, false "
        "people and occlusion) feed the labelling rule, which never sees the simulator's truth. "
        f"Fresh scans (seed + 1: {scans}) gave {c['legs']:,} legs, {c['not_legs']:,} not legs "
        f"and {c['unknown']:,} unknown segments (out of the camera's view, ignore zones). "
        f"Balanced to {c['samples']:,} samples (paper: 19,632), split 75/25 stratified, the four "
        "models of section 6.3 (F1 >= 0.99 in the paper's Table 1) grid-searched as for "
        f"Table 1; metrics on the test side ({c['test']:,} auto-labelled segments), inference "
        "time of 1,000 samples over 19 splits, one thread.",
        "",
        table2_markdown(t2.results),
        "The same models scored against the simulator's own labels, on held-out scans (Table "
        f"1's scenes, balanced: {t2.truth_rows:,} segments, all around the laser, not only in "
        "the camera's view):",
        "",
        format_table(
            [(t2.results[n].fit.label, m) for n, m in t2.truth.items()],
            PAPER_TABLE2_METRICS,
            digits=4,
        ),
        "Quality of the auto-labels against the simulator's truth (precision: true legs among "
        "the segments labelled legs, ambiguous truth left out; recall: of the true leg "
        "segments in view, whose knee and ankle are in the image too; wrong negatives: true "
        "legs among the segments labelled not legs). `legdet bench autolabel` shows how they "
        "change with keypoint noise and calibration error.",
        "",
        quality_markdown([*t2.quality, ("**all**", total)]),
        "",
    ]
