"""``legdet reproduce``: the paper's pipeline on the built-in simulator, written up as a report.

Simulate the paper's three scenarios, segment, extract features, label from the ground truth,
balance, split, grid-search and evaluate the seven classifiers of Table 1 (plus LightGBM and the
published baseline, a random forest on Leigh et al.'s features), time inference as in Table 2,
Table 2 itself on auto-labelled data (:mod:`legdet.experiments.autolabelled`), then the honest
protocols (split before balancing, natural class distribution) and, when the real
leg_tracker recordings are at hand, real-to-real and sim-to-real. Writes ``report.md``,
``metrics.json``, the feature tables, model files and PNG plots.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from legdet.config import Config
from legdet.errors import DataFileError
from legdet.experiments.autolabelled import table2_experiment, table2_section
from legdet.experiments.bench.real import Scoreboard, score_model, scoreboard_markdown
from legdet.experiments.default_model import score_recipe
from legdet.experiments.protocols import (
    ModelResult,
    TransferResult,
    paper_table,
    transfer,
    within,
)
from legdet.experiments.report import (
    auc_within_counts,
    errors_by_recording,
    feature_auc,
    hard_negatives,
    model_results_data,
    plots,
    table1_markdown,
    timing_markdown,
    transfer_data,
    transfer_markdown,
)
from legdet.features.table import LABEL_LEG, LABEL_NOT_LEG, LABEL_UNKNOWN, FeatureTable
from legdet.io.atomic import atomic_write
from legdet.io.tables import write_feature_table
from legdet.learn.evaluate import PAPER_TABLE2_METRICS, format_table
from legdet.learn.models import PAPER_MODELS
from legdet.model.default import load_default_model
from legdet.sim.labels import labelled_features
from legdet.sim.scenarios import DEFAULT_SCANS, make_scenario
from legdet.sim.simulate import simulate
from legdet.version import legdet_version

__all__ = ["PAPER_SCENARIOS", "ReproduceResult", "reproduce"]

PAPER_SCENARIOS = ("single", "group", "objects")
"""The paper's three simulated scenarios (section 5.1)."""

FEATURE_SETS = ("paper", "leigh", "combined")


@dataclass(frozen=True)
class ReproduceResult:
    """What ``reproduce`` wrote and found."""

    report: Path
    metrics: Path
    tables: dict[str, Path]
    counts: dict[str, int]
    models: dict[str, Path] = field(default_factory=dict)
    autolabelled: Path | None = None


def simulate_paper_tables(
    scans: dict[str, int], seed: int, config: Config, progress: Callable[[str], None]
) -> dict[str, FeatureTable]:
    """Simulate the scenarios; return the labelled tables of every feature set."""
    tables: dict[str, list[FeatureTable]] = {fs: [] for fs in FEATURE_SETS}
    for name, n_scans in scans.items():
        progress(f"simulating {name}: {n_scans} scans")
        recording = simulate(make_scenario(name, seed, n_scans), config.sim)
        for fs, parts in tables.items():
            cfg = config.with_overrides("features", feature_set=fs)
            parts.append(labelled_features(recording, cfg))
    return {fs: FeatureTable.concatenate(parts) for fs, parts in tables.items()}


def _real_tables(folder: Path, config: Config) -> dict[str, FeatureTable]:
    from legdet.learn.positions import leg_tracker_table  # noqa: PLC0415

    return {
        fs: leg_tracker_table(folder, config.with_overrides("features", feature_set=fs))
        for fs in ("paper",)
    }


def _step_seconds(steps: list[tuple[str, float]]) -> list[tuple[str, float]]:
    """How long each progress step took (s): from its message to the next one (or now)."""
    ends = [at for _, at in steps[1:]] + [time.perf_counter()]
    return [(name, round(end - at, 2)) for (name, at), end in zip(steps, ends, strict=True)]


