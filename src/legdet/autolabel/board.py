"""Checkerboards: the board frame, finding a board's corners in an image, and synthetic views.

The board frame: a board has ``cols x rows`` inner corners (as OpenCV counts them, so
``cols + 1`` by ``rows + 1`` squares). Its origin is the first inner corner, x runs along a row
of ``cols`` corners, y along a column of ``rows`` corners, z = 0 on the board and z points into
the board, away from a viewer of the printed face. The square between the first four inner
corners (and so the square diagonally outside the origin) is black. With one of ``cols, rows``
even and the other odd the board looks different turned by half a turn, and :func:`find_board`
returns its corners in that order whatever the view; boards with both even or both odd are fine
for intrinsics but their pose is ambiguous (:func:`is_asymmetric`).
"""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from legdet.errors import ConfigError
from legdet.sensors.camera import MIN_DEPTH_M, Camera, Extrinsics

__all__ = [
    "board_points",
    "check_board",
    "check_square",
    "find_board",
    "grey_image",
    "is_asymmetric",
    "render_board",
]

_SUBPIX = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 50, 1e-3)


def check_board(board: tuple[int, int]) -> tuple[int, int]:
    """Return a board's (cols, rows) inner-corner counts as ints.

    Raises:
        ConfigError: If they are not two integers of at least 2.
    """
    if len(board) != 2 or any(
        isinstance(n, bool) or not isinstance(n, int | np.integer) for n in board
    ):
        msg = f"board must be (cols, rows) inner-corner counts, got {board!r}"
        raise ConfigError(msg)
    cols, rows = int(board[0]), int(board[1])
    if cols < 2 or rows < 2:
        msg = f"board must have at least 2x2 inner corners, got {cols}x{rows}"
        raise ConfigError(msg)
    return cols, rows


def check_square(square_m: float) -> float:
    """Return a square's side (m) as a float.

    Raises:
        ConfigError: If it is not a finite positive length.
    """
    if isinstance(square_m, bool) or not np.isfinite(square_m) or square_m <= 0.0:
        msg = f"square size must be a positive length (m), got {square_m!r}"
        raise ConfigError(msg)
    return float(square_m)


def is_asymmetric(board: tuple[int, int]) -> bool:
    """Whether a board looks different turned by half a turn (one count even, one odd)."""
    cols, rows = check_board(board)
    return (cols + rows) % 2 == 1


def board_points(board: tuple[int, int], square_m: float) -> NDArray[np.float64]:
    """Return the inner corners of a checkerboard in the board frame.

    Args:
        board: Inner corners (cols, rows), as OpenCV counts them.
        square_m: Side of a square (m).

    Returns:
        Corner positions (m), shape (cols * rows, 3), row by row (x fastest), z = 0.

    Raises:
        ConfigError: If the board has fewer than 2x2 inner corners or the square is not positive.
    """
    cols, rows = check_board(board)
    square = check_square(square_m)
    y, x = np.mgrid[0:rows, 0:cols]
    return np.column_stack([x.ravel() * square, y.ravel() * square, np.zeros(cols * rows)])


def grey_image(image: ArrayLike) -> NDArray[np.uint8]:
    """Return a uint8 grey (h, w) or BGR(A) (h, w, 3|4) image as contiguous grey.

    Raises:
        ConfigError: If it is neither.
    """
    array = np.asarray(image)
    if array.ndim == 3 and array.shape[2] in (3, 4):
        code = cv2.COLOR_BGR2GRAY if array.shape[2] == 3 else cv2.COLOR_BGRA2GRAY
        array = cv2.cvtColor(array, code)
    if array.ndim != 2 or array.dtype != np.uint8:
        msg = f"image must be uint8 grey (h, w) or BGR (h, w, 3), got {array.dtype} {array.shape}"
        raise ConfigError(msg)
    return np.ascontiguousarray(array)


def _order_corners(
    grey: NDArray[np.uint8], corners: NDArray[np.float64], cols: int, rows: int
) -> NDArray[np.float64]:
    """Put detected corners in the board frame's order (see the module docstring)."""
    grid = corners.reshape(rows, cols, 2)
    along_x = grid[0, 1] - grid[0, 0]
    along_y = grid[1, 0] - grid[0, 0]
    if along_x[0] * along_y[1] - along_x[1] * along_y[0] < 0.0:
        grid = grid[:, ::-1]  # seen mirrored: the printed face must be seen from the front
    if (cols + rows) % 2 == 1:
        first = grid[:2, :2].reshape(4, 2).mean(axis=0)  # centre of the square at the origin
        next_ = grid[:2, 1:3].reshape(4, 2).mean(axis=0)  # its neighbour, of the other colour
        h, w = grey.shape
        u = np.clip(np.rint([first[0], next_[0]]).astype(int), 0, w - 1)
        v = np.clip(np.rint([first[1], next_[1]]).astype(int), 0, h - 1)
        if int(grey[v[0], u[0]]) > int(grey[v[1], u[1]]):
            grid = grid[::-1, ::-1]  # half a turn: the origin square must be the black one
    return np.ascontiguousarray(grid.reshape(-1, 2))


