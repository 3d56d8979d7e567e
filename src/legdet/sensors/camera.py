"""A calibrated camera beside the laser: intrinsics, extrinsics and projection.

Pinhole intrinsics with OpenCV's lens distortion, the laser-to-camera extrinsics, and the
projection of laser-frame points into the image.

Frames: the laser frame is REP 103 (x forward, y left, z up, metres; the scan plane is z = 0).
The camera frame is OpenCV's optical frame (x right, y down, z forward). The extrinsics map a
laser-frame point ``p`` to the camera frame: ``R @ p + t``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from types import ModuleType

import numpy as np
from numpy.typing import ArrayLike, NDArray

from legdet.errors import ConfigError

__all__ = [
    "MAX_IMAGE_SIDE_PX",
    "Calibration",
    "Camera",
    "Extrinsics",
    "look_angles",
    "look_rotation",
]

MAX_IMAGE_SIDE_PX = 100_000
"""The widest and tallest image legdet takes (px): larger sides are typing errors."""

MIN_DEPTH_M = 0.05
"""Points nearer than this in front of the camera (or behind it) are not projected (m)."""

_RADIUS_GRID = np.linspace(0.0, 20.0, 20001)
"""Normalised image radii (tan of the angle off the optical axis, up to 87 deg) searched for the
end of the monotonic part of the radial distortion."""


def _matrix(value: ArrayLike, shape: tuple[int, ...], what: str) -> NDArray[np.float64]:
    array = np.array(value, dtype=np.float64, copy=True)
    if array.shape != shape or not np.isfinite(array).all():
        msg = f"{what}: expected finite numbers of shape {shape}, got {array.shape}: {array!r}"
        raise ConfigError(msg)
    array.setflags(write=False)
    return array


def _cv2() -> ModuleType:
    """OpenCV, which the camera model uses to project (the ``autolabel`` extra installs it)."""
    try:
        import cv2  # noqa: PLC0415 - an extra: the laser-only runtime never projects
    except ImportError as err:
        msg = "the camera model needs OpenCV: pip install 'legdet[autolabel]'"
        raise ConfigError(msg) from err
    return cv2


@dataclass(frozen=True)
class Camera:
    """Pinhole intrinsics with OpenCV's distortion model.

    Attributes:
        width: Image width (px).
        height: Image height (px).
        matrix: Camera matrix ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]`` (px), shape (3, 3).
        distortion: OpenCV distortion coefficients ``k1, k2, p1, p2, k3`` (5 values; 4, 8, 12
            or 14 are accepted as OpenCV takes them).
    """

    width: int
    height: int
    matrix: NDArray[np.float64]
    distortion: NDArray[np.float64]

    def __post_init__(self) -> None:
        for name in ("width", "height"):
            value = getattr(self, name)
            if (
                isinstance(value, bool)
                or not isinstance(value, int | np.integer)
                or not 0 < value <= MAX_IMAGE_SIDE_PX
            ):
                msg = (
                    f"camera {name} must be a whole number of pixels from 1 to "
                    f"{MAX_IMAGE_SIDE_PX:,}, got {value!r}"
                )
                raise ConfigError(msg)
            object.__setattr__(self, name, int(value))
        k = _matrix(self.matrix, (3, 3), "camera matrix")
        if k[0, 0] <= 0 or k[1, 1] <= 0 or k[2, 2] != 1.0 or k[1, 0] or k[2, 0] or k[2, 1]:
            msg = (
                "camera matrix must be [[fx, s, cx], [0, fy, cy], [0, 0, 1]] with fx, fy > 0, "
                f"got {k.tolist()}"
            )
            raise ConfigError(msg)
        object.__setattr__(self, "matrix", k)
        d = np.array(self.distortion, dtype=np.float64).reshape(-1)
        if d.size not in (4, 5, 8, 12, 14):
            msg = f"camera distortion must have 4, 5, 8, 12 or 14 coefficients, got {d.size}"
            raise ConfigError(msg)
        object.__setattr__(self, "distortion", _matrix(d, d.shape, "camera distortion"))

    @classmethod
    def from_fov(
        cls, width: int, height: int, horizontal_fov_deg: float, distortion: ArrayLike = (0,) * 5
    ) -> Camera:
        """Return a camera of a given horizontal field of view.

        Pixels are square and the principal point is the image centre.

        Args:
            width: Image width (px).
            height: Image height (px).
            horizontal_fov_deg: Horizontal field of view (deg), in (0, 180).
            distortion: OpenCV distortion coefficients.

        Returns:
            The camera.
        """
        if not 0.0 < horizontal_fov_deg < 180.0:
            msg = f"horizontal_fov_deg must lie in (0, 180), got {horizontal_fov_deg}"
            raise ConfigError(msg)
        f = width / 2.0 / np.tan(np.radians(horizontal_fov_deg) / 2.0)
        k = np.array([[f, 0.0, width / 2.0], [0.0, f, height / 2.0], [0.0, 0.0, 1.0]])
        return cls(width, height, k, np.asarray(distortion, np.float64))

    @cached_property
    def max_radius(self) -> float:
        """Largest normalised radius ``sqrt(x^2 + y^2) / z`` that the lens model maps one to one.

        A polynomial distortion model (for example a strongly negative k1) folds back beyond some
        angle off the optical axis, and projects points far outside the field of view into the
        image. Points beyond this radius are not projected. ``inf`` when the radial distortion is
        monotonic up to 87 deg off the axis (always without distortion). Tangential and thin
        prism terms are ignored here.
        """
        k = np.zeros(14)
        k[: self.distortion.size] = self.distortion
        r2 = _RADIUS_GRID**2
        numerator = 1.0 + r2 * (k[0] + r2 * (k[1] + r2 * k[4]))
        denominator = 1.0 + r2 * (k[5] + r2 * (k[6] + r2 * k[7]))
        with np.errstate(divide="ignore", invalid="ignore"):
            distorted = _RADIUS_GRID * numerator / denominator
        good = (denominator[1:] > 0.0) & (np.diff(distorted) > 0.0) & (numerator[1:] > 0.0)
        if good.all():
            return float("inf")
        return float(_RADIUS_GRID[int(np.argmin(good))])


def look_rotation(yaw: float = 0.0, pitch: float = 0.0, roll: float = 0.0) -> NDArray[np.float64]:
    """Return the rotation from the laser frame to a camera's optical frame.

    The camera faces along the laser's x axis, turned by yaw (left), pitched (down is positive)
    and rolled.

    Args:
        yaw: Turn to the left about the laser's z axis (rad).
        pitch: Tilt downwards (rad).
        roll: Roll about the viewing direction (rad).

    Returns:
        Rotation matrix R, shape (3, 3): ``p_camera = R @ (p_laser - camera_position)``.
    """
    # Optical axes in the laser frame when yaw = pitch = roll = 0: x right = -y, y down = -z,
    # z forward = +x.
    base = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
    cy, sy = np.cos(yaw), np.sin(yaw)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cr, sr = np.cos(roll), np.sin(roll)
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])  # yaw in the laser frame
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])  # pitch down about laser y
    rc = np.array([[cr, -sr, 0.0], [sr, cr, 0.0], [0.0, 0.0, 1.0]])  # roll about optical z
    rotation: NDArray[np.float64] = rc @ base @ (rz @ ry).T
    return rotation


def look_angles(rotation: ArrayLike) -> tuple[float, float, float]:
    """Return the yaw, pitch and roll of a laser-to-camera rotation; inverts :func:`look_rotation`.

    Args:
        rotation: Rotation from the laser frame to the optical frame, shape (3, 3).

    Returns:
        Yaw (left), pitch (down) and roll (rad); yaw and roll in (-pi, pi], pitch in
        [-pi/2, pi/2].
    """
    r = _matrix(rotation, (3, 3), "rotation")
    axis = r[2]  # the optical axis in the laser frame: R.T @ (0, 0, 1)
    yaw = float(np.arctan2(axis[1], axis[0]))
    pitch = float(-np.arcsin(np.clip(axis[2], -1.0, 1.0)))
    unrolled = look_rotation(yaw, pitch, 0.0)
    rc = r @ unrolled.T
    roll = float(np.arctan2(rc[1, 0], rc[0, 0]))
    return yaw, pitch, roll


@dataclass(frozen=True)
class Extrinsics:
    """Where the camera is relative to the laser.

    Attributes:
        rotation: Rotation R from the laser frame to the camera's optical frame, shape (3, 3).
        translation: Translation t (m), shape (3,): ``p_camera = R @ p_laser + t``.
    """

    rotation: NDArray[np.float64]
    translation: NDArray[np.float64]

    def __post_init__(self) -> None:
        r = _matrix(self.rotation, (3, 3), "extrinsics rotation")
        if not np.allclose(r @ r.T, np.eye(3), atol=1e-6) or np.linalg.det(r) < 0:
            msg = (
                "extrinsics rotation must be a rotation matrix (orthonormal, det +1), "
                f"got {r.tolist()}"
            )
            raise ConfigError(msg)
        object.__setattr__(self, "rotation", r)
        t = _matrix(np.asarray(self.translation).reshape(-1), (3,), "extrinsics translation")
        object.__setattr__(self, "translation", t)

    @classmethod
    def from_mount(cls, position: ArrayLike, rotation: ArrayLike) -> Extrinsics:
        """Return the extrinsics of a camera at a position with a rotation.

        Args:
            position: Camera centre in the laser frame (m), shape (3,).
            rotation: Laser to optical frame, as from :func:`look_rotation`, shape (3, 3).

        Returns:
            The extrinsics.
        """
        r = np.asarray(rotation, np.float64)
        return cls(r, -r @ np.asarray(position, np.float64).reshape(3))

    @cached_property
    def rotation_vector(self) -> NDArray[np.float64]:
        """The rotation as OpenCV's Rodrigues vector, shape (3, 1) (computed once)."""
        cv2 = _cv2()
        rvec, _ = cv2.Rodrigues(self.rotation)
        return np.asarray(rvec, np.float64)

    @property
    def camera_position(self) -> NDArray[np.float64]:
        """The camera's centre in the laser frame (m), shape (3,)."""
        position: NDArray[np.float64] = -self.rotation.T @ self.translation
        return position


