"""The real-data scoreboard: grouped folds, natural-distribution figures, false alarms per laser."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from numpy.typing import NDArray
from typer.testing import CliRunner

from legdet.cli.main import app
from legdet.config import Config, TrackConfig
from legdet.errors import DataFileError
from legdet.experiments.bench.real import (
    TARGETS,
    Predict,
    cross_validate,
    cross_validate_steps,
    folds,
    people_per_scan,
    real_groups,
    scoreboard_markdown,
)
from legdet.features.table import FeatureTable

LEG_TRACKER = Path(__file__).resolve().parents[4] / "shared" / "data" / "leg_tracker"
POSITIVES = [f"positive_{k}.bag:/training_scan" for k in range(1, 7)]  # as real_like_table
LASERS = [f"negative_2.bag:/{side}_scan" for side in ("left", "rear", "right")]


def test_groups_keep_whole_positive_recordings_and_every_negative(
    real_like_table: FeatureTable,
) -> None:
    positives, negatives = real_groups(real_like_table)
    assert list(positives) == sorted(POSITIVES)
    assert list(negatives) == sorted(LASERS)
    assert all((t.label != 0).all() for t in positives.values())  # legs, and unknown rows:
    assert (positives[POSITIVES[0]].label == -1).sum() == 15  # the scan history's context
    assert all((t.label == 1).sum() == 40 for t in positives.values())
    assert sum(t.n_rows for t in negatives.values()) == 3 * 300


def test_folds_pair_each_positive_recording_with_a_block_of_one_laser() -> None:
    got = folds(POSITIVES, LASERS)
    assert [f.positive for f in got] == POSITIVES
    assert [f.negative for f in got] == LASERS * 2
    assert [f.block for f in got] == [0, 0, 0, 1, 1, 1]
    assert {f.n_blocks for f in got} == {2}


def test_no_recording_is_trained_on_and_tested_on_and_every_row_is_tested_once(
    real_like_table: FeatureTable,
) -> None:
    seen: list[FeatureTable] = []

    def recipe(train: FeatureTable) -> tuple[object, float]:
        seen.append(train)

        def predict(part: FeatureTable) -> NDArray[np.float64]:
            return 1.0 / (1.0 + np.exp(-8.0 * (part.values[:, 0] - 0.5)))

        return predict, 0.5

    board = cross_validate("logistic", recipe, real_like_table, Config())  # type: ignore[arg-type]
    assert len(seen) == 6
    for fold, train in zip(folds(POSITIVES, LASERS), seen, strict=True):
        recordings = set(train.recording.tolist())
        assert fold.positive not in recordings
        assert fold.negative not in recordings  # the tested laser is never trained on
    assert board.legs.legs == 6 * 40
    assert board.legs.not_legs == 3 * 300  # natural distribution: every negative, once
    assert sum(n.scans for n in board.negatives) == 3 * 30
    assert 0.8 < board.legs.f1 <= 1.0
    assert board.legs.pr_auc > 0.9


def test_coarser_tables_are_tested_on_the_same_folds_at_their_own_threshold(
    real_like_table: FeatureTable,
) -> None:
    table = real_like_table.select(real_like_table.label >= 0)
    coarse = table.select(np.arange(table.n_rows) % 2 == 0)  # stands in for a decimated table
    trained: list[set[int]] = []

    def recipe(train: dict[int, FeatureTable]) -> tuple[Predict, dict[int, float]]:
        trained.append(set(train))
        # the coarser training side holds the same recordings as the recorded one
        assert set(train[2].recording.tolist()) == set(train[1].recording.tolist())

        def predict(part: FeatureTable) -> NDArray[np.float64]:
            return 1.0 / (1.0 + np.exp(-8.0 * (part.values[:, 0] - 0.5)))

        return predict, {1: 0.5, 2: 0.0}  # factor 2: everything a leg

    boards = cross_validate_steps("logistic", recipe, {1: table, 2: coarse}, Config())
    assert trained == [{1, 2}] * 6
    own, at_native = boards[2]
    assert own.name == "logistic, every 2nd beam"
    assert own.legs.legs + own.legs.not_legs == coarse.n_rows  # every row tested once
    assert own.legs.recall == 1.0
    assert own.thresholds == [0.0]
    assert at_native.thresholds == [0.5]
    assert at_native.legs.recall < 1.0

    def one(train: FeatureTable) -> tuple[Predict, float]:
        return recipe({1: train, 2: train})[0], 0.5

    assert boards[1][0].legs == cross_validate("logistic", one, table, Config()).legs


def test_a_model_that_calls_everything_a_leg_makes_every_segment_a_false_leg(
    real_like_table: FeatureTable,
) -> None:
    def recipe(train: FeatureTable) -> tuple[object, float]:
        return (lambda part: np.ones(part.n_rows)), 0.5

    board = cross_validate("all legs", recipe, real_like_table, Config())  # type: ignore[arg-type]
    assert board.legs.recall == 1.0
    assert board.legs.precision == pytest.approx(240 / (240 + 900))
    assert all(n.false_legs_per_scan == 10.0 for n in board.negatives)
    assert all(0.0 < n.false_people_per_scan <= 10.0 for n in board.negatives)
    targets = board.targets()
    assert set(targets) == set(TARGETS)
    assert not targets["false_legs_per_scan"][1]
    text = scoreboard_markdown([board])
    assert "all legs" in text
    assert "NOT met" in text


def test_a_pole_pair_in_every_negative_scan_is_one_false_track_per_tested_part(
    real_like_table: FeatureTable,
) -> None:
    # On every laser, segments 0 and 1 of each scan are a leg-like pair standing still at
    # (2, +-0.1); every other segment is plainly not a leg. Each laser's 30 scans (0.1 s apart)
    # are tested in two parts of 15 scans, each tracked on its own: one track per part, reported
    # from the scan that confirms it.
    table = real_like_table
    is_pair = (table.label == 0) & (table.segment_index <= 1)
    values = np.where(
        is_pair[:, None], 1.0, np.where((table.label == 0)[:, None], -1.0, table.values)
    )
    x = np.where(is_pair, 2.0, table.x)
    y = np.where(is_pair, np.where(table.segment_index == 0, 0.1, -0.1), table.y)
    poles = replace(table, values=values, x=x, y=y)

    def recipe(train: FeatureTable) -> tuple[object, float]:
        return (lambda part: 1.0 / (1.0 + np.exp(-8.0 * (part.values[:, 0] - 0.5)))), 0.5

    board = cross_validate("poles", recipe, poles, Config())  # type: ignore[arg-type]
    confirm = TrackConfig().confirm_hits
    for n in board.negatives:
        assert n.false_people_per_scan >= 1.0  # (the scan history makes a few more)
        assert n.false_tracks_per_scan == pytest.approx((15 - confirm + 1) / 15)
        assert n.false_tracks_per_minute == pytest.approx(60.0 * 2 / (2 * 1.5))
    assert "false tracks / min" in scoreboard_markdown([board])

    quiet = replace(poles, values=np.where(is_pair[:, None], -1.0, values))
    board = cross_validate("nothing", recipe, quiet, Config())  # type: ignore[arg-type]
    assert all(n.false_tracks_per_scan == 0.0 for n in board.negatives)
    assert all(n.false_tracks_per_minute == 0.0 for n in board.negatives)


def test_people_per_scan_counts_pairs_of_called_legs(real_like_table: FeatureTable) -> None:
    _, negatives = real_groups(real_like_table)
    rows = negatives[LASERS[0]]
    p = np.zeros(rows.n_rows)
    assert people_per_scan([(rows, p)], 0.5, Config().detect) == 0.0
    assert people_per_scan([(rows, np.ones(rows.n_rows))], 0.5, Config().detect) > 0.0


@pytest.mark.skipif(not LEG_TRACKER.is_dir(), reason=f"needs the leg_tracker bags in {LEG_TRACKER}")
def test_bench_real_scores_the_shipped_model_on_the_real_bags(tmp_path: Path) -> None:
    out = tmp_path / "real.json"
    result = CliRunner().invoke(
        app, ["bench", "real", "--folder", str(LEG_TRACKER), "--out", str(out)]
    )
    assert result.exit_code == 0, result.output
    assert "default.legdet.onnx (model file; trained on these, not held out)" in result.output
    (board,) = json.loads(out.read_text())
    assert {n["name"] for n in board["negatives"]} == {
        f"negative_2.bag:/{side}_scan" for side in ("left", "rear", "right")
    }
    assert board["legs"]["legs"] > 1500
    assert board["legs"]["not_legs"] > 30000
    assert 0.0 <= board["legs"]["f1"] <= 1.0


def test_bench_real_refuses_a_missing_folder(tmp_path: Path) -> None:
    result = CliRunner().invoke(app, ["bench", "real", "--folder", str(tmp_path / "nope")])
    assert isinstance(result.exception, DataFileError)
    assert "no such folder" in str(result.exception)


def test_people_on_a_standing_scanner_are_scored_by_its_background(tmp_path: Path) -> None:
    from legdet.config import SimConfig
    from legdet.experiments.bench.real import score_standing, standing_markdown
    from legdet.io.bags import write_scans
    from legdet.model.default import simulator_model_path
    from legdet.model.file import load_model
    from legdet.sim.scenarios import make_scenario
    from legdet.sim.simulate import simulate

    recording = simulate(make_scenario("random", 2002, 200), SimConfig())  # a standing robot
    bag = tmp_path / "standing.bag"
    write_scans(bag, recording.scans(), topic="/scan")
    config = Config().with_overrides("detect", single_leg_min_probability=0.0)
    scores = score_standing(load_model(simulator_model_path()), bag, config)
    assert scores.scans == 200
    assert 0 < scores.scans_found <= scores.scans_with_walkers <= scores.scans
    assert scores.on_walkers + scores.on_background <= scores.people
    assert scores.on_walkers > 0
    assert scores.on_background > 0  # the simulator model takes this room's clutter for people
    assert "standing.bag:/scan" in standing_markdown([("simulator", scores)])


def test_standing_counts_put_people_on_walkers_or_on_the_background() -> None:
    from legdet.experiments.bench.real import standing_counts

    # scan 0: two walking legs (1) and a wall (0); scan 1: two background posts and an unknown
    x = np.array([2.0, 2.2, 4.0, 1.0, 1.2, 6.0])
    y = np.array([0.0, 0.1, 1.0, -1.0, -1.1, 2.0])
    table = FeatureTable(
        feature_set="test",
        columns=("a",),
        values=np.full((6, 1), 0.1),
        source=np.full(6, "bag"),
        recording=np.full(6, "standing.bag:/scan"),
        scan_index=np.array([0, 0, 0, 1, 1, 1], np.int64),
        segment_index=np.array([0, 1, 2, 0, 1, 2], np.int64),
        stamp=np.array([0.0, 0.0, 0.0, 0.1, 0.1, 0.1]),
        x=x,
        y=y,
        range=np.hypot(x, y),
        label=np.array([1, 1, 0, 0, 0, -1], np.int8),
    )
    p = np.array([0.9, 0.8, 0.1, 0.7, 0.9, 0.2])
    scores = standing_counts(table, p, 0.5, Config().detect)
    assert (scores.scans, scores.scans_with_walkers, scores.scans_found) == (2, 1, 1)
    assert (scores.people, scores.on_walkers, scores.on_background) == (2, 1, 1)
    both = scores + standing_counts(table, p, 0.95, Config().detect)
    assert (both.scans, both.people, both.on_background) == (4, 2, 1)
    assert both.held_out
