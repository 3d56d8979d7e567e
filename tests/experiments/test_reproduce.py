"""``reproduce``: the paper's pipeline on the simulator, written up as report, JSON and files."""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from sklearn.pipeline import Pipeline

import legdet.experiments.protocols
import legdet.learn.export
import legdet.learn.positions
import legdet.learn.train
from legdet.config import Config
from legdet.experiments.reproduce import PAPER_SCENARIOS, ReproduceResult, reproduce
from legdet.features.table import FeatureTable
from legdet.io.tables import read_feature_table
from legdet.learn.datasets import labelled, xy
from legdet.model.file import load_model
from legdet.sim.scenarios import DEFAULT_SCANS

LEG_TRACKER = Path(__file__).resolve().parents[3] / "shared" / "data" / "leg_tracker"
SCALE = 0.02
QUICK_MODELS = ["xgboost", "random_forest", "knn", "lightgbm"]
THIN = 8
SECTIONS = (
    "## Table 1",
    "## Inference time",
    "## Table 2",
    "## Real data",
    "## Honest protocols",
)
TABLE2_MODELS = ["xgboost", "random_forest", "knn", "svm_rbf"]


@dataclass(frozen=True)
class Run:
    """What one ``reproduce`` call returned, and what it handed to the library on the way."""

    out: Path
    result: ReproduceResult
    saved: dict[str, Pipeline]
    fit_n_jobs: list[int]


def _strict_json(text: str) -> Any:
    def refuse(name: str) -> None:
        msg = f"not JSON: {name}"
        raise ValueError(msg)

    return json.loads(text, parse_constant=refuse)


def _run(out: Path, real: Path | None, mp: pytest.MonkeyPatch) -> Run:
    saved: dict[str, Pipeline] = {}
    fit_n_jobs: list[int] = []
    save_model = legdet.learn.export.save_model
    fit_model = legdet.learn.train.fit_model

    def spy_save(pipeline: Pipeline, manifest: Any, path: Path | str, **kw: Any) -> Path:
        saved[manifest.model_name] = pipeline
        return save_model(pipeline, manifest, path, **kw)

    def spy_fit(*args: Any, **kw: Any) -> Any:
        fit_n_jobs.append(kw.get("n_jobs", 2))
        return fit_model(*args, **kw)

    mp.setattr(legdet.learn.export, "save_model", spy_save)
    mp.setattr(legdet.experiments.protocols, "fit_model", spy_fit)
    result = reproduce(out, scale=SCALE, quick=True, real=real, n_jobs=1)
    return Run(out, result, saved, fit_n_jobs)


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Run:
    with pytest.MonkeyPatch.context() as mp:
        return _run(tmp_path_factory.mktemp("reproduce") / "out", None, mp)


def test_report_has_its_sections(run: Run) -> None:
    assert run.result.report == run.out / "report.md"
    report = run.result.report.read_text(encoding="utf-8")
    positions = [report.find(section) for section in SECTIONS]
    assert all(p >= 0 for p in positions), positions
    assert positions == sorted(positions)
    assert "No real recordings were given" in report
    assert "--scale 0.02 --seed 0 --quick" in report


def test_report_has_table1_with_the_papers_figures(run: Run) -> None:
    report = run.result.report.read_text(encoding="utf-8")
    table1 = report[report.index("## Table 1") : report.index("## Inference time")]
    for label in ("XGBoost", "Random Forest", "KNN", "LightGBM"):
        assert f"| {label} |" in table1
    assert "(paper 0.994)" in table1  # XGBoost's
    timing = report[report.index("## Inference time") : report.index("## Real data")]
    assert "| XGBoost |" in timing
    assert "(paper 2.0)" in timing


def test_report_has_table2_on_auto_labelled_data(run: Run) -> None:
    report = run.result.report.read_text(encoding="utf-8")
    table2 = report[report.index("## Table 2") : report.index("## Real data")]
    assert "| Model | F1-Score | Accuracy | Precision | Recall | Mean (ms) | STD (ms) |" in table2
    for label in ("XGBoost", "Random Forest", "KNN", "SVM (kernel=rbf)"):
        assert table2.count(f"| {label} |") == 2, label  # test split, and the truth
    assert "(paper 0.9944)" in table2  # XGBoost's F1
    assert "| **all** |" in table2  # the label quality
    data = _strict_json(run.result.metrics.read_text(encoding="utf-8"))["table2"]
    assert list(data["models"]) == TABLE2_MODELS
    assert set(data["truth"]) == set(TABLE2_MODELS)
    assert set(data["label_quality"]) == {"single", "group", "objects", "random"}
    counts = data["counts"]
    assert counts["legs"] > 50
    assert counts["not_legs"] > 50
    assert counts["samples"] <= round(19_632 * SCALE) + 1
    for row in data["models"].values():
        assert row["inference_time"]["n_splits"] == 19
    assert run.result.autolabelled == run.out / "features_autolabel.parquet"
    auto = read_feature_table(run.result.autolabelled)
    assert auto.n_rows == counts["segments"]
    assert int(np.sum(auto.label == 1)) == counts["legs"]


