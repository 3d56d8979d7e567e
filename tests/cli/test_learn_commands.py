"""The learning commands (train, evaluate, reproduce), run in-process as a user would."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner

import legdet.experiments.default_model
import legdet.experiments.reproduce
from legdet.cli.main import app, main
from legdet.config import Config
from legdet.errors import ConfigError, DataFileError, FeatureError, ModelFileError
from legdet.experiments.reproduce import ReproduceResult
from legdet.features.table import FeatureTable
from legdet.io.tables import read_feature_table, read_feature_tables, write_feature_table
from legdet.model.default import default_model_path
from legdet.model.file import load_model
from legdet.sim.labels import labelled_features
from legdet.sim.scenarios import make_scenario
from legdet.sim.simulate import simulate

runner = CliRunner()


def _features(feature_set: str) -> FeatureTable:
    config = Config().with_overrides("features", feature_set=feature_set)
    return FeatureTable.concatenate(
        [
            labelled_features(simulate(make_scenario(name, 0, 20), config.sim), config)
            for name in ("group", "objects")
        ]
    )


@pytest.fixture(scope="module")
def tables(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The same small simulated scenes as paper and as leigh features."""
    folder = tmp_path_factory.mktemp("tables")
    paths = {}
    for name in ("paper", "leigh"):
        paths[name] = folder / f"{name}.parquet"
        write_feature_table(_features(name), paths[name])
    return paths


