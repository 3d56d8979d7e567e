"""The camera model: projection, validity, distortion, look rotations and bad input."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from legdet.errors import ConfigError
from legdet.sensors.camera import (
    Calibration,
    Camera,
    Extrinsics,
    look_angles,
    look_rotation,
)

K = np.array([[500.0, 0.0, 320.0], [0.0, 480.0, 240.0], [0.0, 0.0, 1.0]])


def _calibration(
    distortion: tuple[float, ...] = (0.0,) * 5,
    position: tuple[float, float, float] = (0.0, 0.0, 0.0),
    yaw: float = 0.0,
    pitch: float = 0.0,
    roll: float = 0.0,
) -> Calibration:
    camera = Camera(640, 480, K, np.array(distortion))
    return Calibration(camera, Extrinsics.from_mount(position, look_rotation(yaw, pitch, roll)))


def test_projection_matches_a_hand_computation() -> None:
    # camera 0.5 m above the laser, looking along x: laser (x, y, z) -> optical (-y, 0.5 - z, x)
    calibration = _calibration(position=(0.0, 0.0, 0.5))
    uv, valid = calibration.project([[2.0, 0.4, 0.0], [4.0, -1.0, 1.0]])
    # u = 320 + 500 * (-y) / x, v = 240 + 480 * (0.5 - z) / x
    expected = [[320.0 - 500.0 * 0.4 / 2.0, 240.0 + 480.0 * 0.5 / 2.0], [445.0, 180.0]]
    np.testing.assert_allclose(uv, expected, atol=1e-9)
    assert valid.tolist() == [True, True]
    np.testing.assert_allclose(calibration.to_camera([[2.0, 0.4, 0.0]]), [[-0.4, 0.5, 2.0]])
    np.testing.assert_allclose(calibration.extrinsics.camera_position, [0.0, 0.0, 0.5])


def test_scan_points_lie_at_the_laser_height() -> None:
    calibration = _calibration(position=(0.0, 0.0, 0.5))
    uv, valid = calibration.project_scan_points([2.0], [0.4])
    np.testing.assert_allclose(uv, [[220.0, 360.0]])
    assert valid.tolist() == [True]


def test_points_behind_or_beside_the_camera_or_outside_the_image_are_invalid() -> None:
    calibration = _calibration()
    points = [
        [-2.0, 0.0, 0.0],  # behind
        [0.01, 0.0, 0.0],  # nearer than MIN_DEPTH_M
        [1.0, 5.0, 0.0],  # in front, far outside on the left
        [1.0, 0.0, -2.0],  # below the image
        [1.0, 0.0, 0.0],  # on the optical axis
        [np.nan, 0.0, 0.0],
    ]
    uv, valid = calibration.project(points)
    assert valid.tolist() == [False, False, False, False, True, False]
    assert np.isfinite(uv).all()


def test_a_point_on_the_optical_axis_lands_at_the_principal_point() -> None:
    for yaw, pitch in ((0.0, 0.0), (0.7, 0.0), (-0.3, 0.4)):
        calibration = _calibration(
            (-0.2, 0.05, 0.001, 0.001, 0.0), position=(0.1, -0.2, 0.8), yaw=yaw, pitch=pitch
        )
        direction = np.array([np.cos(yaw) * np.cos(pitch), np.sin(yaw) * np.cos(pitch)])
        ahead = np.array([0.1, -0.2, 0.8]) + 3.0 * np.append(direction, -np.sin(pitch))
        uv, valid = calibration.project([ahead])
        np.testing.assert_allclose(uv[0], [320.0, 240.0], atol=1e-9)
        assert valid[0]


def test_yaw_left_moves_points_right_and_pitch_down_moves_them_up() -> None:
    ahead = [[3.0, 0.0, 0.0]]
    straight, _ = _calibration().project(ahead)
    left, _ = _calibration(yaw=0.2).project(ahead)
    down, _ = _calibration(pitch=0.2).project(ahead)
    assert left[0, 0] > straight[0, 0] + 50.0
    assert left[0, 1] == pytest.approx(straight[0, 1])
    assert down[0, 1] < straight[0, 1] - 50.0
    rolled, _ = _calibration(roll=np.pi / 2).project([[3.0, -0.5, 0.0]])
    assert rolled[0, 0] == pytest.approx(320.0)  # a point to the right ends up straight down


def test_distortion_agrees_with_cv2_project_points() -> None:
    distortion = (-0.28, 0.09, 0.001, -0.0005, 0.01)
    calibration = _calibration(distortion, position=(0.05, 0.0, 0.4), yaw=0.1, pitch=0.15)
    rng = np.random.default_rng(0)
    points = np.column_stack(
        [rng.uniform(2.0, 6.0, 50), rng.uniform(-1.5, 1.5, 50), rng.uniform(-0.3, 0.5, 50)]
    )
    uv, valid = calibration.project(points)
    rvec, _ = cv2.Rodrigues(calibration.extrinsics.rotation)
    expected, _ = cv2.projectPoints(
        points.reshape(-1, 1, 3), rvec, calibration.extrinsics.translation, K, np.array(distortion)
    )
    assert valid.sum() > 30
    np.testing.assert_allclose(uv[valid], expected.reshape(-1, 2)[valid], atol=1e-9)


def test_a_folding_lens_model_does_not_bring_points_from_outside_into_the_image() -> None:
    # r_d = r (1 - 0.4 r^2) turns back at r = 0.913 (42 deg): points beyond it would land inside
    calibration = _calibration((-0.4, 0.0, 0.0, 0.0, 0.0))
    assert calibration.camera.max_radius == pytest.approx(np.sqrt(1.0 / 1.2), abs=2e-3)
    angles = np.radians([0.0, 20.0, 38.0, 44.0, 50.0, 56.0, 60.0])
    points = np.column_stack([np.cos(angles), np.sin(angles), np.zeros_like(angles)])
    uv, valid = calibration.project(points)
    assert valid.tolist() == [True, True, True, False, False, False, False]
    assert (np.diff(uv[valid, 0]) < 0).all()  # further left, further left in the image
    # polynomial models that keep increasing are not limited
    assert Camera(640, 480, K, np.array([-0.2, 0.05, 0, 0, 0])).max_radius == np.inf
    assert Camera(640, 480, K, np.zeros(5)).max_radius == np.inf


def test_from_fov() -> None:
    camera = Camera.from_fov(640, 480, 90.0)
    np.testing.assert_allclose(camera.matrix, [[320, 0, 320], [0, 320, 240], [0, 0, 1]])
    assert camera.distortion.tolist() == [0.0] * 5
    calibration = Calibration(camera, Extrinsics.from_mount((0, 0, 0), look_rotation()))
    uv, _ = calibration.project([[1.0, 1.0, 0.0]])  # 45 deg left: the left edge
    assert uv[0, 0] == pytest.approx(0.0, abs=1e-9)
    with pytest.raises(ConfigError, match=r"horizontal_fov_deg must lie in \(0, 180\), got 180"):
        Camera.from_fov(640, 480, 180.0)


@settings(max_examples=50, deadline=None)
@given(st.floats(-3.1, 3.1), st.floats(-1.5, 1.5), st.floats(-3.1, 3.1), st.floats(-1.0, 1.0))
def test_look_angles_inverts_look_rotation(yaw: float, pitch: float, roll: float, x: float) -> None:
    rotation = look_rotation(yaw, pitch, roll)
    np.testing.assert_allclose(rotation @ rotation.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(rotation) == pytest.approx(1.0)
    np.testing.assert_allclose(look_angles(rotation), (yaw, pitch, roll), atol=1e-7)
    extrinsics = Extrinsics.from_mount((x, 0.5, 1.0), rotation)
    np.testing.assert_allclose(extrinsics.camera_position, (x, 0.5, 1.0), atol=1e-12)


@pytest.mark.parametrize(
    ("matrix", "distortion", "match"),
    [
        (np.eye(2), np.zeros(5), r"camera matrix: expected finite numbers of shape \(3, 3\)"),
        (
            [[500, 0, 320], [0, -480, 240], [0, 0, 1]],
            np.zeros(5),
            r"fx, fy > 0, got \[\[500.0, 0.0, 320.0\], \[0.0, -480.0",
        ),
        ([[500, 0, 320], [0, 480, 240], [0, 0, 2]], np.zeros(5), r"\[0, 0, 1\]\] with fx"),
        ([[500, 0, np.nan], [0, 480, 240], [0, 0, 1]], np.zeros(5), "expected finite numbers"),
        (K, np.zeros(6), "must have 4, 5, 8, 12 or 14 coefficients, got 6"),
        (K, [np.inf, 0, 0, 0, 0], "camera distortion: expected finite numbers"),
    ],
)
def test_bad_camera_matrices_raise(matrix: object, distortion: object, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        Camera(640, 480, np.asarray(matrix, np.float64), np.asarray(distortion, np.float64))


def test_bad_sizes_rotations_and_heights_raise() -> None:
    with pytest.raises(
        ConfigError, match="camera width must be a whole number of pixels from 1 to 100,000, got 0"
    ):
        Camera(0, 480, K, np.zeros(5))
    with pytest.raises(ConfigError, match="got 1000000000000"):
        Camera(10**12, 480, K, np.zeros(5))
    with pytest.raises(ConfigError, match="camera height must be a whole number of pixels"):
        Camera(640, True, K, np.zeros(5))
    with pytest.raises(ConfigError, match=r"rotation matrix \(orthonormal, det \+1\)"):
        Extrinsics(np.diag([1.0, 1.0, -1.0]), np.zeros(3))
    with pytest.raises(ConfigError, match=r"rotation matrix \(orthonormal"):
        Extrinsics(2.0 * np.eye(3), np.zeros(3))
    with pytest.raises(ConfigError, match=r"extrinsics translation: expected finite numbers"):
        Extrinsics(np.eye(3), np.zeros(2))
    camera = Camera(640, 480, K, np.zeros(5))
    extrinsics = Extrinsics(np.eye(3), np.zeros(3))
    with pytest.raises(ConfigError, match="laser_height_m must be a finite height >= 0"):
        Calibration(camera, extrinsics, laser_height_m=float("nan"))
    with pytest.raises(ConfigError, match="extrinsic_error_px must be None or a finite error"):
        Calibration(camera, extrinsics, extrinsic_error_px=-1.0)