def test_report_links_figures_that_exist(run: Run) -> None:
    report = run.result.report.read_text(encoding="utf-8")
    figures = re.findall(r"!\[[^]]*\]\(([^)]+)\)", report)
    assert {"confusion.png", "pr_curves.png", "f1_by_range.png"} <= set(figures)
    for name in figures:
        assert (run.out / name).read_bytes().startswith(b"\x89PNG")


def test_metrics_json_holds_the_figures(run: Run) -> None:
    assert run.result.metrics == run.out / "metrics.json"
    data = _strict_json(run.result.metrics.read_text(encoding="utf-8"))
    assert {"table1", "transfers", "counts"} <= set(data)
    assert data["counts"] == run.result.counts
    assert list(data["table1"]) == QUICK_MODELS
    assert data["scans"] == {n: round(DEFAULT_SCANS[n] * SCALE) for n in PAPER_SCENARIOS}
    assert [t["title"] for t in data["transfers"]] == ["sim, split first (stratified)"]
    assert data["real_paper_protocol"] == {}
    for name, row in data["table1"].items():
        assert 0.0 <= row["metrics"]["f1"] <= 1.0, name
        assert row["inference_time"]["n_splits"] == 19


def test_counts_add_up(run: Run) -> None:
    counts = run.result.counts
    assert counts["scans"] == sum(round(DEFAULT_SCANS[n] * SCALE) for n in PAPER_SCENARIOS)
    assert counts["legs"] + counts["not_legs"] + counts["ambiguous"] == counts["segments"]
    assert counts["legs"] > 50
    assert counts["not_legs"] > 50


def test_feature_tables_are_written(run: Run) -> None:
    assert set(run.result.tables) == {"paper", "leigh", "combined"}
    paper = read_feature_table(run.result.tables["paper"])
    assert paper.n_rows == run.result.counts["segments"]
    assert int(np.sum(paper.label == 1)) == run.result.counts["legs"]
    assert set(np.unique(paper.recording)) == set(PAPER_SCENARIOS)
    for name, path in run.result.tables.items():
        assert path == run.out / f"features_{name}.parquet"
        table = read_feature_table(path)
        assert table.feature_set == name
        np.testing.assert_array_equal(table.label, paper.label)


def test_one_model_file_per_table1_model(run: Run) -> None:
    assert list(run.result.models) == QUICK_MODELS
    assert sorted(p.name for p in (run.out / "models").iterdir()) == sorted(
        f"{name}.legdet.onnx" for name in QUICK_MODELS
    )


def test_model_files_load_and_agree_with_the_fitted_models(run: Run) -> None:
    paper = labelled(read_feature_table(run.result.tables["paper"]))
    X, _ = xy(paper)
    assert set(run.saved) == set(QUICK_MODELS)
    for name, path in run.result.models.items():
        loaded = load_model(path, feature_set="paper", columns=paper.columns)
        assert loaded.manifest.model_name == name
        want = run.saved[name].predict_proba(X)[:, 1]
        np.testing.assert_allclose(loaded.predict_proba(X), want, atol=1e-4, err_msg=name)


def test_n_jobs_reaches_every_grid_search(run: Run) -> None:
    # reproduce(n_jobs=1) documents n_jobs as the parallel fits of each grid search.
    assert run.fit_n_jobs
    assert run.fit_n_jobs == [1] * len(run.fit_n_jobs)


@pytest.mark.skipif(not LEG_TRACKER.is_dir(), reason=f"needs the leg_tracker bags in {LEG_TRACKER}")
def test_real_recordings_add_their_rows(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # Every fourth scan of the real bags (a fifth of the rows) keeps the run to seconds; the
    # bags are still read, segmented and labelled by the library.
    read = legdet.learn.positions.leg_tracker_table

    def thinned(folder: Path, config: Config) -> FeatureTable:
        table = read(folder, config)
        return table.select(table.scan_index % THIN == 0)

    monkeypatch.setattr(legdet.learn.positions, "leg_tracker_table", thinned)
    real = _run(tmp_path / "out", LEG_TRACKER, monkeypatch)
    report = real.result.report.read_text(encoding="utf-8")
    assert "with `--real`" in report
    assert "No real recordings were given" not in report
    section = report[report.index("## Real data") : report.index("## Honest protocols")]
    assert "The leg_tracker recordings:" in section
    assert "| XGBoost |" in section
    honest = report[report.index("## Honest protocols") :]
    for title in (
        "real, grouped by recording, paper features",
        "sim to real (train: simulator, test: all real)",
    ):
        assert f"| {title} |" in honest
    assert "### The real-data scoreboard" in section
    assert "default.legdet.onnx (model file; trained on these, not held out)" in section
    assert "false_people_per_scan" in section
    data = _strict_json(real.result.metrics.read_text(encoding="utf-8"))
    assert list(data["real_paper_protocol"]) == ["xgboost"]
    (board,) = data["real_scoreboard"]  # quick: the shipped model only, no cross-validation
    assert board["how"] == "model file"
    assert len(board["negatives"]) == 3
    titles = [t["title"] for t in data["transfers"]]
    assert titles[0] == "sim, split first (stratified)"
    assert "sim to real (train: simulator, test: all real)" in titles
    sim_to_real = data["transfers"][titles.index("sim to real (train: simulator, test: all real)")]
    assert sim_to_real["test_counts"]["legs"] < sim_to_real["test_counts"]["not_legs"]
