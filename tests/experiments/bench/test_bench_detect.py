"""``legdet bench detect`` runs, tiny, and reports every figure (no timing asserts)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from legdet.cli.main import app

runner = CliRunner()
LEG_TRACKER = Path(__file__).resolve().parents[4] / "shared" / "data" / "leg_tracker"


def _positive(timing: dict[str, float]) -> bool:
    return all(timing[k] > 0 for k in ("median_us", "p99_us", "mean_us"))


def test_bench_detect_json_has_every_figure() -> None:
    real = ["--real", str(LEG_TRACKER)] if LEG_TRACKER.is_dir() else []
    result = runner.invoke(
        app, ["bench", "detect", "--scans", "4", "--repeats", "1", "--json", *real]
    )
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    assert set(data) >= {
        "read",
        "track",
        "classifiers",
        "classifier_used",
        "classifier_fastest",
        "classifier_rows_per_call",
        "goal_median_us",
        "goal_speedup",
        "cases",
        "machine",
    }
    assert "excluded" in data["read"]
    assert set(data["classifiers"]) == {
        "onnxruntime (model file session)",
        "xgboost Booster.inplace_predict",
        "xgboost XGBClassifier.predict_proba",
        "compiled trees (numba)",
    }
    assert all(_positive(t) for t in data["classifiers"].values())
    assert data["classifier_used"] == "compiled trees (numba)"
    assert data["classifier_rows_per_call"] > 0
    names = [case["name"] for case in data["cases"]]
    assert names == (["lms200_sim", "real_768"] if real else ["lms200_sim"])
    for case in data["cases"]:
        assert case["scans"] == 4
        assert case["beams"] == (361 if case["name"] == "lms200_sim" else 768)
        for key in ("legdet", "legdet_detect", "reference"):
            assert _positive(case[key])
        assert set(case["stages"]) >= {"segment", "features", "classify", "pair"}
        assert all(_positive(t) for t in case["stages"].values())
        assert case["speedup_median"] > 0
        assert case["segments_per_scan"] > 0
    if real:
        assert data["cases"][1]["read_us_per_scan"] > 0


def test_bench_detect_table() -> None:
    result = runner.invoke(app, ["bench", "detect", "--scans", "3", "--repeats", "1"])
    assert result.exit_code == 0, result.output
    for text in ("lms200_sim", "classify", "reference", "compiled trees", "faster than"):
        assert text in result.output


@pytest.mark.parametrize("option", ["--scans", "--repeats"])
def test_bench_detect_refuses_zero(option: str) -> None:
    assert runner.invoke(app, ["bench", "detect", option, "0"]).exit_code == 2
