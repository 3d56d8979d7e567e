"""Tests of the ROS-free conversions of the ROS adapters (no ROS needed)."""

from __future__ import annotations

import math
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from legdet.detect.detections import Detections, Legs, People
from legdet.errors import LegdetError, ScanError
from legdet.ros.convert import (
    CYLINDER,
    DELETEALL,
    STILL_SPEED_M_S,
    TEXT_VIEW_FACING,
    OdometryBuffer,
    WarningThrottle,
    leg_poses,
    markers,
    odometry_pose,
    people_poses,
    scan_from_message,
    scan_warnings,
    stamp_seconds,
    track_poses,
    yaw_quaternion,
)
from legdet.scan import sensor
from legdet.track.tracks import Tracks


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


def _detections() -> Detections:
    legs = Legs(
        x=np.array([1.0, 1.2, 3.0]),
        y=np.array([0.0, 0.1, -1.0]),
        probability=np.array([0.9, 0.8, 0.95], np.float32),
        segment=np.array([2, 3, 7]),
    )
    people = People(
        x=np.array([1.1, 3.0]),
        y=np.array([0.05, -1.0]),
        probability=np.array([0.85, 0.6], np.float32),
        left_leg=np.array([0, 2]),
        right_leg=np.array([1, -1]),
    )
    return Detections(
        stamp=12.5, frame_id="l", scan_index=4, n_segments=9, legs=legs, people=people
    )


def _tracks(vx: list[float], vy: list[float]) -> Tracks:
    n = len(vx)
    return Tracks(
        stamp=12.5,
        frame_id="l",
        scan_index=4,
        track_id=np.arange(7, 7 + n),
        x=np.linspace(1.0, 2.0, n),
        y=np.zeros(n),
        vx=np.array(vx),
        vy=np.array(vy),
        probability=np.full(n, 0.5, np.float32),
        covariance=np.tile(np.eye(2) * 0.01, (n, 1, 1)),
        age=np.full(n, 5),
        misses=np.zeros(n, np.int64),
    )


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


def test_poses_of_legs_people_and_tracks() -> None:
    detections = _detections()
    legs = leg_poses(detections)
    people = people_poses(detections)
    assert legs.shape == (3, 3)
    np.testing.assert_allclose(legs[:, :2], [[1.0, 0.0], [1.2, 0.1], [3.0, -1.0]])
    np.testing.assert_allclose(people, [[1.1, 0.05, 0.0], [3.0, -1.0, 0.0]])
    tracks = track_poses(_tracks([0.0, 1.0, 0.5 * STILL_SPEED_M_S], [1.0, -1.0, 0.0]))
    np.testing.assert_allclose(tracks[:, 2], [math.pi / 2, -math.pi / 4, 0.0])


def test_empty_detections_give_empty_poses() -> None:
    empty = Detections(0.0, "l", 0, 0, Legs.empty(), People.empty())
    assert leg_poses(empty).shape == (0, 3)
    assert people_poses(empty).shape == (0, 3)
    assert track_poses(_tracks([], [])).shape == (0, 3)
    assert [m.action for m in markers(empty)] == [DELETEALL]


def test_yaw_quaternion() -> None:
    q = yaw_quaternion(np.array([0.0, math.pi]))
    np.testing.assert_allclose(q, [[0, 0, 0, 1], [0, 0, 1, 0]], atol=1e-12)


def test_markers_clear_then_draw_legs_people_and_track_ids() -> None:
    found = markers(_detections(), _tracks([0.0, 0.0], [0.0, 0.0]))
    assert found[0].action == DELETEALL
    by_ns: dict[str, list[Any]] = {}
    for m in found[1:]:
        by_ns.setdefault(m.ns, []).append(m)
    legs, people, ids = by_ns["legdet/legs"], by_ns["legdet/people"], by_ns["legdet/track_ids"]
    assert [m.marker_id for m in legs] == [0, 1, 2]
    assert [(m.x, m.y) for m in legs] == [(1.0, 0.0), (1.2, 0.1), (3.0, -1.0)]
    assert [m.marker_id for m in people] == [0, 1]
    assert {m.type for m in legs + people} == {CYLINDER}
    assert people[0].scale[0] > legs[0].scale[0]
    assert legs[2].rgba[0] > legs[1].rgba[0]  # redder = more probable
    assert people[0].rgba[3] > people[1].rgba[3]  # more opaque = more probable
    assert [(m.marker_id, m.text) for m in ids] == [(7, "7"), (8, "8")]
    assert {m.type for m in ids} == {TEXT_VIEW_FACING}
    assert all(0.0 <= c <= 1.0 for m in found[1:] for c in m.rgba)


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
