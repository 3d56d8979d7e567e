"""The simulator's camera: where it sits on the robot, what it sees, the true keypoints.

Like the paper's Jetson TX2 camera it is mounted on top of the laser and looks forward:

* 640 x 480 pixels, square pixels, principal point at the centre, no lens distortion, horizontal
  field of view :data:`CAMERA_FOV_DEG` (70 deg; vertical 55.4 deg);
* its centre :data:`CAMERA_POSITION_M` in the laser frame: 0.50 m above the scan plane (0.80 m
  above the floor) and 5 cm behind the laser;
* pitched :data:`CAMERA_PITCH_DEG` (15 deg) down, so that from 1 m (ankles 36 deg below the
  camera's horizon) to 8 m (knees of the tallest people 2 deg below it) people's knees and ankles
  are in the image (:func:`sim_calibration`; the tests check it by projection).

Images are taken :data:`IMAGE_DELAY_S` after the scan's stamp (the start of its sweep): the
scan/image pairing has to bridge it, as on a real robot. The truth at the image time is
interpolated linearly between the recording's scans (people's keypoints and the laser pose).

:func:`render_image` draws a cheap but recognisable picture with OpenCV: ceiling, a floor with a
1 m grid in the world frame, walls and objects as shaded vertical faces of fixed heights
(:data:`OBJECT_HEIGHT_M`) and people as filled shins, thighs, torso and head, all painted far to
near. It is meant for overlays and the bag format, not for a pose model.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from legdet.errors import ConfigError
from legdet.sensors.camera import Calibration, Camera, Extrinsics, look_rotation
from legdet.sim.people import LASER_HEIGHT_M
from legdet.sim.recording import Recording
from legdet.sim.world import ObjectClass

__all__ = [
    "CAMERA_FOV_DEG",
    "CAMERA_PITCH_DEG",
    "CAMERA_POSITION_M",
    "CAMERA_SIZE_PX",
    "IMAGE_DELAY_S",
    "OBJECT_HEIGHT_M",
    "image_stamp",
    "perturb_calibration",
    "render_image",
    "sim_calibration",
    "truth_keypoints",
]

CAMERA_SIZE_PX = (640, 480)
"""Image width and height (px), those of the paper's Jetson TX2 camera."""
CAMERA_FOV_DEG = 70.0
"""Horizontal field of view (deg)."""
CAMERA_POSITION_M = (-0.05, 0.0, 0.5)
"""Camera centre in the laser frame (m): 5 cm behind the laser, 0.5 m above the scan plane."""
CAMERA_PITCH_DEG = 15.0
"""Downward tilt of the camera (deg)."""
IMAGE_DELAY_S = 0.01
"""An image is taken this long after its scan's stamp (s)."""

OBJECT_HEIGHT_M: dict[int, float] = {
    ObjectClass.WALL: 2.5,
    ObjectClass.BOX: 0.8,
    ObjectClass.POLE: 1.2,
    ObjectClass.FURNITURE_LEG: 0.6,
    ObjectClass.BIN: 0.6,
}
"""Height of each kind of static object in the picture (m); others are 1 m tall."""

_COLOUR: dict[int, tuple[int, int, int]] = {  # BGR
    ObjectClass.WALL: (196, 204, 210),
    ObjectClass.BOX: (60, 105, 165),
    ObjectClass.POLE: (150, 150, 150),
    ObjectClass.FURNITURE_LEG: (40, 60, 95),
    ObjectClass.BIN: (80, 140, 80),
}
_CEILING = (236, 236, 236)
_FLOOR = (112, 122, 128)
_GRID = (92, 100, 106)
_SKIN = (140, 170, 215)
_SHIRTS = (
    (170, 80, 40),
    (40, 40, 170),
    (60, 150, 60),
    (40, 160, 200),
    (150, 60, 150),
    (90, 90, 90),
)
_TROUSERS = ((70, 50, 30), (40, 40, 40), (110, 90, 60), (60, 60, 100))
_NEAR_M = 0.1
_FAR_FLOOR_M = 60.0
_GRID_REACH_M = 15.0
_SHIN_M, _THIGH_M, _TORSO_M, _HEAD_M = 0.13, 0.16, 0.38, 0.11
_SHIFT = 2  # sub-pixel bits of the drawing calls
_LIMIT = 2.0**14  # clamp of drawing coordinates (px)


