"""Simulated recordings as ROS 2 bags: LaserScan messages with the ground truth beside them.

Topics: ``/scan`` (``sensor_msgs/LaserScan``, frame ``laser``), ``/robot_pose``
(``geometry_msgs/PoseStamped``, the laser's pose in frame ``map`` at the start of each sweep),
``/people`` and ``/legs`` (``geometry_msgs/PoseArray`` in frame ``map``: each person's position,
and every visible leg cross-section at laser height, left before right). All stamps are the
scans' stamps.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from legdet.io.bags import LASERSCAN, BagFormat, BagTopic, MessageBuilder, write_bag
from legdet.sim.recording import Recording

__all__ = ["write_recording_bag"]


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


def write_recording_bag(recording: Recording, path: Path, fmt: BagFormat = "db3") -> None:
    """Write a recording as a ROS 2 bag (or a ROS 1 ``.bag``), atomically.

    Args:
        recording: The recording.
        path: A bag folder for ROS 2 (``db3`` or ``mcap``) or a ``.bag`` file for ``ros1``.
        fmt: ``db3``, ``mcap`` or ``ros1``.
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

    write_bag(
        path,
        [
            BagTopic("/scan", LASERSCAN, scans()),
            BagTopic("/robot_pose", "geometry_msgs/msg/PoseStamped", robot()),
            BagTopic("/people", "geometry_msgs/msg/PoseArray", people()),
            BagTopic("/legs", "geometry_msgs/msg/PoseArray", legs()),
        ],
        fmt,
        overwrite=True,
    )
