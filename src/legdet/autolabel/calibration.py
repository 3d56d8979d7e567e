"""Camera calibration from checkerboard images and laser-camera correspondences.

Intrinsics come from several views of a checkerboard (OpenCV's ``calibrateCamera``); the
laser-to-camera extrinsics from one view of a board at a known pose in the laser frame (as the
paper does), or from laser points matched to pixels (``solvePnP``). Every result carries its RMS
reprojection error in pixels.

The board frame and its corner order are those of :mod:`legdet.autolabel.board`.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from legdet.autolabel.board import (
    board_points,
    check_board,
    check_square,
    find_board,
    grey_image,
    is_asymmetric,
    render_board,
)
from legdet.errors import ConfigError, DataFileError
from legdet.sensors.camera import Camera, Extrinsics

__all__ = [
    "IMAGE_SUFFIXES",
    "BoardImage",
    "IntrinsicsResult",
    "board_points",
    "calibrate_intrinsics",
    "extrinsics_from_board",
    "extrinsics_from_correspondences",
    "find_board",
    "image_files",
    "render_board",
    "rotation_rpy",
]

logger = logging.getLogger(__name__)

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")
"""File suffixes (any case) that :func:`image_files` takes for images."""

MIN_BOARDS = 3
"""Fewest boards found that an intrinsic calibration accepts."""

MIN_CORRESPONDENCES = 4
"""Fewest laser-pixel pairs that :func:`extrinsics_from_correspondences` accepts."""

_CALIBRATE = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 100, 1e-10)


def rotation_rpy(roll: float, pitch: float, yaw: float) -> NDArray[np.float64]:
    """Return the rotation of fixed-axis roll, pitch and yaw (REP 103).

    The rotation is ``Rz(yaw) @ Ry(pitch) @ Rx(roll)``.

    Args:
        roll: About x (rad).
        pitch: About y (rad).
        yaw: About z (rad).

    Returns:
        Rotation matrix, shape (3, 3).
    """
    cr, sr = np.cos(roll), np.sin(roll)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    rotation: NDArray[np.float64] = rz @ ry @ rx
    return rotation


@dataclass(frozen=True)
class BoardImage:
    """What became of one calibration image.

    Attributes:
        name: The image's name (file name, or as given).
        rms_px: RMS reprojection error of its corners (px), or None if it was not used.
        rejected: Why it was not used, or None if it was.
    """

    name: str
    rms_px: float | None = None
    rejected: str | None = None


@dataclass(frozen=True)
class IntrinsicsResult:
    """An intrinsic calibration and how well it fits.

    Attributes:
        camera: The calibrated camera.
        rms_px: RMS reprojection error over all corners of the images used (px).
        images: Every image given, in order, used or rejected.
    """

    camera: Camera
    rms_px: float
    images: tuple[BoardImage, ...]

    @property
    def used(self) -> tuple[str, ...]:
        """Names of the images used."""
        return tuple(i.name for i in self.images if i.rejected is None)

    @property
    def rejected(self) -> tuple[tuple[str, str], ...]:
        """(name, reason) of the images not used."""
        return tuple((i.name, i.rejected) for i in self.images if i.rejected is not None)


def image_files(folder: Path) -> list[Path]:
    """Return the image files of a folder, sorted by name.

    Args:
        folder: A folder of images (suffixes :data:`IMAGE_SUFFIXES`).

    Returns:
        The image paths.

    Raises:
        DataFileError: If the folder does not exist or holds no images.
    """
    folder = Path(folder)
    if not folder.is_dir():
        msg = f"{folder}: not a folder of images"
        raise DataFileError(msg)
    files = sorted(
        p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES and p.is_file()
    )
    if not files:
        msg = f"{folder}: no images ({', '.join(IMAGE_SUFFIXES)})"
        raise DataFileError(msg)
    return files


def _load(item: ArrayLike | Path | str) -> NDArray[np.uint8] | None:
    if isinstance(item, str | Path):
        image = cv2.imread(str(item), cv2.IMREAD_GRAYSCALE)
        return None if image is None else np.asarray(image, np.uint8)
    return grey_image(item)


def calibrate_intrinsics(
    images: Sequence[ArrayLike | Path | str],
    board: tuple[int, int],
    square_m: float,
    *,
    names: Sequence[str] | None = None,
    fix_k3: bool = True,
    max_image_rms_px: float | None = None,
) -> IntrinsicsResult:
    """Calibrate a camera's intrinsics and distortion from checkerboard views.

    Images where the whole board is not found, that cannot be read, or whose size differs from
    the first readable image are rejected, with the reason. With ``max_image_rms_px``, images
    whose own reprojection error exceeds it are rejected too, and the camera is calibrated again
    without them.

    Args:
        images: Images (uint8 grey or BGR arrays) or image files; all of one size.
        board: Inner corners (cols, rows).
        square_m: Side of a square (m); it scales only the board poses, not the intrinsics.
        names: A name per image for the report (default: the file name, or ``image <i>``).
        fix_k3: Keep k3 at 0 (few views rarely pin it down); otherwise fit k1, k2, p1, p2, k3.
        max_image_rms_px: Reject images with a larger RMS reprojection error (px); None keeps all.

    Returns:
        The camera (5 distortion coefficients), its RMS error, and each image's fate.

    Raises:
        ConfigError: If the board, the square, ``names`` or ``max_image_rms_px`` is malformed.
        DataFileError: If fewer than :data:`MIN_BOARDS` boards are found (naming every image and
            why it was rejected), or OpenCV cannot calibrate from them.
    """
    cols, rows = check_board(board)
    square = check_square(square_m)
    if names is None:
        names = [
            Path(i).name if isinstance(i, str | Path) else f"image {k}"
            for k, i in enumerate(images)
        ]
    if len(names) != len(images):
        msg = f"names: {len(names)} names for {len(images)} images"
        raise ConfigError(msg)
    if max_image_rms_px is not None and not max_image_rms_px > 0.0:
        msg = f"max_image_rms_px must be a positive error (px), got {max_image_rms_px!r}"
        raise ConfigError(msg)
    objects = board_points((cols, rows), square).astype(np.float32)
    size: tuple[int, int] | None = None
    corners: dict[int, NDArray[np.float64]] = {}
    rejected: dict[int, str] = {}
    for k, item in enumerate(images):
        grey = _load(item)
        if grey is None:
            rejected[k] = "cannot be read as an image"
            continue
        if size is None:
            size = (grey.shape[1], grey.shape[0])
        if (grey.shape[1], grey.shape[0]) != size:
            rejected[k] = f"size {grey.shape[1]}x{grey.shape[0]} differs from {size[0]}x{size[1]}"
            continue
        found = find_board(grey, (cols, rows))
        if found is None:
            rejected[k] = f"no {cols}x{rows} board found"
            continue
        corners[k] = found
    flags = cv2.CALIB_FIX_K3 if fix_k3 else 0
    while True:
        if len(corners) < MIN_BOARDS or size is None:
            report = "; ".join(f"{names[k]}: {why}" for k, why in sorted(rejected.items()))
            msg = (
                f"calibrate: {len(corners)} of {len(images)} images with a usable {cols}x{rows} "
                f"board, at least {MIN_BOARDS} needed" + (f"; {report}" if report else "")
            )
            raise DataFileError(msg)
        used = sorted(corners)
        try:
            rms, matrix, distortion, _, _, _, _, per_view = cv2.calibrateCameraExtended(
                [objects] * len(used),
                [corners[k].astype(np.float32).reshape(-1, 1, 2) for k in used],
                size,
                np.eye(3),
                np.zeros(5),
                flags=flags,
                criteria=_CALIBRATE,
            )
        except cv2.error as err:
            listed = ", ".join(names[k] for k in used)
            msg = f"calibrate: OpenCV cannot calibrate from {listed}: {err}"
            raise DataFileError(msg) from err
        errors = dict(zip(used, np.asarray(per_view, np.float64).reshape(-1).tolist(), strict=True))
        worse = [k for k in used if max_image_rms_px is not None and errors[k] > max_image_rms_px]
        if not worse:
            break
        for k in worse:
            rejected[k] = f"reprojection error {errors[k]:.3f} px > {max_image_rms_px:g} px"
            del corners[k]
    camera = Camera(
        size[0],
        size[1],
        np.asarray(matrix, np.float64),
        np.asarray(distortion, np.float64).reshape(-1)[:5],
    )
    images_out = tuple(
        BoardImage(str(names[k]), errors[k] if k in corners else None, rejected.get(k))
        for k in range(len(images))
    )
    logger.info("calibrated %s from %d images: rms %.3f px", size, len(used), rms)
    return IntrinsicsResult(camera, float(rms), images_out)


def _rms(
    camera: Camera,
    points: NDArray[np.float64],
    pixels: NDArray[np.float64],
    rvec: NDArray[np.float64],
    tvec: NDArray[np.float64],
) -> float:
    projected, _ = cv2.projectPoints(
        points.reshape(-1, 1, 3), rvec, tvec, camera.matrix, camera.distortion
    )
    residual = projected.reshape(-1, 2) - pixels
    return float(np.sqrt(np.mean(np.sum(residual**2, axis=1))))


def _solve(
    camera: Camera, points: NDArray[np.float64], pixels: NDArray[np.float64], what: str
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Return (rvec, tvec) of the points' frame in the camera: SQPnP, then Levenberg-Marquardt."""
    try:
        ok, rvec, tvec = cv2.solvePnP(
            points.reshape(-1, 1, 3),
            pixels.reshape(-1, 1, 2),
            camera.matrix,
            camera.distortion,
            flags=cv2.SOLVEPNP_SQPNP,
        )
        if ok:
            rvec, tvec = cv2.solvePnPRefineLM(
                points.reshape(-1, 1, 3),
                pixels.reshape(-1, 1, 2),
                camera.matrix,
                camera.distortion,
                rvec,
                tvec,
            )
    except cv2.error as err:
        msg = f"{what}: OpenCV cannot solve the pose: {err}"
        raise ConfigError(msg) from err
    if not ok:
        msg = f"{what}: OpenCV found no pose"
        raise ConfigError(msg)
    return np.asarray(rvec, np.float64).reshape(3), np.asarray(tvec, np.float64).reshape(3)


