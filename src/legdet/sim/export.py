"""Simulated recordings as ROS 2 bags: LaserScan messages with the ground truth beside them.

Topics: ``/scan`` (``sensor_msgs/LaserScan``, frame ``laser``), ``/robot_pose``
(``geometry_msgs/PoseStamped``, the laser's pose in frame ``map`` at the start of each sweep),
``/people`` and ``/legs`` (``geometry_msgs/PoseArray`` in frame ``map``: each person's position,
and every visible leg cross-section at laser height, left before right). All stamps are the
scans' stamps.

With a camera (:mod:`legdet.sim.camera`), the bag is also a labelling recording (the layout that
``legdet autolabel`` reads, ``docs/formats.md``): ``/camera/image/compressed``
(``sensor_msgs/CompressedImage``, JPEG, frame ``camera``) and ``/sim/keypoints``
(``geometry_msgs/PoseArray``, frame ``laser``: 4 poses per person, left knee, right knee, left
ankle, right ankle; position = the true 3D point in the laser frame, orientation identity), one
each per scan, stamped :data:`~legdet.sim.camera.IMAGE_DELAY_S` after the scan. ``frame_drop``
leaves out a seeded random share of the images (with their keypoints), as a real camera drops
frames, so that the labeller's count of unmatched scans has something to count.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from functools import partial
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from legdet.errors import ConfigError, DataFileError
from legdet.io.bags import LASERSCAN, BagFormat, BagTopic, MessageBuilder, write_bag
from legdet.sensors.camera import Calibration
from legdet.sim.camera import IMAGE_DELAY_S, render_image, truth_keypoints
from legdet.sim.recording import Recording

__all__ = [
    "IMAGE_TOPIC",
    "JPEG_QUALITY",
    "KEYPOINTS_TOPIC",
    "check_frame_drop",
    "kept_frames",
    "write_recording_bag",
]

IMAGE_TOPIC = "/camera/image/compressed"
"""Topic of the simulated camera's images."""
KEYPOINTS_TOPIC = "/sim/keypoints"
"""Topic of the true knees and ankles at each image's time."""
JPEG_QUALITY = 90
"""JPEG quality of the simulated images (0-100)."""


def _header(types: Mapping[str, Any], seq: int | None, stamp_ns: int, frame: str) -> object:
    sec, nanosec = divmod(stamp_ns, 1_000_000_000)
    fields: dict[str, Any] = {
        "stamp": types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec),
        "frame_id": frame,
    }
    if seq is not None:
        fields["seq"] = seq
    return types["std_msgs/msg/Header"](**fields)