def sim_calibration(
    *,
    horizontal_fov_deg: float = CAMERA_FOV_DEG,
    position_m: ArrayLike = CAMERA_POSITION_M,
    pitch_deg: float = CAMERA_PITCH_DEG,
    yaw_deg: float = 0.0,
    roll_deg: float = 0.0,
    size_px: tuple[int, int] = CAMERA_SIZE_PX,
    laser_height_m: float = LASER_HEIGHT_M,
) -> Calibration:
    """Return the calibration of the simulator's camera (by default the one described above).

    Args:
        horizontal_fov_deg: Horizontal field of view (deg).
        position_m: Camera centre in the laser frame (m), shape (3,).
        pitch_deg: Downward tilt (deg).
        yaw_deg: Turn to the left (deg).
        roll_deg: Roll about the viewing direction (deg).
        size_px: Image width and height (px).
        laser_height_m: Height of the scan plane above the floor (m).

    Returns:
        The exact calibration (no reprojection errors: nothing was estimated).
    """
    camera = Camera.from_fov(size_px[0], size_px[1], horizontal_fov_deg)
    rotation = look_rotation(math.radians(yaw_deg), math.radians(pitch_deg), math.radians(roll_deg))
    return Calibration(camera, Extrinsics.from_mount(position_m, rotation), laser_height_m)


def perturb_calibration(
    calibration: Calibration, rotation_error_deg: float, translation_error_m: float, seed: int = 0
) -> Calibration:
    """Return a calibration whose extrinsics are off by a given rotation and translation.

    The camera is turned by ``rotation_error_deg`` about a random axis and moved by
    ``translation_error_m`` in a random direction (both drawn from ``seed``): what a labeller
    with an imperfect extrinsic calibration believes. Intrinsics stay exact.

    Args:
        calibration: The true calibration.
        rotation_error_deg: Angle of the rotation error (deg), >= 0.
        translation_error_m: Length of the error of the camera's position (m), >= 0.
        seed: Seed of the two directions.

    Returns:
        The perturbed calibration.

    Raises:
        ConfigError: If an error size is negative or not finite.
    """
    for name, value in (("rotation", rotation_error_deg), ("translation", translation_error_m)):
        if not (math.isfinite(value) and value >= 0.0):
            msg = f"perturb_calibration: {name} error must be finite and >= 0, got {value}"
            raise ConfigError(msg)
    rng = np.random.default_rng(seed)
    axis, direction = rng.normal(size=(2, 3))
    axis /= np.linalg.norm(axis)
    direction /= np.linalg.norm(direction)
    turn, _ = cv2.Rodrigues(axis * math.radians(rotation_error_deg))
    rotation = turn @ calibration.extrinsics.rotation
    position = calibration.extrinsics.camera_position + translation_error_m * direction
    return Calibration(
        calibration.camera,
        Extrinsics.from_mount(position, rotation),
        calibration.laser_height_m,
        calibration.reprojection_error_px,
        calibration.extrinsic_error_px,
    )


def image_stamp(recording: Recording, k: int, delay_s: float = IMAGE_DELAY_S) -> float:
    """Return the time (s) of the image that goes with scan ``k``."""
    return float(recording.stamp[k]) + delay_s


def _neighbour(recording: Recording, k: int, delay_s: float) -> tuple[int, float]:
    """The other scan to interpolate with, and the weight of its values."""
    if not 0 <= k < recording.n_scans:
        msg = f"recording {recording.scenario}: no scan {k} (it has {recording.n_scans})"
        raise ConfigError(msg)
    if recording.n_scans < 2 or delay_s == 0.0:
        return k, 0.0
    other = k + 1 if k + 1 < recording.n_scans else k - 1
    dt = float(recording.stamp[other] - recording.stamp[k])
    return other, delay_s / dt if dt else 0.0