def extrinsics_from_board(
    camera: Camera,
    image: ArrayLike,
    board: tuple[int, int],
    square_m: float,
    board_pose_in_laser: tuple[ArrayLike, ArrayLike],
) -> tuple[Extrinsics, float]:
    """Find the laser-to-camera extrinsics from one view of a board at a known pose.

    ``solvePnP`` gives the board's pose in the camera; composed with the board's pose in the
    laser frame it gives the laser's. The board must have one even and one odd corner count so
    that its pose is unambiguous.

    Args:
        camera: The calibrated intrinsics.
        image: uint8 image, grey or BGR, of the camera's size.
        board: Inner corners (cols, rows).
        square_m: Side of a square (m).
        board_pose_in_laser: Rotation (3, 3) and translation (3,) (m) of the board frame in the
            laser frame: ``p_laser = R @ p_board + t``.

    Returns:
        The extrinsics and the RMS reprojection error of the board's corners (px).

    Raises:
        ConfigError: If the board is symmetric, the pose is not a rotation and translation, the
            image's size is not the camera's, the board is not found, or no pose is found.
    """
    cols, rows = check_board(board)
    if not is_asymmetric((cols, rows)):
        msg = (
            f"board {cols}x{rows} looks the same turned by half a turn, so its pose is ambiguous; "
            "use one even and one odd corner count (e.g. 9x6)"
        )
        raise ConfigError(msg)
    rotation_in_laser, translation_in_laser = board_pose_in_laser
    pose = Extrinsics(  # checks the rotation and translation
        np.asarray(rotation_in_laser, np.float64), np.asarray(translation_in_laser, np.float64)
    )
    grey = grey_image(image)
    if grey.shape != (camera.height, camera.width):
        msg = f"image is {grey.shape[1]}x{grey.shape[0]}, the camera {camera.width}x{camera.height}"
        raise ConfigError(msg)
    pixels = find_board(grey, (cols, rows))
    if pixels is None:
        msg = f"extrinsics: no {cols}x{rows} board found in the image"
        raise ConfigError(msg)
    points = board_points((cols, rows), square_m)
    rvec, tvec = _solve(camera, points, pixels, "extrinsics from the board")
    board_to_camera, _ = cv2.Rodrigues(rvec)
    rotation = board_to_camera @ pose.rotation.T
    extrinsics = Extrinsics(rotation, tvec - rotation @ pose.translation)
    return extrinsics, _rms(camera, points, pixels, rvec, tvec)


