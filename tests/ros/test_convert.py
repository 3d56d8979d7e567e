"""Tests of the ROS-free conversions of the ROS adapters (no ROS needed)."""

from __future__ import annotations

import math
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from legdet.errors import LegdetError, ScanError
from legdet.ros.convert import (
    OdometryBuffer,
    WarningThrottle,
    odometry_pose,
    scan_from_message,
    scan_warnings,
    stamp_seconds,
)
from legdet.sensors.laser import sensor


def _ros1_scan(ranges: Any, **fields: Any) -> SimpleNamespace:
    """A LaserScan as rospy delivers it: header.stamp with secs and nsecs, ranges a tuple."""
    spec = sensor("sick_lms200")
    values: dict[str, Any] = {
        "header": SimpleNamespace(stamp=SimpleNamespace(secs=12, nsecs=500_000_000), frame_id="l"),
        "angle_min": spec.angle_min,
        "angle_max": spec.angle_min + (spec.n_beams - 1) * spec.angle_increment,
        "angle_increment": spec.angle_increment,
        "time_increment": 0.0,
        "scan_time": 0.0,
        "range_min": spec.range_min,
        "range_max": spec.range_max,
        "ranges": tuple(ranges),
        "intensities": (),
    }
    values.update(fields)
    return SimpleNamespace(**values)


def test_scan_from_ros1_message() -> None:
    ranges = np.linspace(1.0, 7.0, 361)
    scan = scan_from_message(_ros1_scan(ranges), where="/scan message 1")
    assert scan.n_beams == 361
    assert scan.stamp == pytest.approx(12.5)
    assert scan.frame_id == "l"
    np.testing.assert_allclose(scan.ranges, ranges, rtol=1e-6)


def test_scan_from_ros2_message_of_rosbags() -> None:
    types = get_typestore(Stores.ROS2_HUMBLE).types
    spec = sensor("rplidar_a2")
    message: Any = types["sensor_msgs/msg/LaserScan"](
        header=types["std_msgs/msg/Header"](
            stamp=types["builtin_interfaces/msg/Time"](sec=3, nanosec=250_000_000),
            frame_id="laser",
        ),
        angle_min=spec.angle_min,
        angle_max=spec.angle_min + (spec.n_beams - 1) * spec.angle_increment,
        angle_increment=spec.angle_increment,
        time_increment=0.0,
        scan_time=0.1,
        range_min=spec.range_min,
        range_max=spec.range_max,
        ranges=np.full(spec.n_beams, 2.0, np.float32),
        intensities=np.zeros(0, np.float32),
    )
    scan = scan_from_message(message)
    assert scan.n_beams == spec.n_beams
    assert scan.stamp == pytest.approx(3.25)
    assert stamp_seconds(message.header.stamp) == pytest.approx(3.25)


def test_malformed_scan_names_where_it_came_from() -> None:
    message = _ros1_scan(np.ones(361), angle_increment=-math.radians(0.5))
    with pytest.raises(ScanError, match=r"/scan message 3: angle_increment=.*wrong sign"):
        scan_from_message(message, where="/scan message 3")
    with pytest.raises(ScanError, match="implies 361"):
        scan_from_message(_ros1_scan(np.ones(200)), where="/scan")


def test_scan_warnings_name_no_returns_and_beam_count() -> None:
    spec = sensor("sick_lms200")
    good = spec.make_scan(np.full(361, 3.0))
    assert scan_warnings(good, None) == []
    assert scan_warnings(good, 361) == []
    dark = spec.make_scan(np.full(361, np.nan))
    kinds = [kind for kind, _ in scan_warnings(dark, 300)]
    assert kinds == ["no_returns", "beam_count"]
    texts = dict(scan_warnings(dark, 300))
    assert "none of its 361 beams has a return" in texts["no_returns"]
    assert "from 300 to 361" in texts["beam_count"]


def test_warning_throttle_holds_back_and_counts() -> None:
    now = [0.0]
    throttle = WarningThrottle(10.0, clock=lambda: now[0])
    assert throttle.admit("a") == 0
    assert throttle.admit("a") is None
    assert throttle.admit("b") == 0
    now[0] = 5.0
    assert throttle.admit("a") is None
    now[0] = 10.0
    assert throttle.admit("a") == 2
    assert WarningThrottle(0.0).admit("x") == 0


def test_odometry_pose_with_mount() -> None:
    yaw = math.pi / 2
    q = (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))
    pose = odometry_pose((1.0, 2.0, 0.0), q, mount=(0.5, 0.0, math.pi))
    np.testing.assert_allclose(pose, [1.0, 2.5, -math.pi / 2], atol=1e-12)


@pytest.mark.parametrize(
    ("position", "orientation", "match"),
    [
        ((math.nan, 0.0), (0.0, 0.0, 0.0, 1.0), "expected finite values"),
        ((0.0, 0.0), (0.0, 0.0, math.inf, 1.0), "expected finite values"),
        ((0.0, 0.0), (0.0, 0.0, 0.0, 0.0), "all zeros"),
    ],
)
def test_odometry_pose_rejects_bad_values(
    position: tuple[float, ...], orientation: tuple[float, ...], match: str
) -> None:
    with pytest.raises(LegdetError, match=match):
        odometry_pose(position, orientation)


def test_odometry_buffer_picks_the_nearest_pose_within_the_offset() -> None:
    buffer = OdometryBuffer(max_poses=3)
    assert buffer.at(1.0, 0.1) is None
    for k in range(5):
        buffer.add(float(k), np.array([k, 0.0, 0.0]))
    pose = buffer.at(2.96, 0.1)
    assert pose is not None
    assert pose[0] == 3.0
    assert buffer.at(1.0, 0.1) is None  # dropped: only the last three are kept
    assert buffer.at(6.0, 0.5) is None
