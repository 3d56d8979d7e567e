"""Labels from a standing scanner's background, on simulated recordings with a known answer."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from legdet.config import BackgroundConfig, Config
from legdet.errors import DataFileError
from legdet.features.table import FeatureTable
from legdet.learn.background import (
    agreement,
    background_labels,
    fit_background,
    label_by_background,
)
from legdet.pipeline import extract_features
from legdet.sensors.laser import Scan, sensor
from legdet.sim.labels import labelled_features
from legdet.sim.people import sample_walking
from legdet.sim.recording import Recording
from legdet.sim.simulate import RobotPath, Scenario, simulate
from legdet.sim.world import ObjectClass, World

N_SCANS = 200


def _scenario(robot: RobotPath, n_scans: int = N_SCANS) -> Scenario:
    """A room with furniture; two people walk loops in front of the scanner."""
    room = World.polygon([[-4.0, -3.0], [4.0, -3.0], [4.0, 3.0], [-4.0, 3.0]], 1, ObjectClass.WALL)
    furniture = [
        World.circle(3.0, 2.0, 0.2, 2, ObjectClass.BOX),
        World.circle(-1.0, -2.4, 0.05, 3, ObjectClass.BOX),  # a leg-sized pole
        World.polygon([[2.5, -2.5], [3.5, -2.5], [3.5, -1.5], [2.5, -1.5]], 4),
    ]
    loops = [
        np.array([[-1.5, -1.5], [2.0, -1.5], [2.0, 1.5], [-1.5, 1.5]]),
        np.array([[0.0, 0.5], [1.0, -0.8], [2.5, 0.5]]),
    ]
    crowd = sample_walking(np.random.default_rng(3), loops, [1.1, 0.8], first_id=0)
    return Scenario(
        name="static",
        seed=3,
        world=World.merge([room, *furniture]),
        crowd=crowd,
        robot=robot,
        sensor_name="sick_lms200",
        n_scans=n_scans,
        scan_period=0.1,
    )


@pytest.fixture(scope="module")
def standing() -> Recording:
    robot = RobotPath(np.array([[-3.5, 0.0]]), yaw=0.0)
    return simulate(_scenario(robot), Config().sim)


@pytest.fixture(scope="module")
def labelled(standing: Recording) -> tuple[FeatureTable, FeatureTable]:
    """The background labels and the simulator's true labels of the same segments."""
    config = Config()
    found = background_labels(standing.scans(), config, source="sim", recording="static")
    return found, labelled_features(standing, config)


def test_legs_found_are_true_legs(labelled: tuple[FeatureTable, FeatureTable]) -> None:
    found, truth = labelled
    legs = found.label == 1
    assert legs.sum() >= 50
    assert (truth.label[legs] == 1).all()
    assert legs.sum() >= 0.2 * (truth.label == 1).sum()  # a fair share of the legs


def test_background_segments_are_negatives(labelled: tuple[FeatureTable, FeatureTable]) -> None:
    found, truth = labelled
    negatives = found.label == 0
    assert negatives.sum() >= 0.3 * (truth.label == 0).sum()  # walkers hide part of the room
    assert (truth.label[negatives] == 0).all()
    assert (found.label[truth.label == 1] != 0).all()  # no walker's leg is a negative


def test_the_table_is_the_pipelines(labelled: tuple[FeatureTable, FeatureTable]) -> None:
    found, truth = labelled
    np.testing.assert_array_equal(found.values, truth.values)
    assert found.columns == truth.columns
    assert "background" in found.metadata["labels"]
    assert found.metadata["config"] == truth.metadata["config"]


def test_agreement_counts(labelled: tuple[FeatureTable, FeatureTable]) -> None:
    found, truth = labelled
    hand = truth.with_labels(np.where(truth.label == 1, 1, -1).astype(np.int8))
    score = agreement(found, hand)
    assert score.precision == 1.0
    assert score.negatives_hand_legs == 0
    assert score.legs == score.legs_correct == int((found.label == 1).sum())
    assert score.hand_legs == int((truth.label == 1).sum())
    assert 0.0 < score.recall < 1.0
    assert score.unknown == int((found.label == -1).sum())


def test_agreement_needs_the_same_segments(labelled: tuple[FeatureTable, FeatureTable]) -> None:
    found, truth = labelled
    with pytest.raises(DataFileError, match="different segments"):
        agreement(found, truth.select(np.arange(truth.n_rows) > 0))


def test_a_moving_scanner_is_refused() -> None:
    robot = RobotPath(np.array([[-3.0, -2.0], [2.0, 1.5]]), speed=0.6, loop=False)
    scans = simulate(_scenario(robot, 60), Config().sim).scans()
    with pytest.raises(DataFileError, match=r"run\.bag:/scan: the scanner moves: only \d+%"):
        fit_background(scans, BackgroundConfig(), "run.bag:/scan")


def test_static_scans_are_all_background() -> None:
    spec = sensor("sick_lms200")
    ranges = np.full(spec.n_beams, 4.0, np.float32)
    ranges[150:160] = 1.5  # a pole
    ranges[300:] = np.inf  # free space
    scans = [spec.make_scan(ranges, stamp=0.1 * k) for k in range(20)]
    config = Config()
    model = fit_background(scans, config.background, "static")
    assert np.isinf(model.range_m[300:]).all()
    np.testing.assert_allclose(model.range_m[150:160], 1.5)
    table = background_labels(scans, config, source="file", recording="static")
    assert table.n_rows > 0
    assert (table.label == 0).all()


def _scans_of(beams: list[int]) -> list[Scan]:
    return [sensor("sick_lms200").make_scan(np.full(n, 3.0, np.float32)) for n in beams]


def test_no_scans_or_changing_beams_are_errors() -> None:
    with pytest.raises(DataFileError, match=r"x\.bag:/scan: no scans"):
        fit_background([], BackgroundConfig(), "x.bag:/scan")
    scans = _scans_of([361, 361])
    other = replace(scans[1], ranges=np.full(100, 3.0, np.float32))
    with pytest.raises(DataFileError, match="scans of 100, 361 beams"):
        fit_background([scans[0], other], BackgroundConfig(), "x.bag:/scan")


def test_segments_and_table_must_agree() -> None:
    scans = _scans_of([361, 361])
    config = Config()
    model = fit_background(scans, config.background, "x")
    segments, table = extract_features(scans, config, source="file", recording="x")
    with pytest.raises(DataFileError, match="segments but"):
        label_by_background(
            segments, table.select(np.zeros(table.n_rows, bool)), model, config.background
        )