@pytest.fixture(scope="module")
def trained(tables: dict[str, Path], tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The output folder of ``legdet train paper.parquet --models xgboost --quick``."""
    out = tmp_path_factory.mktemp("train") / "out"
    args = ["train", str(tables["paper"]), "--out", str(out), "--models", "xgboost", "--quick"]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "XGBoost: F1 0." in result.output
    assert "(paper's protocol, 0." in result.output  # and the held-out F1 beside it
    return out


def test_train_writes_a_model_file(trained: Path) -> None:
    path = trained / "models" / "xgboost.legdet.onnx"
    assert sorted(p.name for p in (trained / "models").iterdir()) == ["xgboost.legdet.onnx"]
    model = load_model(path, feature_set="paper")
    assert model.manifest.model_name == "xgboost"
    assert model.manifest.feature_set == "paper"
    assert model.manifest.training["grid_size"] == 2  # the quick grid


def test_train_writes_report_and_metrics(trained: Path, tables: dict[str, Path]) -> None:
    report = (trained / "report.md").read_text(encoding="utf-8")
    assert report.startswith("# legdet train")
    assert str(tables["paper"]) in report
    assert "| XGBoost |" in report
    assert "(paper 0.994)" in report
    metrics = json.loads((trained / "metrics.json").read_text(encoding="utf-8"))
    assert list(metrics) == ["xgboost"]
    assert 0.5 < metrics["xgboost"]["metrics"]["f1"] <= 1.0
    # and what a robot sees: fitted again on a training side split first by whole recordings,
    # tested on the others at their natural class distribution
    assert "## Held out: what a robot sees" in report
    held = metrics["xgboost"]["held_out"]
    assert held["title"] in ("held out by recording", "held out by blocks of scans")
    assert f"| {held['title']} | XGBoost |" in report
    assert held["natural"]["threshold"] == 0.5  # the saved model's
    assert 0.0 <= held["natural"]["f1"] <= 1.0
    assert held["test_counts"]["not_legs"] > held["test_counts"]["legs"]  # natural: not balanced


def test_train_natural_saves_the_threshold_it_chose(
    tables: dict[str, Path], tmp_path: Path
) -> None:
    out = tmp_path / "out"
    args = ["train", str(tables["paper"]), "--out", str(out), "--quick", "--natural"]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "held out, natural, at threshold" in result.output
    metrics = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
    threshold = metrics["xgboost"]["threshold"]
    assert 0.0 < threshold < 1.0
    held = metrics["xgboost"]["held_out"]
    assert held["title"].startswith("natural training, held out by ")
    assert held["natural"]["threshold"] == threshold  # scored where the robot will run it
    counts = held["train_counts"]
    assert counts["not_legs"] != counts["legs"]  # fitted on the natural rows, not balanced
    model = load_model(out / "models" / "xgboost.legdet.onnx", feature_set="paper")
    assert model.manifest.threshold == threshold
    assert model.manifest.training["is_balanced"] is False
    report = (out / "report.md").read_text(encoding="utf-8")
    assert report.startswith("# legdet train --natural")
    assert "(paper 0.994)" not in report  # not the paper's protocol


def test_train_can_leave_the_held_out_scores_out(tables: dict[str, Path], tmp_path: Path) -> None:
    out = tmp_path / "out"
    args = ["train", str(tables["paper"]), "--out", str(out), "--quick", "--no-held-out"]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "Held out" not in (out / "report.md").read_text(encoding="utf-8")
    metrics = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
    assert "held_out" not in metrics["xgboost"]


def test_evaluate_prints_natural_and_balanced_rows(trained: Path, tables: dict[str, Path]) -> None:
    model = trained / "models" / "xgboost.legdet.onnx"
    result = runner.invoke(app, ["evaluate", str(model), str(tables["paper"])])
    assert result.exit_code == 0, result.output
    rows = [line for line in result.output.splitlines() if line.startswith("| xgboost")]
    names = sorted(r.split("|")[1].strip().split(",")[0] for r in rows)
    assert names == ["xgboost (balanced", "xgboost (natural"]
    assert "| Model | Accuracy | Precision | Recall | F1-Score |" in result.output


def test_evaluate_on_another_feature_set_names_the_mismatch(
    trained: Path, tables: dict[str, Path]
) -> None:
    model = trained / "models" / "xgboost.legdet.onnx"
    result = runner.invoke(app, ["evaluate", str(model), str(tables["leigh"])])
    assert result.exit_code != 0
    assert isinstance(result.exception, ModelFileError)
    message = str(result.exception)
    assert "trained on feature set 'paper'" in message
    assert "got 'leigh'" in message
    assert str(model) in message


def test_train_takes_positives_and_negatives_as_separate_tables(
    tables: dict[str, Path], tmp_path: Path
) -> None:
    whole = read_feature_table(tables["paper"])
    legs, negatives = tmp_path / "legs.parquet", tmp_path / "negatives.parquet"
    write_feature_table(whole.select(whole.label == 1), legs)
    write_feature_table(whole.select(whole.label != 1), negatives)
    both = read_feature_tables([legs, negatives])
    assert both.n_rows == whole.n_rows
    assert np.count_nonzero(both.label == 1) == np.count_nonzero(whole.label == 1)
    out = tmp_path / "out"
    args = ["train", str(legs), str(negatives), "--out", str(out), "--quick"]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    model = load_model(out / "models" / "xgboost.legdet.onnx", feature_set="paper")
    training = model.manifest.training
    assert training["legs"] > 0  # from legs.parquet only
    assert training["not_legs"] > 0  # from negatives.parquet only
    report = (out / "report.md").read_text(encoding="utf-8")
    assert str(legs) in report
    assert str(negatives) in report


def test_train_refuses_tables_of_other_features_naming_the_file(
    tables: dict[str, Path], tmp_path: Path
) -> None:
    out = tmp_path / "out"
    args = ["train", str(tables["paper"]), str(tables["leigh"]), "--out", str(out), "--quick"]
    result = runner.invoke(app, args)
    assert isinstance(result.exception, DataFileError)
    message = str(result.exception)
    assert message.startswith(f"{tables['leigh']}: feature set 'leigh' with columns")
    assert f"{tables['paper']} has 'paper'" in message
    assert "\n" not in message
    assert not out.exists()
    with pytest.raises(DataFileError, match="no feature table given"):
        read_feature_tables([])


def test_train_with_an_unknown_model_is_a_clear_error(
    tables: dict[str, Path], tmp_path: Path
) -> None:
    out = tmp_path / "out"
    args = ["train", str(tables["paper"]), "--out", str(out), "--models", "xgboost,nope"]
    result = runner.invoke(app, args)
    assert isinstance(result.exception, ConfigError)
    assert "no model 'nope'" in str(result.exception)
    assert "xgboost, random_forest" in str(result.exception)  # the models there are
    assert not out.exists()  # refused before any training


def test_train_with_an_unknown_model_prints_one_line(
    tables: dict[str, Path],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    argv = ["legdet", "train", str(tables["paper"]), "--out", str(tmp_path), "--models", "nope"]
    monkeypatch.setattr(sys, "argv", argv)
    with pytest.raises(SystemExit) as done:
        main()
    assert done.value.code == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: no model 'nope'")
    assert "\n" not in err


def test_train_on_unlabelled_rows_is_a_clear_error(tmp_path: Path) -> None:
    table = _features("paper")
    unlabelled = table.with_labels(np.full(table.n_rows, -1, np.int8))
    path = tmp_path / "unlabelled.parquet"
    write_feature_table(unlabelled, path)
    result = runner.invoke(app, ["train", str(path), "--out", str(tmp_path / "out"), "--quick"])
    assert isinstance(result.exception, FeatureError)
    assert "no rows of class legs" in str(result.exception)


# --- reproduce: the command's own choices, the pipeline faked ---------------------------------


@pytest.fixture
def calls(monkeypatch: pytest.MonkeyPatch) -> list[dict[str, Any]]:
    """Replace the library's ``reproduce`` by a recorder of its arguments."""
    seen: list[dict[str, Any]] = []

    def fake(out: Path, **kw: Any) -> ReproduceResult:
        seen.append({"out": out, **kw})
        counts = {"scans": 3, "segments": 20, "legs": 8, "not_legs": 10, "ambiguous": 2}
        return ReproduceResult(out / "report.md", out / "metrics.json", {}, counts)

    monkeypatch.setattr(legdet.experiments.reproduce, "reproduce", fake)
    return seen


def test_reproduce_quick_uses_a_tenth_of_the_data(
    calls: list[dict[str, Any]], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    result = runner.invoke(app, ["reproduce", "--out", "rep", "--quick"])
    assert result.exit_code == 0, result.output
    (call,) = calls
    assert call["out"] == Path("rep")
    assert (call["scale"], call["quick"], call["seed"]) == (0.1, True, 0)
    assert call["real"] is None  # no ../shared/data/leg_tracker here
    assert "3 scans: 20 segments, 8 legs, 10 not legs, 2 ambiguous" in result.output


def test_reproduce_keeps_a_given_scale_and_finds_the_real_bags(
    calls: list[dict[str, Any]], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    work = tmp_path / "project" / "main"
    work.mkdir(parents=True)
    (tmp_path / "project" / "shared" / "data" / "leg_tracker").mkdir(parents=True)
    monkeypatch.chdir(work)
    result = runner.invoke(app, ["reproduce", "--out", "rep", "--quick", "--scale", "0.05"])
    assert result.exit_code == 0, result.output
    (call,) = calls
    assert call["scale"] == 0.05
    assert call["real"] == Path("..") / "shared" / "data" / "leg_tracker"


def test_reproduce_takes_an_explicit_real_folder(
    calls: list[dict[str, Any]], tmp_path: Path
) -> None:
    result = runner.invoke(
        app, ["reproduce", "--out", str(tmp_path), "--real", str(tmp_path / "bags")]
    )
    assert result.exit_code == 0, result.output
    (call,) = calls
    assert (call["scale"], call["quick"]) == (1.0, False)
    assert call["real"] == tmp_path / "bags"


@pytest.fixture
def fake_build(monkeypatch: pytest.MonkeyPatch) -> list[Path | None]:
    """Replace the default-model recipe by one that records its output and trains nothing."""
    calls: list[Path | None] = []

    def build(out: Path | None = None, **_kwargs: Any) -> Path:
        calls.append(out)
        return out if out is not None else Path("nowhere")

    monkeypatch.setattr(legdet.experiments.default_model, "build_default_model", build)
    return calls


def test_default_model_without_out_refuses_to_overwrite_the_package(
    fake_build: list[Path | None],
) -> None:
    installed = default_model_path()
    before = installed.read_bytes()
    result = runner.invoke(app, ["default-model"])
    assert isinstance(result.exception, ConfigError)
    message = str(result.exception)
    assert f"model {installed} is not overwritten unless named (--out {installed})" in message
    assert fake_build == []  # refused before any training
    assert installed.read_bytes() == before


def test_default_model_writes_where_out_names_the_package_included(
    fake_build: list[Path | None], tmp_path: Path
) -> None:
    mine = tmp_path / "mine.legdet.onnx"
    result = runner.invoke(app, ["default-model", "--out", str(mine)])
    assert result.exit_code == 0, result.output
    installed = default_model_path()
    result = runner.invoke(app, ["default-model", "--out", str(installed)])
    assert result.exit_code == 0, result.output
    assert fake_build == [mine, installed]


def test_train_on_a_table_too_small_for_the_folds_says_what_it_needs(tmp_path: Path) -> None:
    table = _features("paper")
    keep = np.zeros(table.n_rows, bool)
    keep[np.flatnonzero(table.label == 1)[:6]] = True
    keep[np.flatnonzero(table.label == 0)[:9]] = True
    path = tmp_path / "tiny.parquet"
    write_feature_table(table.select(keep), path)
    out = tmp_path / "out"
    result = runner.invoke(app, ["train", str(path), "--out", str(out), "--quick"])
    assert isinstance(result.exception, FeatureError), result.output
    assert str(result.exception) == (
        f"{path}: train: 6 legs and 9 not legs labelled; the paper's protocol (75% training side, "
        "5-fold cross-validation) needs at least 7 rows of each class"
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tiny.parquet"]
