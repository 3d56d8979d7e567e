"""legdet bench resolution: models trained at one angular resolution, tested at others."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from legdet.cli.main import app
from legdet.errors import ConfigError
from legdet.experiments.bench.resolution import (
    FEATURE_SETS,
    MAX_LOSS,
    SENSORS,
    bench_resolution,
    resolution_markdown,
)


def test_every_scanner_pair_is_scored_and_the_loss_is_against_the_diagonal() -> None:
    assert SENSORS[0] == "hokuyo_utm30lx"
    assert SENSORS[-1] == "rplidar_a1"  # 0.25 ... 1 degree
    result = bench_resolution(
        train_rooms=2, test_rooms=1, scans=10, seed=3, sensors=("hokuyo_utm30lx", "rplidar_a1")
    )
    n = 2
    assert result.angle_steps_deg[0] <= 0.25
    assert result.angle_steps_deg[-1] >= 1.0
    for name in FEATURE_SETS:
        f1 = result.f1[name]
        assert len(f1) == n
        assert all(len(row) == n for row in f1)
        assert all(0.0 <= v <= 1.0 for row in f1 for v in row)
        assert all(f1[i][i] > 0.0 for i in range(n))  # a model finds legs at its own resolution
        loss = result.loss(name)
        assert all(loss[i][i] == 0.0 for i in range(n))
        assert loss[0][1] == f1[1][1] - f1[0][1]
        assert result.worst_loss(name) == max(
            loss[i][j] for i in range(n) for j in range(n) if i != j
        )
        # A threshold per resolution: chosen on the second training room, each scanner's view.
        by_step, thresholds = result.f1_by_step[name], result.thresholds[name]
        assert [len(row) for row in by_step] == [n] * n
        assert all(0.0 <= t <= 1.0 for row in thresholds for t in row)
        assert result.worst_loss(name, by_step=True) == max(
            by_step[j][j] - by_step[i][j] for i in range(n) for j in range(n) if i != j
        )
    for name in FEATURE_SETS:  # one scanner left out: with two, trained on the other one
        assert result.f1_without[name] == pytest.approx(
            [result.f1[name][1][0], result.f1[name][0][1]]
        )
        lost = result.loss_left_out(name)
        pairs = zip(result.f1_pooled[name], result.f1_without[name], strict=True)
        assert lost == [a - b for a, b in pairs]
        assert all(0.0 <= v <= 1.0 for v in result.ap_pooled[name] + result.ap_without[name])
        worst = result.as_dict()["worst_loss_left_out"]
        assert isinstance(worst, dict)
        assert worst[name] == max(lost)
    text = resolution_markdown(result)
    assert text.count("Worst F1 lost on a resolution left out:") == len(FEATURE_SETS)
    assert text.count("Worst F1 lost on another resolution:") == len(FEATURE_SETS)
    assert text.count("a threshold per resolution:") == len(FEATURE_SETS)
    assert f"target <= {MAX_LOSS}" in text
    assert all(result.test_rows)
    assert all(result.train_rows)


def test_the_command_writes_json_and_refuses_bad_options(tmp_path: Path) -> None:
    one = CliRunner().invoke(app, ["bench", "resolution", "--sensor", "rplidar_a1"])
    assert isinstance(one.exception, ConfigError)
    assert "compare at least two" in str(one.exception)
    bad = CliRunner().invoke(app, ["bench", "resolution", "--out", str(tmp_path / "r.txt")])
    assert bad.exit_code != 0
    assert not (tmp_path / "r.txt").exists()
    out = tmp_path / "r.json"
    args = ["bench", "resolution", "--train-rooms", "1", "--test-rooms", "1", "--scans", "6"]
    args += ["--sensor", "sick_lms200", "--sensor", "rplidar_a1"]
    result = CliRunner().invoke(app, [*args, "--out", str(out)])
    assert result.exit_code == 0, result.output
    data = json.loads(out.read_text())
    assert set(data["worst_loss"]) == set(FEATURE_SETS)
    assert data["worst_loss_by_step"] == {}  # one training room: no validation rooms
    assert data["max_loss"] == MAX_LOSS
    assert set(data["worst_loss_left_out"]) == set(FEATURE_SETS)
    one_set = CliRunner().invoke(app, [*args, "--features", "paper", "--json"])
    assert one_set.exit_code == 0, one_set.output
    assert set(json.loads(one_set.output)["f1"]) == {"paper"}