def _pose_at(recording: Recording, k: int, delay_s: float) -> NDArray[np.float64]:
    other, w = _neighbour(recording, k, delay_s)
    a, b = recording.robot_pose[k], recording.robot_pose[other]
    dyaw = math.remainder(float(b[2] - a[2]), 2.0 * math.pi)
    return np.array([a[0] + w * (b[0] - a[0]), a[1] + w * (b[1] - a[1]), a[2] + w * dyaw])


def _world_keypoints(
    recording: Recording, k: int, delay_s: float
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Rows of scan k and their keypoints (world, (n, 5, 3)) at the image time."""
    rows = np.flatnonzero(recording.person_scan == k)
    points = recording.keypoints[rows].copy()
    other, w = _neighbour(recording, k, delay_s)
    if w and rows.size:
        rows_b = np.flatnonzero(recording.person_scan == other)
        ids_b = recording.person_id[rows_b]
        order = np.argsort(ids_b)
        ids = recording.person_id[rows]
        if ids_b.size:
            at = np.minimum(np.searchsorted(ids_b[order], ids), ids_b.size - 1)
            found = ids_b[order][at] == ids
            match = rows_b[order][at][found]
            points[found] += w * (recording.keypoints[match] - points[found])
    return rows, points


def _to_laser(points: NDArray[np.float64], pose: NDArray[np.float64]) -> NDArray[np.float64]:
    """World points (..., 3) (z above the floor) to the laser frame (z above the scan plane)."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    dx, dy = points[..., 0] - pose[0], points[..., 1] - pose[1]
    return np.stack([c * dx + s * dy, -s * dx + c * dy, points[..., 2] - LASER_HEIGHT_M], axis=-1)


def truth_keypoints(
    recording: Recording, k: int, *, delay_s: float = IMAGE_DELAY_S
) -> NDArray[np.float64]:
    """Return the true knees and ankles of the people of scan ``k`` at its image's time.

    Args:
        recording: The recording.
        k: Scan index.
        delay_s: Time of the image after the scan's stamp (s).

    Returns:
        Left knee, right knee, left ankle, right ankle of every person of the scan (in the
        recording's row order), in the laser frame at the image time (m; z above the scan plane,
        which is :data:`~legdet.sim.people.LASER_HEIGHT_M` above the floor), shape (n, 4, 3).

    Raises:
        ConfigError: If the recording has no scan ``k``.
    """
    _, points = _world_keypoints(recording, k, delay_s)
    return _to_laser(points[:, 1:5], _pose_at(recording, k, delay_s))


def _clip_polygon(poly: NDArray[np.float64]) -> NDArray[np.float64]:
    """Clip a convex polygon in the camera frame (m, 3) to depth >= the near plane."""
    out = []
    for i in range(poly.shape[0]):
        a, b = poly[i], poly[(i + 1) % poly.shape[0]]
        if a[2] >= _NEAR_M:
            out.append(a)
        if (a[2] >= _NEAR_M) != (b[2] >= _NEAR_M):
            u = (_NEAR_M - a[2]) / (b[2] - a[2])
            out.append(a + u * (b - a))
    return np.array(out).reshape(-1, 3)


def _shade(
    colours: NDArray[np.float64],
    depth: NDArray[np.float64],
    light: NDArray[np.float64] | float = 1.0,
) -> NDArray[np.float64]:
    """Colours (n, 3) dimmed with distance (m, (n,)) and by a light factor."""
    fade = light * (0.55 + 0.45 * np.exp(-np.asarray(depth) / 12.0))
    return np.minimum(255.0, np.asarray(colours, np.float64) * np.reshape(fade, (-1, 1)))


class _Painter:
    """Projects camera-frame geometry and paints it onto one image."""

    def __init__(self, calibration: Calibration) -> None:
        cam = calibration.camera
        self.camera = cam
        ceiling = np.array(_CEILING, np.uint8)
        self.image = np.ascontiguousarray(np.broadcast_to(ceiling, (cam.height, cam.width, 3)))
        self.focal = float(cam.matrix[0, 0])
        self.pinhole = not np.any(cam.distortion)

    def project(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """Camera-frame points (..., 3) to pixels (..., 2); meaningless behind the near plane."""
        flat = points.reshape(-1, 3)
        k = self.camera.matrix
        if self.pinhole:
            z = np.maximum(flat[:, 2], _NEAR_M)
            x, y = flat[:, 0] / z, flat[:, 1] / z
            uv = np.column_stack([k[0, 0] * x + k[0, 1] * y + k[0, 2], k[1, 1] * y + k[1, 2]])
        else:
            front = np.where(flat[:, 2:] >= _NEAR_M, flat, [0.0, 0.0, 1.0])
            uv, _ = cv2.projectPoints(
                front.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), k, self.camera.distortion
            )
        out: NDArray[np.float64] = np.clip(uv.reshape(*points.shape[:-1], 2), -_LIMIT, _LIMIT)
        return out

    def is_outside(self, uv: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Whether each item (its pixels (n, m, 2)) lies wholly beside the image."""
        w, h = self.camera.width, self.camera.height
        beside: NDArray[np.bool_] = (
            (uv[..., 0].max(-1) < 0)
            | (uv[..., 0].min(-1) > w)
            | (uv[..., 1].max(-1) < 0)
            | (uv[..., 1].min(-1) > h)
        )
        return beside

    def polygon(
        self,
        poly: NDArray[np.float64],
        colour: tuple[int, ...],
        uv: NDArray[np.float64] | None = None,
    ) -> None:
        """Fill a camera-frame polygon (m, 3), clipped to the near plane (``uv``: its pixels)."""
        if poly[:, 2].min() < _NEAR_M:
            poly, uv = _clip_polygon(poly), None
        if poly.shape[0] >= 3:
            pixels = self.project(poly) if uv is None else uv
            fixed = np.round(pixels * (1 << _SHIFT)).astype(np.int32)
            cv2.fillPoly(self.image, [fixed], colour, cv2.LINE_AA, _SHIFT)

    def limbs(
        self, uv: NDArray[np.float64], thickness: NDArray[np.int64], colours: NDArray[np.float64]
    ) -> None:
        """Thick lines: ends (n, 2, 2) px, thickness (n,) px, colours (n, 3)."""
        fixed = np.round(uv * (1 << _SHIFT)).astype(np.int32)
        for (p, q), t, c in zip(fixed.tolist(), thickness.tolist(), colours.tolist(), strict=True):
            cv2.line(self.image, p, q, c, t, cv2.LINE_AA, _SHIFT)


def _segments_in_front(
    a: NDArray[np.float64], b: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Camera-frame segments (ends (n, 3) each) cut to the near plane; those behind it dropped."""
    keep = (a[:, 2] >= _NEAR_M) | (b[:, 2] >= _NEAR_M)
    a, b = a[keep].copy(), b[keep].copy()
    swap = a[:, 2] < _NEAR_M
    a[swap], b[swap] = b[swap], a[swap].copy()
    behind = b[:, 2] < _NEAR_M
    u = (_NEAR_M - a[behind, 2]) / (b[behind, 2] - a[behind, 2])
    b[behind] = a[behind] + u[:, None] * (b[behind] - a[behind])
    return a, b


class _Scene:
    """World geometry seen from the camera at one robot pose."""

    def __init__(self, calibration: Calibration, pose: NDArray[np.float64]) -> None:
        self.calibration = calibration
        self.pose = pose
        c, s = math.cos(pose[2]), math.sin(pose[2])
        p = calibration.extrinsics.camera_position
        self.camera_xy = np.array([pose[0] + c * p[0] - s * p[1], pose[1] + s * p[0] + c * p[1]])

    def to_camera(self, world: NDArray[np.float64]) -> NDArray[np.float64]:
        """World points (..., 3), z above the floor, to the camera frame (..., 3)."""
        out = self.calibration.to_camera(_to_laser(world.reshape(-1, 3), self.pose))
        return out.reshape(world.shape)


def _floor(painter: _Painter, scene: _Scene) -> None:
    """The floor plane, and a 1 m grid of world lines around the robot."""
    x, y = scene.camera_xy
    r = _FAR_FLOOR_M
    quad = np.array(
        [[x + r, y + r, 0.0], [x + r, y - r, 0.0], [x - r, y - r, 0.0], [x - r, y + r, 0.0]]
    )
    painter.polygon(scene.to_camera(quad), _FLOOR)
    steps = np.arange(-_GRID_REACH_M, _GRID_REACH_M + 1.0)
    gx, gy = np.floor(x) + steps, np.floor(y) + steps
    zeros, lo, hi = np.zeros_like(steps), -_GRID_REACH_M, _GRID_REACH_M
    starts = np.concatenate(
        [np.column_stack([gx, y + lo + zeros, zeros]), np.column_stack([x + lo + zeros, gy, zeros])]
    )
    ends = np.concatenate(
        [np.column_stack([gx, y + hi + zeros, zeros]), np.column_stack([x + hi + zeros, gy, zeros])]
    )
    a, b = _segments_in_front(scene.to_camera(starts), scene.to_camera(ends))
    if a.shape[0]:
        uv = painter.project(np.stack([a, b], axis=1))
        n = uv.shape[0]
        painter.limbs(uv, np.ones(n, np.int64), np.tile(np.array(_GRID, np.float64), (n, 1)))


def _object_faces(
    recording: Recording, scene: _Scene
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Every static object as a vertical quad: camera-frame corners (n, 4, 3), colour, sort key.

    Walls are wall segments; a circle (a cylinder) is its silhouette facing the camera.
    """
    world = recording.world
    kinds = np.concatenate([world.line_class, world.circle_class]).astype(np.int64)
    height = np.array([OBJECT_HEIGHT_M.get(int(k), 1.0) for k in kinds])
    colour = np.array([_COLOUR.get(int(k), (128, 128, 128)) for k in kinds], np.float64)
    lines = world.lines
    circles = world.circles
    d = circles[:, :2] - scene.camera_xy
    dist = np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-9)
    side = np.column_stack([-d[:, 1], d[:, 0]]) / dist[:, None] * circles[:, 2:3]
    a = np.concatenate([lines[:, :2], circles[:, :2] - side])
    b = np.concatenate([lines[:, 2:], circles[:, :2] + side])
    n = a.shape[0]
    z0, z1 = np.zeros((n, 1)), height[:, None]
    quads = np.stack(
        [np.hstack([a, z0]), np.hstack([b, z0]), np.hstack([b, z1]), np.hstack([a, z1])], axis=1
    )
    cam = scene.to_camera(quads)
    wall = kinds == ObjectClass.WALL
    angle = np.arctan2(b[:, 1] - a[:, 1], b[:, 0] - a[:, 0])
    light = np.where(np.arange(n) < lines.shape[0], 0.75 + 0.25 * np.abs(np.cos(angle - 0.6)), 1.0)
    depth = np.where(wall, cam[:, :, 2].max(axis=1), cam[:, :, 2].mean(axis=1))
    around = np.concatenate([np.zeros(lines.shape[0], bool), dist <= circles[:, 2]])
    keep = (cam[:, :, 2].max(axis=1) >= _NEAR_M) & ~around  # not a cylinder around the camera
    key = depth + np.where(wall, 1e3, 0.0)  # walls behind everything else
    return cam[keep], _shade(colour, depth, light)[keep], key[keep]


def _people_limbs(
    recording: Recording, k: int, delay_s: float, scene: _Scene
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Every person's limbs: camera-frame ends (n_people, 6, 2, 3), widths (6,), colours."""
    rows, points = _world_keypoints(recording, k, delay_s)
    n = rows.size
    hip, knees, ankles = points[:, 0], points[:, 1:3], points[:, 3:5]
    sitting = recording.person_pose[rows] == 2
    height = np.where(sitting, 1.7, hip[:, 2] / 0.53)
    across = knees[:, 0, :2] - knees[:, 1, :2]
    norm = np.hypot(across[:, 0], across[:, 1])
    lateral = np.zeros((n, 3))
    lateral[:, :2] = 0.09 * across / np.maximum(norm, 1e-6)[:, None]
    up = np.zeros((n, 3))
    up[:, 2] = height
    limbs = np.stack(
        [
            np.stack([ankles[:, 0], knees[:, 0]], 1),
            np.stack([ankles[:, 1], knees[:, 1]], 1),
            np.stack([knees[:, 0], hip + lateral], 1),
            np.stack([knees[:, 1], hip - lateral], 1),
            np.stack([hip, hip + 0.29 * up], 1),
            np.stack([hip + 0.395 * up, hip + 0.40 * up], 1),
        ],
        axis=1,
    )
    widths = np.array([_SHIN_M, _SHIN_M, _THIGH_M, _THIGH_M, _TORSO_M, 2 * _HEAD_M])
    ids = recording.person_id[rows].astype(np.int64)
    shirt = np.array(_SHIRTS, np.float64)[ids % len(_SHIRTS)]
    trousers = np.array(_TROUSERS, np.float64)[(ids // len(_SHIRTS)) % len(_TROUSERS)]
    skin = np.tile(np.array(_SKIN, np.float64), (n, 1))
    colours = np.stack([trousers] * 4 + [shirt, skin], axis=1)
    return scene.to_camera(limbs), widths, colours


def render_image(
    recording: Recording, k: int, calibration: Calibration, *, delay_s: float = IMAGE_DELAY_S
) -> NDArray[np.uint8]:
    """Draw the camera's picture of scan ``k``'s scene at its image's time.

    Args:
        recording: The recording.
        k: Scan index.
        calibration: The camera (its size, intrinsics and pose relative to the laser).
        delay_s: Time of the image after the scan's stamp (s).

    Returns:
        The image, BGR, uint8, shape (height, width, 3).

    Raises:
        ConfigError: If the recording has no scan ``k``.
    """
    scene = _Scene(calibration, _pose_at(recording, k, delay_s))
    painter = _Painter(calibration)
    _floor(painter, scene)
    faces, face_colour, face_key = _object_faces(recording, scene)
    face_uv = painter.project(faces)
    outside = painter.is_outside(face_uv) & (faces[:, :, 2].min(axis=1) >= _NEAR_M)
    limbs, widths, limb_colour = _people_limbs(recording, k, delay_s, scene)
    person_depth = limbs[..., 2].reshape(limbs.shape[0], 12)
    person_uv = painter.project(limbs)
    person_ok = (person_depth.min(axis=1, initial=np.inf) >= _NEAR_M) & ~painter.is_outside(
        person_uv.reshape(limbs.shape[0], 12, 2)
    )
    # Paint far to near: (sort key, 0 face / 1 person, index).
    order = [(float(face_key[i]), 0, i) for i in np.flatnonzero(~outside)]
    order += [(float(person_depth[i].mean()), 1, i) for i in np.flatnonzero(person_ok)]
    for _, kind, i in sorted(order, reverse=True):
        if kind == 0:
            painter.polygon(faces[i], tuple(face_colour[i].tolist()), face_uv[i])
            continue
        depth = limbs[i, :, :, 2].mean(axis=1)
        thickness = np.clip(np.round(painter.focal * widths / depth), 1, 400).astype(np.int64)
        near_last = np.argsort(-depth, kind="stable")
        painter.limbs(
            person_uv[i][near_last],
            thickness[near_last],
            _shade(limb_colour[i], depth)[near_last],
        )
    return painter.image
