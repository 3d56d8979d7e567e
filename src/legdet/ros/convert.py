"""The ROS-free half of the ROS adapters: messages in, plain data out, parameters to config.

Everything here works on plain Python and numpy, so a ROS 1 node (:mod:`legdet.ros.node`) and a
later ROS 2 node share it, and it is tested without ROS:

* :func:`scan_from_message`: the fields of a ``sensor_msgs/LaserScan`` (ROS 1 or ROS 2 message,
  or a rosbags one) to a :class:`~legdet.sensors.laser.Scan`, checked by :meth:`Scan.from_ros`.
* :func:`odometry_pose`, :class:`OdometryBuffer`: ``nav_msgs/Odometry`` poses to the laser pose
  the tracker takes at a scan's stamp.
* :class:`WarningThrottle` and :func:`scan_warnings`: the bad-input checks of a live stream.

The poses and markers a node publishes are those of every legdet output:
:mod:`legdet.detect.markers`.
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from legdet.errors import LegdetError
from legdet.sensors.laser import Scan

__all__ = [
    "OdometryBuffer",
    "WarningThrottle",
    "odometry_pose",
    "scan_from_message",
    "scan_warnings",
    "stamp_seconds",
]


def stamp_seconds(stamp: Any) -> float:  # noqa: ANN401 - a ROS 1 or ROS 2 time message
    """Return a header stamp in seconds.

    Args:
        stamp: A ROS 1 time (``secs``, ``nsecs``) or a ROS 2 one (``sec``, ``nanosec``).

    Returns:
        The time in seconds.
    """
    if hasattr(stamp, "secs"):
        return int(stamp.secs) + int(stamp.nsecs) * 1e-9
    return int(stamp.sec) + int(stamp.nanosec) * 1e-9


def scan_from_message(message: Any, where: str = "scan") -> Scan:  # noqa: ANN401 - any LaserScan
    """Convert a ``sensor_msgs/LaserScan`` message to a :class:`~legdet.sensors.laser.Scan`.

    Args:
        message: A LaserScan of ROS 1 (rospy), ROS 2 (rclpy) or rosbags; ranges may be a tuple,
            a list or a numpy array.
        where: Where it came from, for error messages (topic and sequence number).

    Returns:
        The scan, stamped with the header stamp, in the header's frame.

    Raises:
        ScanError: If the message's fields contradict each other (beam count against the angles,
            increment sign, non-finite angles, range limits).
    """
    return Scan.from_message(message, stamp=stamp_seconds(message.header.stamp), where=where)


def scan_warnings(scan: Scan, previous_n_beams: int | None) -> list[tuple[str, str]]:
    """Name what is odd about a valid scan of a live stream (it is still processed).

    Args:
        scan: The scan.
        previous_n_beams: Beam count of the stream's previous scan, or None for the first.

    Returns:
        ``(kind, message)`` pairs: ``no_returns`` when no beam has a return (nothing can be
        detected; tracks coast), ``beam_count`` when the beam count differs from the previous
        scan's (the scan is processed as it is; tracks are kept).
    """
    found: list[tuple[str, str]] = []
    if not scan.is_return.any():
        found.append(
            (
                "no_returns",
                f"scan at t={scan.stamp:.3f} s in frame {scan.frame_id!r}: none of its "
                f"{scan.n_beams} beams has a return (all NaN, inf or outside "
                f"[{scan.range_min:g}, {scan.range_max:g}] m); nothing detected, tracks coast",
            )
        )
    if previous_n_beams is not None and scan.n_beams != previous_n_beams:
        found.append(
            (
                "beam_count",
                f"scan at t={scan.stamp:.3f} s: beam count changed from {previous_n_beams} to "
                f"{scan.n_beams}; processing it as it is (a different sensor than the model's "
                "gets the detector's warning)",
            )
        )
    return found


class WarningThrottle:
    """Let a warning of each kind through at most once per period, counting the rest.

    Args:
        period_s: Shortest time between two warnings of one kind (s); 0 lets all through.
        clock: Monotonic clock in seconds (injectable for tests).
    """

    def __init__(self, period_s: float, clock: Callable[[], float] = time.monotonic) -> None:
        self.period_s = period_s
        self._clock = clock
        self._last: dict[str, float] = {}
        self._held: dict[str, int] = {}

    def admit(self, kind: str) -> int | None:
        """Decide whether a warning of ``kind`` is shown now.

        Args:
            kind: What the warning is about, e.g. ``no_returns``.

        Returns:
            None when it is held back, else how many of this kind were held back since the last
            one shown.
        """
        now = self._clock()
        last = self._last.get(kind)
        if last is not None and now - last < self.period_s:
            self._held[kind] = self._held.get(kind, 0) + 1
            return None
        self._last[kind] = now
        return self._held.pop(kind, 0)


def odometry_pose(
    position: Sequence[float],
    orientation: Sequence[float],
    mount: Sequence[float] = (0.0, 0.0, 0.0),
) -> NDArray[np.float64]:
    """Return the laser's pose (x, y, yaw) in the odometry frame from a robot pose.

    Args:
        position: Robot position x, y, z (m) in the odometry frame.
        orientation: Robot orientation, a unit quaternion x, y, z, w.
        mount: Laser pose x, y (m), yaw (rad) on the robot (in the odometry's child frame).

    Returns:
        Shape (3,): x, y (m), yaw (rad).

    Raises:
        LegdetError: If a value is not finite, the quaternion is zero, or ``mount`` does not
            have three values.
    """
    values = [*position[:2], *orientation[:4], *mount]
    if len(values) != 9 or not all(math.isfinite(float(v)) for v in values):
        msg = (
            f"odometry: position {list(position)[:2]}, orientation {list(orientation)}, "
            f"laser mount {list(mount)}; expected finite values (x, y; quaternion x, y, z, w; "
            "mount x, y, yaw)"
        )
        raise LegdetError(msg)
    qx, qy, qz, qw = (float(v) for v in orientation[:4])
    if qx == qy == qz == qw == 0.0:
        msg = "odometry: orientation quaternion is all zeros; expected a rotation"
        raise LegdetError(msg)
    from legdet.track.odometry import yaw_of  # noqa: PLC0415 - heavy; keeps node imports light

    yaw = yaw_of(qx, qy, qz, qw)
    c, s = math.cos(yaw), math.sin(yaw)
    mx, my, myaw = (float(v) for v in mount)
    x = float(position[0]) + c * mx - s * my
    y = float(position[1]) + s * mx + c * my
    return np.array([x, y, math.atan2(math.sin(yaw + myaw), math.cos(yaw + myaw))])


class OdometryBuffer:
    """The latest laser poses from odometry, to find the one nearest a scan's stamp.

    Args:
        max_poses: How many poses are kept (the oldest go first).
    """

    def __init__(self, max_poses: int = 200) -> None:
        self._stamps: deque[float] = deque(maxlen=max_poses)
        self._poses: deque[NDArray[np.float64]] = deque(maxlen=max_poses)

    def add(self, stamp: float, pose: NDArray[np.float64]) -> None:
        """Keep a laser pose (x, y, yaw) stamped ``stamp`` (s)."""
        self._stamps.append(float(stamp))
        self._poses.append(np.asarray(pose, dtype=np.float64))

    def at(self, stamp: float, max_offset_s: float) -> NDArray[np.float64] | None:
        """Return the pose nearest in time to ``stamp``, or None if none is within the offset.

        Args:
            stamp: The scan's stamp (s).
            max_offset_s: Largest accepted time between the pose and the scan (s).

        Returns:
            The pose (3,), or None.
        """
        from legdet.track.odometry import Poses  # noqa: PLC0415 - heavy; see odometry_pose

        found, ok = Poses(np.array(self._stamps), np.array(self._poses), "").at(
            [stamp], max_offset_s
        )
        return found[0] if ok[0] else None
