"""Calibration on checkerboard images rendered from a known camera, and from correspondences."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from numpy.typing import NDArray

from legdet.autolabel.calibration import (
    IntrinsicsResult,
    calibrate_intrinsics,
    extrinsics_from_board,
    extrinsics_from_correspondences,
    image_files,
    render_board,
    rotation_rpy,
)
from legdet.errors import ConfigError, DataFileError
from legdet.sensors.camera import Calibration, Camera, Extrinsics, look_rotation

TRUE_CAMERA = Camera(
    640,
    480,
    np.array([[520.0, 0.0, 322.0], [0.0, 516.0, 236.0], [0.0, 0.0, 1.0]]),
    np.array([-0.28, 0.09, 0.0008, -0.0005, 0.0]),
)
TRUE_MOUNT = Extrinsics.from_mount((0.05, -0.02, 0.45), look_rotation(0.05, 0.25, 0.01))
BOARD = (9, 6)
SQUARE = 0.03
# board views: roll, pitch, yaw (deg) about the board's centre, and where the centre is (m)
VIEWS = [
    (0, 0, 0, (0.0, 0.0, 0.55)),
    (25, 0, 5, (-0.1, -0.07, 0.6)),
    (-25, 10, -5, (0.1, 0.08, 0.6)),
    (10, 30, 0, (-0.12, 0.08, 0.6)),
    (-10, -30, 10, (0.12, -0.08, 0.6)),
    (20, 20, 180, (0.0, 0.1, 0.5)),
    (-20, 25, 90, (0.1, 0.0, 0.6)),
    (15, -20, -90, (-0.1, 0.0, 0.55)),
]


def _view(k: int) -> NDArray[np.uint8]:
    roll, pitch, yaw, centre = VIEWS[k]
    rotation = rotation_rpy(*np.radians([roll, pitch, yaw]))
    middle = np.array([(BOARD[0] - 1) / 2.0, (BOARD[1] - 1) / 2.0, 0.0]) * SQUARE
    translation = np.asarray(centre) - rotation @ middle
    return render_board(TRUE_CAMERA, BOARD, SQUARE, rotation, translation, seed=k)


@pytest.fixture(scope="module")
def views() -> list[NDArray[np.uint8]]:
    return [_view(k) for k in range(len(VIEWS))]


@pytest.fixture(scope="module")
def result(views: list[NDArray[np.uint8]]) -> IntrinsicsResult:
    return calibrate_intrinsics(views, BOARD, SQUARE)


def _angle_deg(a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
    return float(np.degrees(np.arccos(np.clip((np.trace(a @ b.T) - 1.0) / 2.0, -1.0, 1.0))))


def test_intrinsics_recover_the_known_camera(result: IntrinsicsResult) -> None:
    k, true_k = result.camera.matrix, TRUE_CAMERA.matrix
    # measured: fx 519.2 fy 515.2 cx 321.4 cy 236.4 k1 -0.2813 k2 0.0963, rms 0.077 px
    for i, j in ((0, 0), (1, 1)):
        assert k[i, j] == pytest.approx(true_k[i, j], rel=0.005)
    assert k[0, 2] == pytest.approx(true_k[0, 2], abs=2.0)
    assert k[1, 2] == pytest.approx(true_k[1, 2], abs=2.0)
    assert result.camera.distortion[0] == pytest.approx(-0.28, abs=0.01)
    assert result.camera.distortion[1] == pytest.approx(0.09, abs=0.02)
    assert result.camera.distortion[4] == 0.0  # k3 fixed
    assert (result.camera.width, result.camera.height) == (640, 480)
    assert 0.0 < result.rms_px < 0.5
    assert len(result.used) == len(VIEWS)
    assert result.rejected == ()
    assert all(i.rms_px is not None and i.rms_px < 0.5 for i in result.images)
    # the calibrated camera reprojects the true camera's pixels closely all over the image
    grid = np.column_stack([np.repeat([-0.5, 0.0, 0.5], 3), np.tile([-0.4, 0.0, 0.4], 3)])
    points = np.column_stack([grid, np.ones(9)]) * 2.0
    identity = Extrinsics(np.eye(3), np.zeros(3))
    truth, _ = Calibration(TRUE_CAMERA, identity).project(points)
    found, _ = Calibration(result.camera, identity).project(points)
    assert np.abs(found - truth).max() < 1.0


def test_unusable_images_are_rejected_with_reasons(
    tmp_path: Path, views: list[NDArray[np.uint8]]
) -> None:
    for k in range(3):
        cv2.imwrite(str(tmp_path / f"view{k}.png"), views[k])
    cv2.imwrite(str(tmp_path / "blank.png"), np.full((480, 640), 200, np.uint8))
    cv2.imwrite(str(tmp_path / "small.png"), cv2.resize(views[3], (320, 240)))
    (tmp_path / "broken.jpg").write_bytes(b"not an image")
    (tmp_path / "notes.txt").write_text("ignored")
    files = image_files(tmp_path)
    assert [f.name for f in files] == [
        "blank.png",
        "broken.jpg",
        "small.png",
        "view0.png",
        "view1.png",
        "view2.png",
    ]
    result = calibrate_intrinsics(files, BOARD, SQUARE)
    assert result.used == ("view0.png", "view1.png", "view2.png")
    assert dict(result.rejected) == {
        "blank.png": "no 9x6 board found",
        "broken.jpg": "cannot be read as an image",
        "small.png": "size 320x240 differs from 640x480",
    }
    assert result.rms_px < 0.5


def test_max_image_rms_rejects_the_worst_image_and_refits(
    views: list[NDArray[np.uint8]], result: IntrinsicsResult
) -> None:
    errors = [i.rms_px or 0.0 for i in result.images]
    worst = int(np.argmax(errors))
    limit = sorted(errors)[-2] + 1e-6
    strict = calibrate_intrinsics(views, BOARD, SQUARE, max_image_rms_px=limit)
    assert len(strict.used) == len(VIEWS) - 1
    ((name, why),) = strict.rejected
    assert name == f"image {worst}"
    assert why.startswith("reprojection error ")
    assert f"> {limit:g} px" in why


def test_too_few_boards_name_the_files(views: list[NDArray[np.uint8]]) -> None:
    blank = np.zeros((480, 640), np.uint8)
    with pytest.raises(
        DataFileError,
        match=r"2 of 4 images with a usable 9x6 board, at least 3 needed; "
        r"b.png: no 9x6 board found; d.png: no 9x6 board found",
    ):
        calibrate_intrinsics(
            [views[0], blank, views[1], blank],
            BOARD,
            SQUARE,
            names=["a.png", "b.png", "c", "d.png"],
        )


def test_bad_calibration_input_raises(tmp_path: Path, views: list[NDArray[np.uint8]]) -> None:
    with pytest.raises(ConfigError, match="names: 1 names for 2 images"):
        calibrate_intrinsics(views[:2], BOARD, SQUARE, names=["a"])
    with pytest.raises(ConfigError, match="square size must be a positive length"):
        calibrate_intrinsics(views, BOARD, -0.03)
    with pytest.raises(ConfigError, match="max_image_rms_px must be a positive error"):
        calibrate_intrinsics(views, BOARD, SQUARE, max_image_rms_px=float("nan"))
    with pytest.raises(DataFileError, match="not a folder of images"):
        image_files(tmp_path / "missing")
    with pytest.raises(DataFileError, match=r"no images \(.png"):
        image_files(tmp_path)


def _board_view(
    square: float, pose: tuple[float, ...]
) -> tuple[NDArray[np.uint8], tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """A view of a board at a laser-frame pose (x, y, z m, roll, pitch, yaw deg) from TRUE_MOUNT."""
    rotation = rotation_rpy(*np.radians(pose[3:]))
    translation = np.array(pose[:3])
    to_camera = TRUE_MOUNT.rotation @ rotation
    image = render_board(
        TRUE_CAMERA,
        BOARD,
        square,
        to_camera,
        TRUE_MOUNT.rotation @ translation + TRUE_MOUNT.translation,
        seed=3,
    )
    return image, (rotation, translation)


@pytest.mark.parametrize(
    "pose",
    [
        (1.2, 0.25, 0.25, -90.0, 0.0, -90.0),  # upright, facing the robot
        (1.0, 0.3, 0.0, -60.0, 0.0, -100.0),  # leaning back, turned
    ],
)
def test_extrinsics_from_a_board_at_a_known_pose(pose: tuple[float, ...]) -> None:
    image, board_pose = _board_view(0.06, pose)
    extrinsics, rms = extrinsics_from_board(TRUE_CAMERA, image, BOARD, 0.06, board_pose)
    # measured: 0.02-0.04 deg, 0.4-0.8 mm, rms 0.06-0.08 px
    assert _angle_deg(extrinsics.rotation, TRUE_MOUNT.rotation) < 0.15
    np.testing.assert_allclose(extrinsics.camera_position, TRUE_MOUNT.camera_position, atol=3e-3)
    assert rms < 0.3


def test_extrinsics_from_a_board_errors() -> None:
    image, pose = _board_view(0.06, (1.2, 0.25, 0.25, -90.0, 0.0, -90.0))
    with pytest.raises(ConfigError, match="board 8x6 looks the same turned by half a turn"):
        extrinsics_from_board(TRUE_CAMERA, image, (8, 6), 0.06, pose)
    with pytest.raises(ConfigError, match=r"no 7x4 board found in the image"):
        extrinsics_from_board(TRUE_CAMERA, image, (7, 4), 0.06, pose)
    with pytest.raises(ConfigError, match="image is 320x240, the camera 640x480"):
        extrinsics_from_board(TRUE_CAMERA, cv2.resize(image, (320, 240)), BOARD, 0.06, pose)
    with pytest.raises(ConfigError, match=r"rotation matrix \(orthonormal"):
        extrinsics_from_board(TRUE_CAMERA, image, BOARD, 0.06, (2.0 * pose[0], pose[1]))


def _pairs(n: int, *, planar: bool, seed: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    rng = np.random.default_rng(seed)
    z = np.zeros(n) if planar else rng.uniform(-0.3, 1.2, n)
    points = np.column_stack([rng.uniform(1.0, 6.0, n), rng.uniform(-2.0, 2.0, n), z])
    uv, valid = Calibration(TRUE_CAMERA, TRUE_MOUNT).project(points)
    return points[valid], uv[valid] + rng.normal(0.0, 0.5, (int(valid.sum()), 2))


@pytest.mark.parametrize("planar", [True, False])
def test_extrinsics_from_noisy_correspondences(planar: bool) -> None:
    points, pixels = _pairs(40, planar=planar, seed=0)
    extrinsics, rms = extrinsics_from_correspondences(TRUE_CAMERA, points, pixels)
    # measured: 0.01-0.02 deg, 0.8-2.0 mm, rms 0.65-0.69 px (0.5 px noise per axis)
    assert _angle_deg(extrinsics.rotation, TRUE_MOUNT.rotation) < 0.15
    np.testing.assert_allclose(extrinsics.camera_position, TRUE_MOUNT.camera_position, atol=0.01)
    assert 0.4 < rms < 0.9


def test_ransac_ignores_outliers() -> None:
    points, pixels = _pairs(40, planar=True, seed=1)
    rng = np.random.default_rng(2)
    wrong = rng.choice(len(points), len(points) // 5, replace=False)
    pixels[wrong] += rng.uniform(30.0, 100.0, (len(wrong), 2))
    plain, plain_rms = extrinsics_from_correspondences(TRUE_CAMERA, points, pixels)
    robust, rms = extrinsics_from_correspondences(TRUE_CAMERA, points, pixels, ransac_px=3.0)
    assert plain_rms > 10.0
    assert _angle_deg(plain.rotation, TRUE_MOUNT.rotation) > 1.0
    assert _angle_deg(robust.rotation, TRUE_MOUNT.rotation) < 0.15
    np.testing.assert_allclose(robust.camera_position, TRUE_MOUNT.camera_position, atol=0.01)
    assert rms < 0.9


def test_correspondence_errors() -> None:
    points, pixels = _pairs(10, planar=True, seed=0)
    with pytest.raises(ConfigError, match="3 pairs, at least 4 needed"):
        extrinsics_from_correspondences(TRUE_CAMERA, points[:3], pixels[:3])
    with pytest.raises(ConfigError, match="6 laser points but 5 pixels"):
        extrinsics_from_correspondences(TRUE_CAMERA, points[:6], pixels[:5])
    with pytest.raises(ConfigError, match=r"must be \(n, 3\) and pixels \(n, 2\), got \(6, 2\)"):
        extrinsics_from_correspondences(TRUE_CAMERA, points[:6, :2], pixels[:6])
    bad = pixels.copy()
    bad[2, 1] = np.nan
    with pytest.raises(ConfigError, match="pair 2 is not finite"):
        extrinsics_from_correspondences(TRUE_CAMERA, points, bad)
    line = np.column_stack([np.linspace(1.0, 5.0, 6), np.zeros(6), np.zeros(6)])
    with pytest.raises(ConfigError, match="the laser points lie on one line"):
        extrinsics_from_correspondences(TRUE_CAMERA, line, pixels[:6])
    with pytest.raises(ConfigError, match="RANSAC threshold must be positive"):
        extrinsics_from_correspondences(TRUE_CAMERA, points, pixels, ransac_px=0.0)
    scattered = np.random.default_rng(5).uniform(0.0, 640.0, pixels.shape)
    with pytest.raises(ConfigError, match=r"RANSAC found fewer than 4 pairs within 0\.5 px"):
        extrinsics_from_correspondences(TRUE_CAMERA, points, scattered, ransac_px=0.5)


def test_rotation_rpy_turns_about_fixed_axes() -> None:
    np.testing.assert_allclose(rotation_rpy(0.0, 0.0, np.pi / 2) @ [1, 0, 0], [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(
        rotation_rpy(0.0, np.pi / 2, 0.0) @ [1, 0, 0], [0, 0, -1], atol=1e-12
    )
    np.testing.assert_allclose(rotation_rpy(np.pi / 2, 0.0, 0.0) @ [0, 1, 0], [0, 0, 1], atol=1e-12)
    # roll first, then yaw: the upright board facing the robot
    upright = rotation_rpy(-np.pi / 2, 0.0, -np.pi / 2)
    np.testing.assert_allclose(upright, [[0, 0, 1], [-1, 0, 0], [0, -1, 0]], atol=1e-12)