def reproduce(
    out: Path,
    scale: float = 1.0,
    seed: int = 0,
    config: Config | None = None,
    *,
    quick: bool = False,
    real: Path | None = None,
    n_jobs: int = 2,
    progress: Callable[[str], None] | None = None,
) -> ReproduceResult:
    """Run the paper's pipeline on the simulator (and real data if given); write the report.

    Args:
        out: Output folder (created).
        scale: Fraction of the default scans per scenario (1.0: the paper-sized data set).
        seed: Seed of every random choice.
        config: Settings (default: the defaults).
        quick: Tiny grids and fewer models, for a run of a minute or two.
        real: The leg_tracker folder, for the real-data tables (None: skip them).
        n_jobs: Parallel fits of each grid search.
        progress: Called with a short message before each step.

    Returns:
        Paths written and label counts.
    """
    config = config or Config()
    steps: list[tuple[str, float]] = [("start", time.perf_counter())]
    shown = progress or (lambda _msg: None)

    def say(message: str) -> None:
        steps.append((message, time.perf_counter()))
        shown(message)

    out.mkdir(parents=True, exist_ok=True)
    scans = {name: max(1, round(DEFAULT_SCANS[name] * scale)) for name in PAPER_SCENARIOS}
    sim = simulate_paper_tables(scans, seed, config, say)
    paths = {}
    for name, table in sim.items():
        paths[name] = out / f"features_{name}.parquet"
        write_feature_table(table, paths[name])
    labels = sim["paper"].label
    counts = {
        "scans": sum(scans.values()),
        "segments": int(labels.size),
        "legs": int(np.sum(labels == LABEL_LEG)),
        "not_legs": int(np.sum(labels == LABEL_NOT_LEG)),
        "ambiguous": int(np.sum(labels == LABEL_UNKNOWN)),
    }

    models = (
        ["xgboost", "random_forest", "knn", "lightgbm"] if quick else [*PAPER_MODELS, "lightgbm"]
    )
    say("Table 1")
    table1, split = paper_table(
        sim["paper"], models, quick=quick, seed=seed, n_jobs=n_jobs, progress=say
    )
    baseline, _ = paper_table(
        sim["leigh"], ["random_forest"], quick=quick, seed=seed, n_jobs=n_jobs, progress=say
    )
    transfers: list[TransferResult] = [
        within(
            "sim, split first (stratified)",
            sim["paper"],
            grouped=False,
            quick=quick,
            seed=seed,
            n_jobs=n_jobs,
        ),
    ]
    real_results: dict[str, ModelResult] = {}
    real_tables: dict[str, FeatureTable] = {}
    if real is not None and not real.is_dir():
        msg = f"{real}: no such folder of real recordings (expected the leg_tracker bags)"
        raise DataFileError(msg)
    if real is not None:
        say("real recordings")
        real_tables = _real_tables(real, config)
        real_results, _ = paper_table(
            real_tables["paper"],
            ["xgboost"],
            quick=quick,
            seed=seed,
            n_jobs=n_jobs,
            time_inference=False,
            progress=say,
        )
        transfers.append(
            within(
                "real, grouped by recording, paper features",
                real_tables["paper"],
                grouped=True,
                quick=quick,
                seed=seed,
                n_jobs=n_jobs,
                progress=say,
            )
        )
        transfers.append(
            transfer(
                "sim to real (train: simulator, test: all real)",
                sim["paper"],
                real_tables["paper"],
                quick=quick,
                seed=seed,
                n_jobs=n_jobs,
                progress=say,
            )
        )

    boards: list[Scoreboard] = []
    if real is not None:
        say("real-data scoreboard: the shipped model")
        boards.append(score_model(load_default_model(), real, config))
        if not quick:
            # the coarser resolutions (legdet bench real) would double these folds' time
            board, _, _ = score_recipe(
                "default",
                real,
                config,
                seed=seed,
                progress=say,
                with_standing=False,
                with_coarser=False,
            )
            boards.append(board)

    t2, auto = table2_experiment(
        scale, seed, config, sim["paper"], quick=quick, n_jobs=n_jobs, progress=say
    )
    autolabelled = out / "features_autolabel.parquet"
    write_feature_table(auto, autolabelled)

    say("model files, plots and report")
    model_paths = _save_models(table1, sim["paper"], split, config, out / "models", seed)
    figures = plots(table1, transfers, out)
    data = {
        "legdet_version": legdet_version(),
        "seed": seed,
        "scale": scale,
        "quick": quick,
        "scans": scans,
        "counts": counts,
        "table1": model_results_data(table1),
        "baseline_leigh_random_forest": model_results_data(baseline),
        "real_paper_protocol": model_results_data(real_results),
        "transfers": transfer_data(transfers),
        "hard_negatives_test": hard_negatives(split.test),
        "table2": t2.as_dict(),
        "real_scoreboard": [b.as_dict() for b in boards],
        "step_seconds": _step_seconds(steps),
    }
    metrics_path = out / "metrics.json"
    with atomic_write(metrics_path) as tmp:
        tmp.write_text(json.dumps(data, indent=2, default=str), encoding="utf-8")
    report = out / "report.md"
    text = _report(
        sim,
        counts,
        scans,
        seed,
        scale,
        quick,
        config,
        table1,
        baseline,
        real_results,
        real_tables,
        boards,
        transfers,
        split.test,
        figures,
        model_paths,
        table2_section(t2),
    )
    with atomic_write(report) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return ReproduceResult(report, metrics_path, paths, counts, model_paths, autolabelled)


