"""The simulator's keypoint detector: the true knees and ankles, projected and made imperfect.

:class:`SyntheticPose` projects each simulated person's true knees and ankles (``Frame.truth``,
laser frame) into the calibrated camera and turns them into what a pose model would report:

- **noise**: Gaussian pixel noise on each keypoint, independent per axis, with standard
  deviation ``keypoint_noise_px * keypoint_noise_distance_m / depth`` (depth = distance along
  the camera's axis). A pose model's error is roughly a fixed fraction of the person's size in
  the image, and that size shrinks as 1 / depth, so near people get larger pixel errors;
- **misses**: a person in view is not found with ``person_miss_prob``; a keypoint is not found
  (confidence 0) with ``keypoint_miss_prob``;
- **occlusion**: a keypoint is hidden (confidence 0) when another person's shin (the knee to
  ankle segment, ``occlusion_leg_width_m`` wide as seen at its depth) covers it in the image and
  is nearer to the camera. Missed people still hide others;
- **false people**: a Poisson number (mean ``false_people_per_frame``) of people who are not
  there, standing at random places 1-8 m from the camera in its field of view;
- **out of view**: keypoints behind the camera or (after noise) outside the image get
  confidence 0; a person with no leg keypoint left is not returned.

Only the knees and ankles (COCO 13-16) are reported; the other 13 keypoints get confidence 0.
A found keypoint's confidence is ``b * exp(-|z|^2 / 16)``, where ``z`` is its noise in standard
deviations (so poorly placed keypoints are less confident) and ``b`` is drawn from Beta(9, 1)
(mean 0.9) for real people and Beta(3, 3) (mean 0.5) for false ones; a person's score is the
mean of its non-zero leg confidences.

The random draws for a frame come from a generator seeded by ``(seed, the frame's stamp in
ns)``: the same seed gives the same keypoints for a frame whatever the order or the subset of
frames detected.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from legdet.autolabel.keypoints import LEFT_KNEE, Frame, Keypoints
from legdet.config import AutolabelConfig
from legdet.errors import ConfigError, LegdetError
from legdet.sensors.camera import MIN_DEPTH_M, Calibration

__all__ = ["FALSE_PERSON_RANGE_M", "SyntheticPose"]

FALSE_PERSON_RANGE_M = (1.0, 8.0)
"""False people stand this far from the camera, horizontally (m)."""

_KNEE_HEIGHT_M, _ANKLE_HEIGHT_M, _HALF_STANCE_M = 0.5, 0.08, 0.1
"""The legs of a false person: knee and ankle above the floor, feet half apart (m)."""

_CONFIDENCE_BETA = {True: (9.0, 1.0), False: (3.0, 3.0)}
"""Beta(a, b) of the base confidence of real (True) and false (False) people."""

_TRIES = 16
"""Places tried for each false person before giving up (those not in view are redrawn)."""

# Truth order (L knee, R knee, L ankle, R ankle) is COCO 13..16; a shin joins a knee to an ankle.
_SHIN_KNEE, _SHIN_ANKLE = np.array([0, 1]), np.array([2, 3])


class SyntheticPose:
    """Keypoints from the simulator's truth, with noise, misses, occlusion and false people.

    Args:
        calibration: The camera the keypoints are seen with.
        config: The noise settings (``keypoint_noise_px``, ``keypoint_noise_distance_m``,
            ``keypoint_miss_prob``, ``person_miss_prob``, ``false_people_per_frame``,
            ``occlusion_leg_width_m``).
        seed: Seed of the random draws, >= 0.

    Raises:
        ConfigError: If the seed is negative.
    """

    name = "synthetic"

    def __init__(self, calibration: Calibration, config: AutolabelConfig, seed: int = 0) -> None:
        if seed < 0:
            msg = f"synthetic keypoints: seed must be >= 0, got {seed}"
            raise ConfigError(msg)
        self.calibration = calibration
        self.config = config
        self.seed = seed

    def detect(self, frame: Frame) -> Keypoints:
        """Return what a pose model would report for the frame's true people.

        Args:
            frame: A simulator frame; only its ``truth`` and ``stamp`` are used.

        Returns:
            The people found (real ones first, then false ones), in image pixels.

        Raises:
            LegdetError: If the frame has no truth (it is not from the simulator).
        """
        if frame.truth is None:
            msg = (
                f"synthetic keypoints: the frame at stamp {frame.stamp} has no true knees and "
                "ankles (Frame.truth); they come only from the simulator: use the mediapipe or "
                "onnx backend for real images"
            )
            raise LegdetError(msg)
        if not np.isfinite(frame.stamp):
            msg = f"synthetic keypoints: the frame's stamp must be finite, got {frame.stamp}"
            raise LegdetError(msg)
        stamp_ns = round(frame.stamp * 1e9) % 2**63
        rng = np.random.default_rng([self.seed, stamp_ns])
        truth = frame.truth
        n = truth.shape[0]
        uv, depth, projected, _ = self._project(truth)
        hidden = self._occluded(uv, depth, projected)
        found = rng.random(n) >= self.config.person_miss_prob
        real = self._observe(
            uv[found], depth[found], projected[found], hidden[found], rng, is_real=True
        )
        n_false = int(rng.poisson(self.config.false_people_per_frame))
        false = [self._false_person(rng) for _ in range(n_false)]
        return Keypoints.concatenate([real, *false])

    def _project(
        self, legs: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_], NDArray[np.bool_]]:
        """Project legs (n, 4, 3) into the image.

        Returns:
            Pixels (n, 4, 2); depths (n, 4) (m); whether each pixel is meaningful (in front of
            the camera and within the lens model's range), even if outside the image (n, 4);
            whether each is inside the image (n, 4).
        """
        n = legs.shape[0]
        uv, valid = self.calibration.project(legs.reshape(-1, 3))
        camera_points = self.calibration.to_camera(legs.reshape(-1, 3))
        depth = np.where(np.isfinite(camera_points[:, 2]), camera_points[:, 2], 0.0)
        off_axis = np.hypot(camera_points[:, 0], camera_points[:, 1])
        radius = self.calibration.camera.max_radius
        projected = (depth > MIN_DEPTH_M) & (off_axis < radius * np.maximum(depth, MIN_DEPTH_M))
        shape = (n, 4)
        return (
            uv.reshape(n, 4, 2),
            depth.reshape(shape),
            projected.reshape(shape),
            valid.reshape(shape),
        )

    def _occluded(
        self, uv: NDArray[np.float64], depth: NDArray[np.float64], projected: NDArray[np.bool_]
    ) -> NDArray[np.bool_]:
        """Return whether each keypoint (n, 4) is behind another person's shin in the image."""
        n = uv.shape[0]
        if n < 2:
            return np.zeros((n, 4), bool)
        point, point_depth = uv.reshape(-1, 2), depth.reshape(-1)
        owner = np.repeat(np.arange(n), 4)
        a, b = uv[:, _SHIN_KNEE].reshape(-1, 2), uv[:, _SHIN_ANKLE].reshape(-1, 2)
        depth_a, depth_b = depth[:, _SHIN_KNEE].reshape(-1), depth[:, _SHIN_ANKLE].reshape(-1)
        shin_owner = np.repeat(np.arange(n), 2)
        ab = b - a
        length2 = np.maximum((ab**2).sum(axis=1), 1e-12)
        t = np.clip(((point[:, None] - a[None]) * ab[None]).sum(axis=2) / length2, 0.0, 1.0)
        nearest = a[None] + t[..., None] * ab[None]
        distance = np.linalg.norm(point[:, None] - nearest, axis=2)
        shin_depth = depth_a[None] + t * (depth_b - depth_a)[None]
        in_front = (projected[:, _SHIN_KNEE] & projected[:, _SHIN_ANKLE]).reshape(-1)
        focal = float(self.calibration.camera.matrix[0, 0])
        half_width = focal * self.config.occlusion_leg_width_m / 2.0 / np.maximum(shin_depth, 1e-9)
        covers = (
            (owner[:, None] != shin_owner[None])
            & in_front[None]
            & (distance <= half_width)
            & (shin_depth < point_depth[:, None])
        )
        hidden: NDArray[np.bool_] = covers.any(axis=1).reshape(n, 4)
        return hidden

    def _observe(
        self,
        uv: NDArray[np.float64],
        depth: NDArray[np.float64],
        projected: NDArray[np.bool_],
        hidden: NDArray[np.bool_],
        rng: np.random.Generator,
        *,
        is_real: bool,
    ) -> Keypoints:
        """Add noise, misses and confidences to projected legs (m, 4); drop people unseen."""
        config, camera = self.config, self.calibration.camera
        m = uv.shape[0]
        sigma = np.where(
            projected,
            config.keypoint_noise_px * config.keypoint_noise_distance_m / np.maximum(depth, 1e-9),
            0.0,
        )
        z = rng.standard_normal((m, 4, 2))
        xy = uv + sigma[..., None] * z
        inside = (
            (xy[..., 0] >= 0.0)
            & (xy[..., 0] <= camera.width - 1)
            & (xy[..., 1] >= 0.0)
            & (xy[..., 1] <= camera.height - 1)
        )
        kept = rng.random((m, 4)) >= config.keypoint_miss_prob
        seen = projected & inside & ~hidden & kept
        base = rng.beta(*_CONFIDENCE_BETA[is_real], size=(m, 4))
        confidence = np.where(seen, base * np.exp(-(z**2).sum(axis=2) / 16.0), 0.0)
        person = seen.any(axis=1)
        count = person.sum()
        all_xy = np.zeros((count, 17, 2))
        all_xy[:, LEFT_KNEE : LEFT_KNEE + 4] = xy[person]
        all_confidence = np.zeros((count, 17))
        all_confidence[:, LEFT_KNEE : LEFT_KNEE + 4] = confidence[person]
        score = confidence[person].sum(axis=1) / seen[person].sum(axis=1)
        return Keypoints(all_xy, np.clip(all_confidence, 0.0, 1.0), np.clip(score, 0.0, 1.0))

    def _false_person(self, rng: np.random.Generator) -> Keypoints:
        """Return one person who is not there, standing somewhere in view (or nobody)."""
        camera, extrinsics = self.calibration.camera, self.calibration.extrinsics
        position = extrinsics.camera_position
        axis = extrinsics.rotation.T @ np.array([0.0, 0.0, 1.0])
        half_fov = np.arctan(camera.width / 2.0 / camera.matrix[0, 0])
        distance = rng.uniform(*FALSE_PERSON_RANGE_M, size=_TRIES)
        bearing = np.arctan2(axis[1], axis[0]) + rng.uniform(-half_fov, half_fov, size=_TRIES)
        facing = rng.uniform(0.0, 2.0 * np.pi, size=_TRIES)
        centre = position[:2] + distance[:, None] * np.column_stack(
            [np.cos(bearing), np.sin(bearing)]
        )
        side = _HALF_STANCE_M * np.column_stack([-np.sin(facing), np.cos(facing)])
        feet = np.stack([centre + side, centre - side], axis=1)  # (tries, 2 legs: L, R, 2)
        floor = -self.calibration.laser_height_m
        legs = np.concatenate(
            [
                np.concatenate([feet, np.full((_TRIES, 2, 1), floor + _KNEE_HEIGHT_M)], axis=2),
                np.concatenate([feet, np.full((_TRIES, 2, 1), floor + _ANKLE_HEIGHT_M)], axis=2),
            ],
            axis=1,
        )  # (tries, 4: L knee, R knee, L ankle, R ankle, 3)
        uv, depth, projected, valid = self._project(legs)
        in_view = np.flatnonzero(valid.all(axis=1))
        if in_view.size == 0:
            return Keypoints.empty()
        i = in_view[:1]
        return self._observe(
            uv[i], depth[i], projected[i], np.zeros((1, 4), bool), rng, is_real=False
        )
