"""Poses of the laser over time, read from a bag: odometry for the tracker, poses for ground truth.

A pose topic carries ``geometry_msgs/PoseStamped`` or ``nav_msgs/Odometry`` messages; each gives
a planar pose ``(x, y, yaw)`` (yaw from the quaternion; roll and pitch are ignored) in the
message's frame. The pose is taken as the laser's pose: for odometry of a robot's base, a fixed
offset between base and laser is not applied (no tf), which shows up only as a small sideways
motion of the laser while the robot turns. A message's time is its header stamp, or the bag
receive time when the header stamp is zero. A scan takes the pose of the nearest stamp within a
tolerance (:meth:`Poses.at`); poses are not interpolated.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from legdet.errors import DataFileError
from legdet.io.bags import read_messages
from legdet.io.sync import nearest_by_stamp
from legdet.io.transforms import yaw_of

__all__ = ["POSE_TYPES", "Poses", "read_poses", "yaw_of"]

POSE_TYPES = ("geometry_msgs/msg/PoseStamped", "nav_msgs/msg/Odometry")
"""Message types a pose topic may carry."""


@dataclass(frozen=True)
class Poses:
    """Planar poses over time.

    Attributes:
        stamp: Time of each pose (s), shape (n,).
        pose: ``(x m, y m, yaw rad)`` of each, shape (n, 3); may hold NaN as the bag did.
        frame_id: Frame the poses are in (``odom``, ``map``).
    """

    stamp: NDArray[np.float64]
    pose: NDArray[np.float64]
    frame_id: str

    def __post_init__(self) -> None:
        stamp = np.array(self.stamp, np.float64).reshape(-1)
        pose = np.array(self.pose, np.float64).reshape(-1, 3)
        if stamp.size != pose.shape[0]:
            msg = f"poses: {stamp.size} stamps but {pose.shape[0]} poses"
            raise DataFileError(msg)
        stamp.setflags(write=False)
        pose.setflags(write=False)
        object.__setattr__(self, "stamp", stamp)
        object.__setattr__(self, "pose", pose)

    @property
    def n(self) -> int:
        """Number of poses."""
        return int(self.stamp.size)

    def at(
        self, stamps: ArrayLike, tolerance_s: float
    ) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """Return the pose of the nearest stamp for each of ``stamps``.

        Args:
            stamps: Times (s), shape (m,).
            tolerance_s: Largest time between a stamp and its pose (s).

        Returns:
            Poses, shape (m, 3), and whether each stamp has a pose within the tolerance
            (rows without one are zero).
        """
        query = np.asarray(stamps, np.float64).reshape(-1)
        nearest = nearest_by_stamp(self.stamp, query, tolerance_s)
        found = nearest >= 0
        poses = np.zeros((query.size, 3))
        poses[found] = self.pose[nearest[found]]
        return poses, found


def _planar(message: Any, where: str) -> tuple[float, str, tuple[float, float, float]]:  # noqa: ANN401 - a rosbags dataclass
    msgtype = str(getattr(message, "__msgtype__", type(message).__name__))
    if msgtype == POSE_TYPES[0]:
        pose = message.pose
    elif msgtype == POSE_TYPES[1]:
        pose = message.pose.pose
    else:
        msg = f"{where}: type {msgtype}; expected one of {', '.join(POSE_TYPES)}"
        raise DataFileError(msg)
    q = pose.orientation
    stamp = message.header.stamp
    seconds = int(stamp.sec) + int(stamp.nanosec) * 1e-9
    yaw = yaw_of(float(q.x), float(q.y), float(q.z), float(q.w))
    return seconds, str(message.header.frame_id), (pose.position.x, pose.position.y, yaw)


def read_poses(path: Path, topic: str) -> Poses:
    """Read the planar poses of a bag topic of PoseStamped or Odometry messages.

    Args:
        path: A ROS 1 ``.bag`` file, a ROS 2 bag directory, or its ``.db3``/``.mcap`` file.
        topic: The pose topic.

    Returns:
        The poses in bag order.

    Raises:
        DataFileError: If the bag or topic cannot be read, the topic has another type, or its
            messages change frame.
    """
    where = f"{path}:{topic}"
    stamps: list[float] = []
    poses: list[tuple[float, float, float]] = []
    frames: set[str] = set()
    for t_ns, message in read_messages(Path(path), topic):
        stamp, frame, pose = _planar(message, where)
        stamps.append(stamp if stamp else t_ns * 1e-9)
        poses.append(pose)
        frames.add(frame.lstrip("/"))
    if len(frames) > 1:
        msg = f"{where}: poses in several frames ({', '.join(sorted(frames))}); expected one"
        raise DataFileError(msg)
    return Poses(np.array(stamps), np.array(poses).reshape(-1, 3), frames.pop() if frames else "")
