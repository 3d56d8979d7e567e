"""The simulator's camera: mount, projection, truth in the laser frame, rendering."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from legdet.config import SimConfig
from legdet.errors import ConfigError
from legdet.sim.camera import (
    CAMERA_FOV_DEG,
    CAMERA_PITCH_DEG,
    CAMERA_POSITION_M,
    IMAGE_DELAY_S,
    perturb_calibration,
    render_image,
    sim_calibration,
    truth_keypoints,
)
from legdet.sim.people import (
    ANKLE_HEIGHT_M,
    KNEE_HEIGHT_RATIO,
    LASER_HEIGHT_M,
    concat,
    sample_standing,
    sample_walking,
)
from legdet.sim.recording import Recording
from legdet.sim.scenarios import make_scenario
from legdet.sim.simulate import RobotPath, Scenario, simulate
from legdet.sim.world import ObjectClass, World

EXACT = SimConfig(noise_scale=0.0, mixed_pixel_prob=0.0, dropout_prob=0.0, grazing_limit_deg=90.0)


def _standing_scene(robot: RobotPath, at: tuple[float, float], n_scans: int = 2) -> Recording:
    """One person standing at a world position, facing +x, seen from a robot pose."""
    person = sample_standing(np.random.default_rng(1), 1, (0.0, 0.0, 0.0, 0.0), first_id=0)
    person = replace(
        person,
        position=np.array([at]),
        path=np.array([[at, at]]),
        yaw=np.array([0.0]),
        clothing=np.array([0], np.int8),
        stance_width_m=np.array([0.3]),
    )
    scenario = Scenario(
        name="standing",
        seed=0,
        world=World.polyline([[at[0] + 3.0, -10.0], [at[0] + 3.0, 10.0]], 1, ObjectClass.WALL),
        crowd=concat([person]),
        robot=robot,
        sensor_name="sick_lms200",
        n_scans=n_scans,
        scan_period=0.1,
    )
    return simulate(scenario, EXACT)


def test_a_point_on_the_optical_axis_lands_in_the_image_centre() -> None:
    calibration = sim_calibration()
    pitch = math.radians(CAMERA_PITCH_DEG)
    axis = np.array([math.cos(pitch), 0.0, -math.sin(pitch)])
    point = np.asarray(CAMERA_POSITION_M) + 4.0 * axis
    uv, valid = calibration.project(point[None])
    assert valid.all()
    np.testing.assert_allclose(uv[0], [320.0, 240.0], atol=1e-6)
    assert calibration.camera.width == 640
    assert calibration.camera.height == 480
    focal = 320.0 / math.tan(math.radians(CAMERA_FOV_DEG) / 2.0)
    np.testing.assert_allclose(calibration.camera.matrix[0, 0], focal)


def test_a_point_straight_ahead_on_the_scan_plane_is_above_the_centre() -> None:
    calibration = sim_calibration()
    x = 5.0
    depression = math.atan2(CAMERA_POSITION_M[2], x - CAMERA_POSITION_M[0])
    above_axis = math.radians(CAMERA_PITCH_DEG) - depression
    focal = calibration.camera.matrix[0, 0]
    uv, valid = calibration.project_scan_points([x], [0.0])
    assert valid.all()
    np.testing.assert_allclose(uv[0], [320.0, 240.0 - focal * math.tan(above_axis)], atol=1e-6)
    # A point to the left (+y) appears left of the centre.
    uv_left, _ = calibration.project_scan_points([x], [1.0])
    assert uv_left[0, 0] < 320.0


@pytest.mark.parametrize("distance", [1.0, 2.0, 4.0, 8.0])
@pytest.mark.parametrize("body_height", [1.55, 1.95])
def test_knees_and_ankles_of_people_1_to_8_m_away_are_in_view(
    distance: float, body_height: float
) -> None:
    calibration = sim_calibration()
    knee_z = KNEE_HEIGHT_RATIO * body_height - LASER_HEIGHT_M
    ankle_z = ANKLE_HEIGHT_M - LASER_HEIGHT_M
    # Straight ahead and 20 deg to the side (the camera sees 35 deg either way).
    for bearing in (0.0, math.radians(20.0), -math.radians(20.0)):
        x, y = distance * math.cos(bearing), distance * math.sin(bearing)
        points = [[x, y, knee_z], [x, y, ankle_z]]
        _, valid = calibration.project(points)
        assert valid.all(), (distance, body_height, bearing)


def test_points_beside_or_behind_the_camera_are_not_in_view() -> None:
    calibration = sim_calibration()
    _, valid = calibration.project_scan_points([-2.0, 2.0, 0.3], [0.0, 4.0, 0.0])
    assert not valid.any()  # behind, 63 deg to the side, below the image (feet at 0.35 m)


def test_truth_is_in_the_laser_frame_of_a_moved_robot() -> None:
    # The laser stands at (2, 1) facing +y; the person stands at (2, 4): 3 m straight ahead.
    recording = _standing_scene(RobotPath(np.array([[2.0, 1.0]]), yaw=math.pi / 2), (2.0, 4.0))
    truth = truth_keypoints(recording, 0)
    assert truth.shape == (1, 4, 3)
    np.testing.assert_allclose(truth[0, :, 0], 3.0, atol=0.3)
    np.testing.assert_allclose(truth[0, :, 1], 0.0, atol=0.3)
    np.testing.assert_allclose(truth[0, 2:, 2], ANKLE_HEIGHT_M - LASER_HEIGHT_M)
    assert np.all(truth[0, :2, 2] > 0.1)  # knees above the scan plane
    # The same as transforming the world keypoints by hand (standing still: no interpolation).
    world = recording.keypoints[0, 1:5]
    dx, dy = world[:, 0] - 2.0, world[:, 1] - 1.0
    np.testing.assert_allclose(truth[0, :, 0], dy, atol=1e-9)  # laser x = world y here
    np.testing.assert_allclose(truth[0, :, 1], -dx, atol=1e-9)
    # Feet apart along the person's y axis: along the laser's x axis, lateral offset 0.
    assert abs(truth[0, 2, 1] - truth[0, 3, 1]) < 0.05


def test_truth_is_interpolated_to_the_image_time() -> None:
    path = np.array([[[1.0, -2.0], [1.0, 2.0]]])
    crowd = sample_walking(np.random.default_rng(0), path, 1.2, first_id=0)
    robot = RobotPath(np.array([[0.0, 0.0], [3.0, 0.0]]), speed=0.5, loop=False)
    scenario = Scenario("walk", 0, World.empty(), crowd, robot, "sick_lms200", 4, 0.1)
    recording = simulate(scenario, EXACT)
    at_scan = truth_keypoints(recording, 1, delay_s=0.0)
    at_next = truth_keypoints(recording, 2, delay_s=0.0)
    np.testing.assert_allclose(truth_keypoints(recording, 1, delay_s=0.1), at_next, atol=1e-9)
    halfway = truth_keypoints(recording, 1, delay_s=0.05)
    np.testing.assert_allclose(halfway, 0.5 * (at_scan + at_next), atol=1e-9)
    assert not np.allclose(truth_keypoints(recording, 1), at_scan)  # the default delay moves
    # The last scan extrapolates from the one before.
    last = truth_keypoints(recording, 3, delay_s=IMAGE_DELAY_S)
    assert np.all(np.isfinite(last))
    with pytest.raises(ConfigError, match="no scan 4"):
        truth_keypoints(recording, 4)


def test_render_is_an_image_of_the_scene() -> None:
    calibration = sim_calibration()
    recording = _standing_scene(RobotPath(np.zeros((1, 2))), (3.0, 0.0))
    image = render_image(recording, 0, calibration)
    assert image.shape == (480, 640, 3)
    assert image.dtype == np.uint8
    empty = render_image(
        _standing_scene(RobotPath(np.zeros((1, 2))), (3.0, 40.0)), 0, calibration
    )  # the person far off to the side: only floor, wall and ceiling
    # At the middle of the left shin the person is drawn; the top corner is ceiling in both.
    truth = truth_keypoints(recording, 0)[0]
    uv, valid = calibration.project(0.5 * (truth[0] + truth[2])[None])
    assert valid.all()
    u, v = np.round(uv[0]).astype(int)
    assert not np.array_equal(image[v, u], empty[v, u])
    np.testing.assert_array_equal(image[2, 2], empty[2, 2])
    assert len(np.unique(image.reshape(-1, 3), axis=0)) > 5  # floor, grid, wall, person, ...


def test_render_draws_every_scenario() -> None:
    calibration = sim_calibration()
    for name in ("group", "objects", "random"):
        recording = simulate(make_scenario(name, 0, 2), SimConfig())
        image = render_image(recording, 1, calibration)
        assert image.shape == (480, 640, 3)
        assert image.std() > 10.0, name  # not a blank picture


def test_perturbed_calibration_is_off_by_the_given_amounts() -> None:
    true = sim_calibration()
    same = perturb_calibration(true, 0.0, 0.0)
    np.testing.assert_allclose(same.extrinsics.rotation, true.extrinsics.rotation, atol=1e-12)
    np.testing.assert_allclose(same.extrinsics.translation, true.extrinsics.translation)
    off = perturb_calibration(true, 2.0, 0.05, seed=3)
    relative = off.extrinsics.rotation @ true.extrinsics.rotation.T
    angle = math.degrees(math.acos(np.clip((np.trace(relative) - 1.0) / 2.0, -1.0, 1.0)))
    assert angle == pytest.approx(2.0)
    moved = off.extrinsics.camera_position - true.extrinsics.camera_position
    assert np.linalg.norm(moved) == pytest.approx(0.05)
    assert off.camera is true.camera
    with pytest.raises(ConfigError, match="rotation error must be finite and >= 0"):
        perturb_calibration(true, -1.0, 0.0)
