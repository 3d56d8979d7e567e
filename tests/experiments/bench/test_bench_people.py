"""``legdet bench people``: held-out scenes scored as ``legdet track`` + ``evaluate-people`` do."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from legdet.cli.main import app
from legdet.config import Config
from legdet.detect.detector import LegDetector
from legdet.errors import DataFileError
from legdet.evaluate.truth import read_truth_bag
from legdet.experiments.bench.people import (
    HELD_OUT_SEEDS,
    bench_people,
    people_markdown,
    recording_truth,
    robot_drives,
    score_recordings,
)
from legdet.experiments.default_model import training_scenes
from legdet.sim.export import write_recording_bag
from legdet.sim.recording import Recording
from legdet.sim.scenarios import make_scenario
from legdet.sim.simulate import simulate

runner = CliRunner()


@pytest.fixture(scope="module")
def crowd() -> Recording:
    return simulate(make_scenario("group", 2001, 12), Config().sim)


def test_the_held_out_seeds_are_not_trained_on() -> None:
    trained = {(name, seed) for name, seed, _ in training_scenes()}
    assert not trained & {(name, s) for name in ("group", "random") for s in HELD_OUT_SEEDS}


def test_truth_is_what_evaluate_people_reads_from_the_bag(crowd: Recording, tmp_path: Path) -> None:
    write_recording_bag(crowd, tmp_path / "bag")
    from_bag = read_truth_bag(tmp_path / "bag")
    truth = recording_truth(crowd)
    assert truth.n > 0
    assert truth.counts.tolist() == from_bag.counts.tolist()
    np.testing.assert_allclose(truth.xy, from_bag.xy, atol=1e-6)
    everyone = recording_truth(crowd, min_points=0)
    assert everyone.n == crowd.person_id.size > truth.n  # the LMS200 sees 180 degrees


def test_scores_equal_the_track_and_evaluate_people_commands(
    crowd: Recording, tmp_path: Path
) -> None:
    config = Config()
    (score,) = score_recordings([crowd], LegDetector(config=config), config)
    assert score.scenario == "group"
    assert score.robot == "drives"
    assert score.n_scans == crowd.n_scans
    write_recording_bag(crowd, tmp_path / "bag")
    tracks = tmp_path / "t.jsonl"
    result = runner.invoke(
        app, ["track", str(tmp_path / "bag"), "--odom-topic", "/robot_pose", "--out", str(tracks)]
    )
    assert result.exit_code == 0, result.output
    for kind, curves in (("person", score.people), ("track", score.tracks)):
        result = runner.invoke(
            app, ["evaluate-people", str(tracks), str(tmp_path / "bag"), "--kind", kind, "--json"]
        )
        assert result.exit_code == 0, result.output
        data = json.loads(result.output)
        for ours, theirs in zip(curves, data["detection"], strict=True):
            assert ours.radius_m == theirs["radius_m"]
            assert ours.n_truth == theirs["n_truth"]
            assert ours.ap == pytest.approx(theirs["ap"], abs=0.01)
    assert score.mot.mota == pytest.approx(data["tracking"]["mota"], abs=0.01)
    assert score.mot.n_id_switches == data["tracking"]["id_switches"]


def test_seeds_pool_and_a_scene_with_nobody_counts_its_tracks(crowd: Recording) -> None:
    config = Config()
    detector = LegDetector(config=config)
    empty = simulate(make_scenario("objects", 5, 6), config.sim)
    (pooled,) = score_recordings([crowd, empty], detector, config)
    (alone,) = score_recordings([crowd], detector, config)
    assert pooled.n_scans == crowd.n_scans + empty.n_scans
    assert pooled.mot.n_truth == alone.mot.n_truth
    assert pooled.mot.n_false_positives >= alone.mot.n_false_positives
    assert pooled.mot.n_false_tracks >= alone.mot.n_false_tracks
    assert pooled.mot.duration_s == pytest.approx(
        alone.mot.duration_s + empty.n_scans * float(np.median(np.diff(empty.stamp)))
    )
    with pytest.raises(DataFileError, match="nobody"):
        score_recordings([empty], detector, config)


def test_rows_by_robot_motion_add_up_to_the_pooled_row(crowd: Recording) -> None:
    config = Config()
    standing = simulate(make_scenario("random", 2001, 10), config.sim)
    assert robot_drives(crowd)
    assert not robot_drives(standing)
    pooled, drives, stands = score_recordings(
        [crowd, standing], LegDetector(config=config), config, by_robot=True
    )
    assert (pooled.robot, drives.robot, stands.robot) == ("both", "drives", "stands")
    assert drives.seeds == (2001,)
    assert drives.n_scans == crowd.n_scans
    for field in ("n_truth", "n_false_positives", "n_misses", "n_false_tracks"):
        parts = getattr(drives.mot, field) + getattr(stands.mot, field)
        assert getattr(pooled.mot, field) == parts
    (only,) = score_recordings([crowd], LegDetector(config=config), config, by_robot=True)
    assert only.robot == "drives"


def test_bench_people_and_its_command() -> None:
    result = bench_people(scenarios=("random",), seeds=(2000, 2001), n_scans=8)
    assert result.model == "simulator.legdet.onnx"
    (row,) = result.rows  # the robot stands in both seeds: no rows by robot motion
    assert row.robot == "stands"
    assert row.seeds == (2000, 2001)
    assert row.n_scans == 16
    assert all(0.0 <= c.ap <= 1.0 for c in (*row.people, *row.tracks))
    table = people_markdown(result.rows)
    assert "| random (2000, 2001; 16) | stands | people |" in table
    assert table.count("\n") == 3
    out = runner.invoke(
        app, ["bench", "people", "--scenario", "group", "--seed", "3", "--scans", "6", "--json"]
    )
    assert out.exit_code == 0, out.output
    parsed = json.loads(out.output)
    assert parsed["rows"][0]["scenario"] == "group"
    assert parsed["rows"][0]["seeds"] == [3]
    assert {"mota", "id_switches", "false_tracks_per_minute"} <= set(parsed["rows"][0]["tracking"])
    assert parsed["rows"][0]["robot"] == "drives"