def extrinsics_from_correspondences(
    camera: Camera,
    laser_points: ArrayLike,
    pixels: ArrayLike,
    *,
    ransac_px: float | None = None,
) -> tuple[Extrinsics, float]:
    """Find the laser-to-camera extrinsics from laser-frame points and the pixels they appear at.

    Args:
        camera: The calibrated intrinsics.
        laser_points: Points in the laser frame (m), shape (n, 3), n >= 4, not all on a line.
        pixels: Where each appears in the image (u, v px), shape (n, 2).
        ransac_px: With a value, fit with RANSAC: pairs whose reprojection error exceeds it are
            outliers, left out of the fit and of the error.

    Returns:
        The extrinsics and the RMS reprojection error (px) over all pairs (the inliers with
        RANSAC).

    Raises:
        ConfigError: If the arrays are malformed, non-finite, of different lengths, too few, on
            one line, or no pose is found.
    """
    points = np.asarray(laser_points, np.float64)
    uv = np.asarray(pixels, np.float64)
    if points.ndim != 2 or points.shape[1] != 3 or uv.ndim != 2 or uv.shape[1] != 2:
        msg = (
            "correspondences: laser points must be (n, 3) and pixels (n, 2), got "
            f"{points.shape} and {uv.shape}"
        )
        raise ConfigError(msg)
    if len(points) != len(uv):
        msg = f"correspondences: {len(points)} laser points but {len(uv)} pixels"
        raise ConfigError(msg)
    if len(points) < MIN_CORRESPONDENCES:
        msg = f"correspondences: {len(points)} pairs, at least {MIN_CORRESPONDENCES} needed"
        raise ConfigError(msg)
    bad = ~(np.isfinite(points).all(axis=1) & np.isfinite(uv).all(axis=1))
    if bad.any():
        k = int(np.argmax(bad))
        msg = f"correspondences: pair {k} is not finite: {points[k].tolist()} -> {uv[k].tolist()}"
        raise ConfigError(msg)
    spread = np.linalg.svd(points - points.mean(axis=0), compute_uv=False)
    if spread[1] < 1e-6 * max(spread[0], 1e-12) or spread[0] < 1e-9:
        msg = "correspondences: the laser points lie on one line; the pose is ambiguous"
        raise ConfigError(msg)
    inliers = np.ones(len(points), bool)
    if ransac_px is not None:
        if not np.isfinite(ransac_px) or ransac_px <= 0.0:
            msg = f"correspondences: RANSAC threshold must be positive (px), got {ransac_px!r}"
            raise ConfigError(msg)
        try:
            ok, _, _, found = cv2.solvePnPRansac(
                points.reshape(-1, 1, 3),
                uv.reshape(-1, 1, 2),
                camera.matrix,
                camera.distortion,
                reprojectionError=float(ransac_px),
                confidence=0.999,
                iterationsCount=1000,
                flags=cv2.SOLVEPNP_SQPNP,
            )
        except cv2.error as err:
            msg = f"correspondences: OpenCV RANSAC failed: {err}"
            raise ConfigError(msg) from err
        if not ok or found is None or len(found) < MIN_CORRESPONDENCES:
            msg = (
                f"correspondences: RANSAC found fewer than {MIN_CORRESPONDENCES} pairs within "
                f"{ransac_px:g} px"
            )
            raise ConfigError(msg)
        inliers = np.zeros(len(points), bool)
        inliers[np.asarray(found).reshape(-1)] = True
        logger.info("RANSAC: %d of %d pairs are inliers", int(inliers.sum()), len(points))
    rvec, tvec = _solve(camera, points[inliers], uv[inliers], "extrinsics from correspondences")
    rotation, _ = cv2.Rodrigues(rvec)
    depth = (points[inliers] @ rotation.T + tvec)[:, 2]
    if (depth <= 0.0).any():
        msg = f"correspondences: {int((depth <= 0).sum())} laser points end up behind the camera"
        raise ConfigError(msg)
    return Extrinsics(np.asarray(rotation, np.float64), tvec), _rms(
        camera, points[inliers], uv[inliers], rvec, tvec
    )
