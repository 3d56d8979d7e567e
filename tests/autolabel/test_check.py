"""``legdet calibrate check``'s score tells a right calibration from a 5 cm or 2 degree error."""

from __future__ import annotations

import math
from collections.abc import Iterator

import cv2
import numpy as np
import pytest

from legdet.autolabel.check import check_calibration, check_rule_config
from legdet.autolabel.keypoints import Frame
from legdet.autolabel.synthetic import SyntheticPose
from legdet.config import Config, SimConfig
from legdet.sensors.camera import Calibration, Extrinsics
from legdet.sensors.laser import Scan
from legdet.sim.camera import image_stamp, perturb_calibration, sim_calibration, truth_keypoints
from legdet.sim.recording import Recording
from legdet.sim.scenarios import make_scenario
from legdet.sim.simulate import simulate

TRUE = sim_calibration()
CONFIG = Config()


@pytest.fixture(scope="module")
def recording() -> Recording:
    return simulate(make_scenario("group", 0, 20), SimConfig())


def pairs(recording: Recording) -> Iterator[tuple[Scan, Frame]]:
    blank = np.zeros((TRUE.camera.height, TRUE.camera.width, 3), np.uint8)
    for k, scan in enumerate(recording.scans()):
        yield scan, Frame(blank, image_stamp(recording, k), truth=truth_keypoints(recording, k))


def moved(offset_m: tuple[float, float, float]) -> Calibration:
    e = TRUE.extrinsics
    position = e.camera_position + np.array(offset_m)
    return Calibration(TRUE.camera, Extrinsics.from_mount(position, e.rotation), 0.3)


def turned(axis: tuple[float, float, float], deg: float) -> Calibration:
    turn, _ = cv2.Rodrigues(np.array(axis) * math.radians(deg))
    e = TRUE.extrinsics
    return Calibration(
        TRUE.camera, Extrinsics.from_mount(e.camera_position, turn @ e.rotation), 0.3
    )


def score(recording: Recording, calibration: Calibration) -> float:
    # the keypoints are seen with the true camera, whatever the calibration checked
    detector = SyntheticPose(TRUE, CONFIG.autolabel, seed=1)
    result = check_calibration(pairs(recording), detector, calibration, CONFIG)
    assert result.frames == 20
    assert result.matched > 100
    return result.score_m


def test_the_right_calibration_scores_within_the_limit(recording: Recording) -> None:
    assert score(recording, TRUE) <= CONFIG.autolabel.check_max_bias_m


@pytest.mark.parametrize(
    "wrong",
    [
        pytest.param(moved((0.0, 0.05, 0.0)), id="5 cm left"),
        pytest.param(moved((0.0, -0.05, 0.0)), id="5 cm right (the sign error)"),
        pytest.param(moved((0.0, 0.0, 0.05)), id="5 cm up"),
        pytest.param(turned((0.0, 0.0, 1.0), 2.0), id="2 deg about z"),
        pytest.param(turned((0.0, 1.0, 0.0), 2.0), id="2 deg about y"),
        pytest.param(turned((1.0, 0.0, 0.0), 2.0), id="2 deg about x"),
        *(
            pytest.param(perturb_calibration(TRUE, 2.0, 0.0, s), id=f"2 deg, seed {s}")
            for s in range(3)
        ),
    ],
)
def test_a_5_cm_or_2_degree_error_scores_beyond_the_limit(
    recording: Recording, wrong: Calibration
) -> None:
    assert score(recording, wrong) > 2 * CONFIG.autolabel.check_max_bias_m


def test_the_check_opens_the_rules_thresholds() -> None:
    rule = check_rule_config(CONFIG.autolabel)
    assert (rule.depth_check, rule.shape_check, rule.ignore_zones) == (False, False, False)
    assert rule.max_leg_distance_m > CONFIG.autolabel.max_leg_distance_m