def _save_models(
    results: dict[str, ModelResult],
    table: FeatureTable,
    split: object,
    config: Config,
    folder: Path,
    seed: int,
) -> dict[str, Path]:
    """Save every Table 1 model as a self-describing ONNX file."""
    from legdet.learn.export import manifest_for, save_model  # noqa: PLC0415

    folder.mkdir(parents=True, exist_ok=True)
    saved = {}
    for name, r in results.items():
        manifest = manifest_for(r.fit, table, config, split, r.metrics, seed)
        saved[name] = save_model(r.fit.estimator, manifest, folder / f"{name}.legdet.onnx")
    return saved


def _report(
    sim: dict[str, FeatureTable],
    counts: dict[str, int],
    scans: dict[str, int],
    seed: int,
    scale: float,
    quick: bool,
    config: Config,
    table1: dict[str, ModelResult],
    baseline: dict[str, ModelResult],
    real_results: dict[str, ModelResult],
    real_tables: dict[str, FeatureTable],
    boards: list[Scoreboard],
    transfers: list[TransferResult],
    test: FeatureTable,
    figures: dict[str, Path],
    model_paths: dict[str, Path],
    table2: list[str],
) -> str:
    paper = sim["paper"]
    best_result = max(table1.values(), key=lambda r: r.metrics.f1)
    best_label = best_result.fit.label
    command = f"legdet reproduce --scale {scale:g} --seed {seed}" + (" --quick" if quick else "")
    lines = [
        "# legdet reproduce",
        "",
        f"legdet {legdet_version()}; command: `{command}`"
        + (" with `--real` (the leg_tracker recordings)." if real_tables else "."),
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
    hard = hard_negatives(test)
    grids = ", ".join(
        f"{r.fit.label} {r.fit.grid_size} settings on {r.fit.search_rows:,} rows"
        for r in table1.values()
    )
    lines += [
        f"| **all** | {counts['scans']} | {counts['segments']} | {counts['legs']} | "
        f"{counts['not_legs']} | {counts['ambiguous']} |",
        "| paper (section 5.4) | | | 18,890 | 12,536 | |",
        "",
        f"Segmentation: `{json.dumps(config.segment.model_dump())}`",
        "",
        "## Table 1: simulated data (the paper's protocol)",
        "",
        "All labelled segments balanced by undersampling (seeded), split 75/25 stratified, each "
        "model grid-searched with 5-fold stratified CV on F1 and refitted on the training side; "
        f"metrics on the balanced test side ({test.n_rows:,} segments). Grids: {grids}"
        + (" (quick grids)." if quick else "."),
        "",
        table1_markdown(table1),
        "",
        "Baseline (Leigh et al. 2015's 17 features, random forest, the same protocol): "
        + ", ".join(
            f"F1 {r.metrics.f1:.3f}, accuracy {r.metrics.accuracy:.3f}" for r in baseline.values()
        )
        + ".",
        "",
        f"**Why our figures differ from the paper's.** The paper's simulated models score "
        f"0.96-0.99 and ours {min(r.metrics.f1 for r in table1.values()):.2f}-"
        f"{max(r.metrics.f1 for r in table1.values()):.2f}: legdet's simulated test set is "
        "harder than a perfect laser in CoppeliaSim. Its scans carry mixed pixels, grazing "
        "losses and dropouts; its group scenario seats people on chairs whose legs stand beside "
        "their shins (merged segments are left out, but neighbours remain); its objects include "
        f"leg-sized poles and bins ({hard.get('leg_like_not_legs', 0):,} of the "
        f"{hard.get('not_legs', 0):,} non-leg test segments are 5-25 cm wide with a Taubin "
        "radius of 3-20 cm, like a leg). F1 hardly depends on range (see f1_by_range.png), so "
        f"sparse far legs are not the reason. Where the best model ({best_label}) errs:",
        "",
        errors_by_recording(best_result, test),
        "",
        "## Inference time (Table 2, last two columns)",
        "",
        "Time to classify 1,000 samples, over 19 distinct splits of the balanced data set, one "
        "thread, after warm-up; each model's own `predict_proba` as in the paper.",
        "",
        timing_markdown(table1),
        "",
        *table2,
        "## Real data",
        "",
    ]
    if real_tables:
        counts_real = {
            fs: (int(np.sum(t.label == 1)), int(np.sum(t.label == 0)), t.n_rows)
            for fs, t in real_tables.items()
        }
        legs, negs, rows = counts_real["paper"]
        lines += [
            f"The leg_tracker recordings: {legs:,} legs and {negs:,} not legs among {rows:,} "
            "segments (positions within 0.1 m of a hand-checked leg position are legs; "
            "segments of those bags that match nothing are unknown; every segment of "
            "`negative_2.bag` is not a leg).",
            "",
            "Paper's protocol on the real recordings (XGBoost, balanced test):",
            "",
            format_table(
                [(r.fit.label, r.metrics) for r in real_results.values()],
                PAPER_TABLE2_METRICS,
                digits=4,
            ),
            "",
            "Table 2 proper (data labelled by camera, the four models of section 6.3) is above, "
            "on the simulator; real recordings with images go through `legdet autolabel`.",
            "",
            "### The real-data scoreboard",
            "",
            "What a robot sees (`legdet bench real`): every labelled real segment, on the natural "
            "class distribution, at the shipped threshold; false legs and people per scan on "
            "each laser of `negative_2.bag`, where nobody was present. The shipped model was "
            "trained on these recordings, so its row is not held out; the grouped "
            "cross-validation of its recipe is (each fold tests one positive recording and a "
            "laser that its model never saw; the threshold is chosen inside the training side).",
            "",
            scoreboard_markdown(boards),
        ]
    else:
        lines += [
            "No real recordings were given (`--real DIR`), so the real-data tables are left "
            "out. Table 2 proper (data labelled by camera) is above, on the simulator; real "
            "recordings with images go through `legdet autolabel`.",
            "",
        ]
    lines += [
        "## Honest protocols: split first, natural class distribution",
        "",
        "Balancing the test side, as the paper does, hides how many false alarms a robot sees: "
        "on the natural distribution legs are a minority. Here the split comes first "
        "(stratified, or grouped so that no recording is on both sides), only the training "
        "side is balanced, and metrics are given on the balanced test side (the paper's view) "
        "and on the natural one, with the peak F1 over thresholds. A reference implementation "
        "on the leg_tracker bags (nine features, XGBoost depth 6 / 200 trees, 75/25) gave F1 "
        "0.88 balanced and 0.49 natural.",
        "",
        transfer_markdown(transfers),
        "",
        "## Which features carry the information",
        "",
        "ROC-AUC of each paper feature used alone as a score (0.5: no information; 0 or 1: "
        "perfect):",
        "",
        "| feature | AUC | median, legs | median, not legs |",
        "|---|---:|---:|---:|",
    ]
    for j, column in enumerate(paper.columns):
        v = paper.values[:, j]
        lab = paper.label
        lines.append(
            f"| {column} | {feature_auc(v, lab):.3f} | "
            f"{np.median(v[lab == 1]) if np.any(lab == 1) else math.nan:.4g} | "
            f"{np.median(v[lab == 0]) if np.any(lab == 0) else math.nan:.4g} |"
        )
    n_points = paper.values[:, paper.columns.index("n_points")]
    angles = paper.values[:, paper.columns.index("angles")]
    literal = (n_points - 2.0) * math.pi
    lines += [
        "",
        "The paper's literal 'sum of the interior angles of the polygon' is (n - 2) * pi for "
        f"any simple polygon: its AUC is {feature_auc(literal, paper.label):.3f}, exactly that "
        f"of `n_points` ({feature_auc(n_points, paper.label):.3f}), and among segments of one "
        "point count it is a constant (separation 0.5). legdet's `angles`, the mean inscribed "
        f"angle, has AUC {feature_auc(angles, paper.label):.3f} overall and separates legs "
        f"{auc_within_counts(angles, n_points, paper.label):.3f} (max(AUC, 1 - AUC), weighted) "
        "among segments of equal point count: information the point count does not hold.",
        "",
        "## Files",
        "",
        "- `metrics.json`: every figure of this report.",
        "- `features_paper.parquet`, `features_leigh.parquet`, `features_combined.parquet`: the "
        "labelled feature tables.",
        "- `features_autolabel.parquet`: Table 2's auto-labelled table (paper features).",
        *[
            f"- `models/{p.name}`: {name}, ONNX with its manifest."
            for name, p in model_paths.items()
        ],
        *[f"- `{p.name}`" for p in figures.values()],
        "",
        *[f"![{name}]({p.name})" for name, p in figures.items()],
        "",
    ]
    return "\n".join(lines)
