"""Checkerboards: board frame, corner finding and order on rendered views, bad input."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from numpy.typing import NDArray

from legdet.autolabel.board import (
    board_points,
    check_board,
    find_board,
    grey_image,
    is_asymmetric,
    render_board,
)
from legdet.autolabel.calibration import rotation_rpy
from legdet.errors import ConfigError
from legdet.sensors.camera import Camera

CAMERA = Camera(
    640,
    480,
    np.array([[520.0, 0.0, 322.0], [0.0, 516.0, 236.0], [0.0, 0.0, 1.0]]),
    np.array([-0.28, 0.09, 0.0008, -0.0005, 0.0]),
)
BOARD = (9, 6)
SQUARE = 0.03


def _pose(
    roll_deg: float, pitch_deg: float, yaw_deg: float, centre: tuple[float, float, float]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Board to camera: turned by the angles about the board's centre, which lies at ``centre``."""
    rotation = rotation_rpy(*np.radians([roll_deg, pitch_deg, yaw_deg]))
    middle = np.array([(BOARD[0] - 1) / 2.0, (BOARD[1] - 1) / 2.0, 0.0]) * SQUARE
    return rotation, np.asarray(centre) - rotation @ middle


def _truth(rotation: NDArray[np.float64], translation: NDArray[np.float64]) -> NDArray[np.float64]:
    projected, _ = cv2.projectPoints(
        board_points(BOARD, SQUARE).reshape(-1, 1, 3),
        cv2.Rodrigues(rotation)[0],
        translation,
        CAMERA.matrix,
        CAMERA.distortion,
    )
    return projected.reshape(-1, 2).astype(np.float64)


def test_board_points_follow_opencv_order() -> None:
    expected = [[0, 0, 0], [0.5, 0, 0], [1, 0, 0], [0, 0.5, 0], [0.5, 0.5, 0], [1, 0.5, 0]]
    np.testing.assert_allclose(board_points((3, 2), 0.5), np.array(expected, np.float64))


@pytest.mark.parametrize(
    ("angles", "centre"),
    [
        ((0.0, 0.0, 0.0), (0.0, 0.0, 0.55)),
        ((25.0, 10.0, 90.0), (0.1, 0.0, 0.6)),  # turned a quarter
        ((-20.0, 25.0, 180.0), (0.0, 0.1, 0.5)),  # upside down
        ((15.0, -30.0, -90.0), (-0.1, 0.0, 0.55)),
    ],
)
def test_found_corners_match_the_true_projection_in_board_order(
    angles: tuple[float, float, float], centre: tuple[float, float, float]
) -> None:
    rotation, translation = _pose(*angles, centre)
    image = render_board(CAMERA, BOARD, SQUARE, rotation, translation, seed=1)
    assert image.shape == (480, 640)
    assert image.dtype == np.uint8
    corners = find_board(image, BOARD)
    assert corners is not None
    error = np.linalg.norm(corners - _truth(rotation, translation), axis=1)
    assert error.max() < 0.3, error.max()  # measured: 0.13-0.21 px
    # a BGR image gives the same corners
    bgr = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    np.testing.assert_allclose(find_board(bgr, BOARD), corners)  # type: ignore[arg-type]


def test_no_board_or_another_board_is_none() -> None:
    assert find_board(np.full((480, 640), 128, np.uint8), BOARD) is None
    rotation, translation = _pose(0.0, 0.0, 0.0, (0.0, 0.0, 0.55))
    image = render_board(CAMERA, BOARD, SQUARE, rotation, translation)
    assert find_board(image, (7, 5)) is None


def test_symmetry() -> None:
    assert is_asymmetric((9, 6))
    assert not is_asymmetric((7, 7))
    assert not is_asymmetric((8, 6))


def test_bad_boards_images_and_views_raise() -> None:
    with pytest.raises(ConfigError, match=r"at least 2x2 inner corners, got 1x6"):
        check_board((1, 6))
    with pytest.raises(ConfigError, match=r"board must be \(cols, rows\)"):
        check_board((9.0, 6))  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="square size must be a positive length"):
        board_points(BOARD, 0.0)
    with pytest.raises(ConfigError, match=r"image must be uint8 grey .* got float64 \(4, 4\)"):
        grey_image(np.zeros((4, 4)))
    with pytest.raises(ConfigError, match="part of the board is behind the camera"):
        render_board(CAMERA, BOARD, SQUARE, np.eye(3), np.array([0.0, 0.0, -0.1]))