def _pose(types: Mapping[str, Any], x: float, y: float, yaw: float) -> object:
    return types["geometry_msgs/msg/Pose"](
        position=types["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=0.0),
        orientation=types["geometry_msgs/msg/Quaternion"](
            x=0.0, y=0.0, z=math.sin(yaw / 2.0), w=math.cos(yaw / 2.0)
        ),
    )


def _scan(types: Mapping[str, Any], seq: int | None, *, rec: Recording, k: int, t: int) -> object:
    spec = rec.sensor
    return types[LASERSCAN](
        header=_header(types, seq, t, "laser"),
        angle_min=spec.angle_min,
        angle_max=spec.angle_min + (spec.n_beams - 1) * spec.angle_increment,
        angle_increment=spec.angle_increment,
        time_increment=spec.time_increment,
        scan_time=spec.scan_time,
        range_min=spec.range_min,
        range_max=spec.range_max,
        ranges=np.asarray(rec.ranges[k], np.float32),
        intensities=np.zeros(0, np.float32),
    )


def _robot(
    types: Mapping[str, Any], seq: int | None, *, pose: NDArray[np.float64], t: int
) -> object:
    return types["geometry_msgs/msg/PoseStamped"](
        header=_header(types, seq, t, "map"), pose=_pose(types, pose[0], pose[1], pose[2])
    )


def _poses(types: Mapping[str, Any], seq: int | None, *, xy: NDArray[np.float64], t: int) -> object:
    return types["geometry_msgs/msg/PoseArray"](
        header=_header(types, seq, t, "map"), poses=[_pose(types, x, y, 0.0) for x, y in xy]
    )


def _image(
    types: Mapping[str, Any], seq: int | None, *, rec: Recording, k: int, t: int, cal: Calibration
) -> object:
    ok, jpeg = cv2.imencode(
        ".jpg", render_image(rec, k, cal), [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY]
    )
    if not ok:
        msg = f"recording {rec.scenario}: cannot encode the image of scan {k} as JPEG"
        raise DataFileError(msg)
    return types["sensor_msgs/msg/CompressedImage"](
        header=_header(types, seq, t, "camera"),
        format="jpeg",
        data=np.asarray(jpeg, np.uint8).reshape(-1),
    )


def _keypoints(
    types: Mapping[str, Any], seq: int | None, *, rec: Recording, k: int, t: int
) -> object:
    points = truth_keypoints(rec, k).reshape(-1, 3)
    identity = types["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)
    poses = [
        types["geometry_msgs/msg/Pose"](
            position=types["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=float(z)),
            orientation=identity,
        )
        for x, y, z in points
    ]
    return types["geometry_msgs/msg/PoseArray"](header=_header(types, seq, t, "laser"), poses=poses)


def check_frame_drop(frame_drop: float) -> None:
    """Refuse a share of left-out images outside [0, 1): call it before any work.

    Args:
        frame_drop: Share of images left out.

    Raises:
        ConfigError: If ``frame_drop`` is not in [0, 1).
    """
    if not 0.0 <= frame_drop < 1.0:
        msg = f"frame_drop {frame_drop}: expected a share of images left out in [0, 1)"
        raise ConfigError(msg)


def kept_frames(n_scans: int, frame_drop: float, seed: int) -> NDArray[np.bool_]:
    """Return which scans get an image: all but a seeded random share ``frame_drop``.

    Args:
        n_scans: Number of scans.
        frame_drop: Share of images left out, in [0, 1).
        seed: Seed of the draw.

    Returns:
        Whether each scan has its image, shape (n_scans,).

    Raises:
        ConfigError: If ``frame_drop`` is not in [0, 1).
    """
    check_frame_drop(frame_drop)
    kept: NDArray[np.bool_] = np.random.default_rng([seed, 7]).random(n_scans) >= frame_drop
    return kept


def write_recording_bag(
    recording: Recording,
    path: Path,
    fmt: BagFormat = "db3",
    *,
    camera: Calibration | None = None,
    frame_drop: float = 0.0,
    seed: int = 0,
) -> None:
    """Write a recording as a ROS 2 bag (or a ROS 1 ``.bag``), atomically.

    Args:
        recording: The recording.
        path: A bag folder for ROS 2 (``db3`` or ``mcap``) or a ``.bag`` file for ``ros1``.
        fmt: ``db3``, ``mcap`` or ``ros1``.
        camera: The simulated camera (e.g. :func:`legdet.sim.camera.sim_calibration`); with it
            the bag also holds the images and the true keypoints.
        frame_drop: Share of images (and their keypoints) left out, in [0, 1).
        seed: Seed of the frames dropped.

    Raises:
        ConfigError: If ``frame_drop`` is not in [0, 1).
        DataFileError: If the bag cannot be written.
    """
    r = recording
    stamps = [round(float(s) * 1e9) for s in r.stamp]
    rows = [np.flatnonzero(r.person_scan == k) for k in range(r.n_scans)]

    def scans() -> Iterator[tuple[int, MessageBuilder]]:
        for k, t in enumerate(stamps):
            yield t, partial(_scan, rec=r, k=k, t=t)

    def robot() -> Iterator[tuple[int, MessageBuilder]]:
        for k, t in enumerate(stamps):
            yield t, partial(_robot, pose=r.robot_pose[k], t=t)

    def people() -> Iterator[tuple[int, MessageBuilder]]:
        for k, t in enumerate(stamps):
            yield t, partial(_poses, xy=r.person_xy[rows[k]], t=t)

    def legs() -> Iterator[tuple[int, MessageBuilder]]:
        for k, t in enumerate(stamps):
            xy = r.leg_xy[rows[k]][r.leg_visible[rows[k]]]
            yield t, partial(_poses, xy=xy.reshape(-1, 2), t=t)

    topics = [
        BagTopic("/scan", LASERSCAN, scans()),
        BagTopic("/robot_pose", "geometry_msgs/msg/PoseStamped", robot()),
        BagTopic("/people", "geometry_msgs/msg/PoseArray", people()),
        BagTopic("/legs", "geometry_msgs/msg/PoseArray", legs()),
    ]
    if camera is not None:
        kept = np.flatnonzero(kept_frames(r.n_scans, frame_drop, seed)).tolist()
        delay_ns = round(IMAGE_DELAY_S * 1e9)

        def images() -> Iterator[tuple[int, MessageBuilder]]:
            for k in kept:
                t = stamps[k] + delay_ns
                yield t, partial(_image, rec=r, k=k, t=t, cal=camera)

        def keypoints() -> Iterator[tuple[int, MessageBuilder]]:
            for k in kept:
                t = stamps[k] + delay_ns
                yield t, partial(_keypoints, rec=r, k=k, t=t)

        topics += [
            BagTopic(IMAGE_TOPIC, "sensor_msgs/msg/CompressedImage", images()),
            BagTopic(KEYPOINTS_TOPIC, "geometry_msgs/msg/PoseArray", keypoints()),
        ]
    write_bag(path, topics, fmt, overwrite=True)