@dataclass(frozen=True)
class Calibration:
    """A camera and its pose relative to the laser: all that auto-labelling needs to know.

    Attributes:
        camera: The intrinsics.
        extrinsics: Laser to camera.
        laser_height_m: Height of the scan plane above the floor (m).
        reprojection_error_px: RMS reprojection error of the intrinsic calibration (px), None if
            the camera was not calibrated from images.
        extrinsic_error_px: RMS reprojection error of the extrinsic calibration (px), or None.
    """

    camera: Camera
    extrinsics: Extrinsics
    laser_height_m: float = 0.3
    reprojection_error_px: float | None = None
    extrinsic_error_px: float | None = None

    def __post_init__(self) -> None:
        height = self.laser_height_m
        if isinstance(height, bool) or not np.isfinite(height) or height < 0.0:
            msg = f"laser_height_m must be a finite height >= 0 (m), got {height!r}"
            raise ConfigError(msg)
        object.__setattr__(self, "laser_height_m", float(height))
        for name in ("reprojection_error_px", "extrinsic_error_px"):
            value = getattr(self, name)
            if value is None:
                continue
            if isinstance(value, bool) or not np.isfinite(value) or value < 0.0:
                msg = f"{name} must be None or a finite error >= 0 (px), got {value!r}"
                raise ConfigError(msg)
            object.__setattr__(self, name, float(value))

    def to_camera(self, points: ArrayLike) -> NDArray[np.float64]:
        """Transform laser-frame points (n, 3) to the camera's optical frame (n, 3)."""
        p = np.asarray(points, np.float64).reshape(-1, 3)
        out: NDArray[np.float64] = p @ self.extrinsics.rotation.T + self.extrinsics.translation
        return out

    def project(self, points: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """Project laser-frame 3D points into the image.

        Args:
            points: Points in the laser frame (m), shape (n, 3); the scan plane is z = 0.

        Returns:
            Pixel coordinates u, v, shape (n, 2) (finite; meaningless where not valid), and
            whether each point is in front of the camera, within the lens model's one-to-one
            range (:attr:`Camera.max_radius`) and inside the image, shape (n,).
        """
        p = np.asarray(points, np.float64).reshape(-1, 3)
        n = p.shape[0]
        uv = np.zeros((n, 2))
        camera_points = self.to_camera(p)
        depth = camera_points[:, 2]
        front = np.isfinite(depth) & (depth > MIN_DEPTH_M)
        radius = self.camera.max_radius
        if np.isfinite(radius):
            off_axis = np.hypot(camera_points[:, 0], camera_points[:, 1])
            front &= off_axis < radius * np.where(front, depth, 0.0)
        if front.any():
            projected, _ = _cv2().projectPoints(
                p[front].reshape(-1, 1, 3),
                self.extrinsics.rotation_vector,
                self.extrinsics.translation,
                self.camera.matrix,
                self.camera.distortion,
            )
            uv[front] = projected.reshape(-1, 2)
        uv[~np.isfinite(uv)] = 0.0
        inside = (
            front
            & (uv[:, 0] >= 0.0)
            & (uv[:, 0] <= self.camera.width - 1)
            & (uv[:, 1] >= 0.0)
            & (uv[:, 1] <= self.camera.height - 1)
        )
        return uv, inside

    def project_scan_points(
        self, x: ArrayLike, y: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """Project points of the scan plane (laser frame x, y; z = 0) into the image.

        Args:
            x: Laser-frame x (m), shape (n,).
            y: Laser-frame y (m), shape (n,).

        Returns:
            As :meth:`project`.
        """
        xs = np.asarray(x, np.float64).reshape(-1)
        ys = np.asarray(y, np.float64).reshape(-1)
        return self.project(np.column_stack([xs, ys, np.zeros_like(xs)]))
