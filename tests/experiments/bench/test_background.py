"""``legdet bench background``: background labels against a known answer and the hand labels."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from legdet.cli.main import app
from legdet.config import Config, SimConfig
from legdet.errors import DataFileError
from legdet.experiments.bench import background
from legdet.experiments.bench.background import (
    POSITIVE_BAGS,
    score_simulated,
    simulated_markdown,
)
from legdet.experiments.bench.people import robot_drives
from legdet.sim.recording import Recording
from legdet.sim.scenarios import make_scenario
from legdet.sim.simulate import Scenario, simulate

LEG_TRACKER = Path(__file__).resolve().parents[4] / "shared" / "data" / "leg_tracker"


def test_simulated_rooms_of_a_standing_scanner_give_legs_that_are_legs() -> None:
    config = Config()
    scores = score_simulated(config, rooms=3, n_scans=150)
    assert len(scores) == 3
    for name in scores:  # only rooms whose robot stands: a driving scanner has no background
        seed = int(name.split(":")[1])
        room = make_scenario("random", seed, 2, "leg_tracker")
        assert not robot_drives(simulate(room, config.sim))
    legs = sum(a.legs for a in scores.values())
    correct = sum(a.legs_correct for a in scores.values())
    assert legs >= 100  # people walk past in these rooms
    assert correct / legs >= 0.98  # the target, where every answer is known
    assert all(a.negatives > 1000 for a in scores.values())  # the room itself
    table = simulated_markdown(scores, 150)
    assert "150 scans each" in table
    assert all(f"| {name} |" in table for name in scores)
    assert f"| **all** | {sum(a.n_rows for a in scores.values())} | {legs} | {correct} |" in table


def test_the_rooms_tried_are_bounded(monkeypatch: pytest.MonkeyPatch) -> None:
    # where every robot drives, it gives up after 4 seeds per room asked for, with none found
    tried: list[int] = []

    def simulated(scenario: Scenario, config: SimConfig) -> Recording:
        tried.append(scenario.seed)
        return simulate(scenario, config)

    monkeypatch.setattr(background, "simulate", simulated)
    monkeypatch.setattr(background, "robot_drives", lambda recording: True)
    assert score_simulated(Config(), rooms=2, n_scans=2, first_seed=3000) == {}
    assert tried == list(range(3000, 3008))


@pytest.mark.skipif(not LEG_TRACKER.is_dir(), reason=f"needs the leg_tracker bags in {LEG_TRACKER}")
def test_bench_background_scores_both() -> None:
    result = CliRunner().invoke(
        app,
        ["bench", "background", "--folder", str(LEG_TRACKER), "--rooms", "1", "--scans", "100"],
    )
    assert result.exit_code == 0, result.output
    assert "simulated rooms of a standing scanner (leg_tracker, 100 scans each" in result.output
    assert "inside the labelled area:" in result.output
    assert all(f"| {bag} |" in result.output for bag in POSITIVE_BAGS)


def test_bench_background_refuses_a_missing_folder(tmp_path: Path) -> None:
    result = CliRunner().invoke(app, ["bench", "background", "--folder", str(tmp_path / "nope")])
    assert isinstance(result.exception, DataFileError)
    assert "no such folder" in str(result.exception)