def find_board(image: ArrayLike, board: tuple[int, int]) -> NDArray[np.float64] | None:
    """Find a checkerboard's inner corners in an image to subpixel accuracy.

    Uses ``cv2.findChessboardCorners`` with ``cornerSubPix`` refinement, and puts the corners in
    the board frame's order (module docstring).

    Args:
        image: uint8 image, grey (h, w) or BGR (h, w, 3).
        board: Inner corners (cols, rows).

    Returns:
        Corner pixels (u, v), shape (cols * rows, 2), in the order of :func:`board_points`, or
        None when the whole board is not found.

    Raises:
        ConfigError: If the board or the image is malformed.
    """
    cols, rows = check_board(board)
    grey = grey_image(image)
    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
    found, corners = cv2.findChessboardCorners(grey, (cols, rows), flags=flags)
    if not found or corners is None or len(corners) != cols * rows:
        return None
    points = corners.reshape(-1, 2).astype(np.float32)
    grid = points.reshape(rows, cols, 2)
    spacing = min(
        float(np.linalg.norm(np.diff(grid, axis=1), axis=2).min()),
        float(np.linalg.norm(np.diff(grid, axis=0), axis=2).min()),
    )
    half = int(np.clip(0.4 * spacing, 2, 11))
    refined = cv2.cornerSubPix(grey, points.reshape(-1, 1, 2), (half, half), (-1, -1), _SUBPIX)
    return _order_corners(grey, refined.reshape(-1, 2).astype(np.float64), cols, rows)


def render_board(
    camera: Camera,
    board: tuple[int, int],
    square_m: float,
    rotation: ArrayLike,
    translation: ArrayLike,
    *,
    blur_px: float = 0.6,
    noise: float = 2.0,
    seed: int = 0,
) -> NDArray[np.uint8]:
    """Render a camera's grey image of a checkerboard, as a synthetic calibration view.

    The board (black squares on white paper with one square of margin, on a grey background)
    follows the board frame of the module docstring; the image is drawn at 4x resolution with
    curved, distorted square edges and averaged down, then blurred and given Gaussian noise.

    Args:
        camera: The camera, with its distortion.
        board: Inner corners (cols, rows).
        square_m: Side of a square (m).
        rotation: Board frame to camera frame, shape (3, 3).
        translation: Board origin in the camera frame (m), shape (3,).
        blur_px: Gaussian blur sigma (px); 0 for none.
        noise: Standard deviation of the pixel noise (grey levels).
        seed: Seed of the noise.

    Returns:
        The image, uint8, shape (height, width).

    Raises:
        ConfigError: If part of the board is behind the camera.
    """
    cols, rows = check_board(board)
    square = check_square(square_m)
    pose = Extrinsics(np.asarray(rotation, np.float64), np.asarray(translation, np.float64))
    scale = 4
    steps = np.linspace(0.0, 1.0, 9)
    edge = np.concatenate(
        [
            np.column_stack([steps, np.zeros(9)]),
            np.column_stack([np.ones(9), steps]),
            np.column_stack([steps[::-1], np.ones(9)]),
            np.column_stack([np.zeros(9), steps[::-1]]),
        ]
    )

    def outline(x0: float, y0: float, w: float, h: float) -> NDArray[np.int32]:
        xy = (np.array([x0, y0]) + edge * np.array([w, h])) * square
        p = np.column_stack([xy, np.zeros(len(xy))])
        if ((p @ pose.rotation.T + pose.translation)[:, 2] <= MIN_DEPTH_M).any():
            msg = "render_board: part of the board is behind the camera"
            raise ConfigError(msg)
        uv, _ = cv2.projectPoints(
            p.reshape(-1, 1, 3),
            cv2.Rodrigues(pose.rotation)[0],
            pose.translation,
            camera.matrix,
            camera.distortion,
        )
        # 4 fractional bits of subpixel precision; pixel centres at integer coordinates
        fixed: NDArray[np.int32] = np.rint((uv.reshape(-1, 2) * scale + (scale - 1) / 2) * 16)
        return fixed.astype(np.int32)

    big = np.full((camera.height * scale, camera.width * scale), 110, np.uint8)
    cv2.fillPoly(big, [outline(-2.0, -2.0, cols + 3.0, rows + 3.0)], 235, cv2.LINE_AA, 4)
    black = [
        outline(float(a), float(b), 1.0, 1.0)
        for b in range(-1, rows)
        for a in range(-1, cols)
        if (a + b) % 2 == 0
    ]
    cv2.fillPoly(big, black, 20, cv2.LINE_AA, 4)
    small = cv2.resize(big, (camera.width, camera.height), interpolation=cv2.INTER_AREA)
    image = np.asarray(small, np.float64)
    if blur_px > 0.0:
        image = np.asarray(cv2.GaussianBlur(image, (0, 0), blur_px), np.float64)
    image += np.random.default_rng(seed).normal(0.0, noise, image.shape)
    return np.clip(np.rint(image), 0, 255).astype(np.uint8)
