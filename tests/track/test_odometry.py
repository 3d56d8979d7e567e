"""Planar poses from PoseStamped and Odometry topics, and the pose nearest a scan."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from legdet.errors import DataFileError
from legdet.io.bags import BagTopic, write_bag
from legdet.track.odometry import Poses, read_poses, yaw_of

Builder = Callable[[Mapping[str, Any], int | None], object]


def header(types: Mapping[str, Any], seq: int | None, t: int, frame: str) -> Any:
    fields: dict[str, Any] = {
        "stamp": types["builtin_interfaces/msg/Time"](sec=t // 10**9, nanosec=t % 10**9),
        "frame_id": frame,
    }
    if seq is not None:
        fields["seq"] = seq
    return types["std_msgs/msg/Header"](**fields)


def pose(types: Mapping[str, Any], x: float, yaw: float) -> Any:
    q = types["geometry_msgs/msg/Quaternion"](
        x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2)
    )
    point = types["geometry_msgs/msg/Point"](x=x, y=-x, z=0.0)
    return types["geometry_msgs/msg/Pose"](position=point, orientation=q)


def stamped(t: int, x: float, yaw: float, frame: str, stamp: bool = True) -> Builder:
    def build(types: Mapping[str, Any], seq: int | None) -> object:
        return types["geometry_msgs/msg/PoseStamped"](
            header=header(types, seq, t if stamp else 0, frame), pose=pose(types, x, yaw)
        )

    return build


def odometry(t: int, x: float, yaw: float) -> Builder:
    def build(types: Mapping[str, Any], seq: int | None) -> object:
        covariance = np.zeros(36)
        with_cov = types["geometry_msgs/msg/PoseWithCovariance"](
            pose=pose(types, x, yaw), covariance=covariance
        )
        zero = types["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
        twist = types["geometry_msgs/msg/TwistWithCovariance"](
            twist=types["geometry_msgs/msg/Twist"](linear=zero, angular=zero), covariance=covariance
        )
        return types["nav_msgs/msg/Odometry"](
            header=header(types, seq, t, "odom"),
            child_frame_id="base_link",
            pose=with_cov,
            twist=twist,
        )

    return build


T0 = 5 * 10**9


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("odom") / "run.bag"
    ts = [T0 + k * 100_000_000 for k in range(4)]
    write_bag(
        path,
        [
            BagTopic(
                "/pose",
                "geometry_msgs/msg/PoseStamped",
                iter([(t, stamped(t, 0.1 * k, 0.3 * k, "map")) for k, t in enumerate(ts)]),
            ),
            BagTopic(
                "/odom",
                "nav_msgs/msg/Odometry",
                iter([(t, odometry(t, 0.1 * k, -0.3 * k)) for k, t in enumerate(ts)]),
            ),
            BagTopic(
                "/mixed",
                "geometry_msgs/msg/PoseStamped",
                iter([(t, stamped(t, 0.0, 0.0, f"f{k % 2}")) for k, t in enumerate(ts)]),
            ),
            BagTopic(
                "/nan",
                "geometry_msgs/msg/PoseStamped",
                iter([(ts[0], stamped(ts[0], math.nan, 0.0, "map", stamp=False))]),
            ),
        ],
        "ros1",
    )
    return path


def test_yaw_of_quaternions() -> None:
    assert yaw_of(0.0, 0.0, 0.0, 1.0) == 0.0
    assert yaw_of(0.0, 0.0, math.sin(0.4), math.cos(0.4)) == pytest.approx(0.8)
    assert yaw_of(0.0, 0.0, 1.0, 0.0) == pytest.approx(math.pi)
    # a roll of 90 degrees about x leaves yaw 0
    assert yaw_of(math.sin(math.pi / 4), 0.0, 0.0, math.cos(math.pi / 4)) == pytest.approx(0.0)


def test_reads_pose_stamped(bag: Path) -> None:
    poses = read_poses(bag, "/pose")
    assert poses.frame_id == "map"
    np.testing.assert_allclose(poses.stamp, [5.0, 5.1, 5.2, 5.3])
    np.testing.assert_allclose(poses.pose[:, 0], [0.0, 0.1, 0.2, 0.3])
    np.testing.assert_allclose(poses.pose[:, 1], [0.0, -0.1, -0.2, -0.3])
    np.testing.assert_allclose(poses.pose[:, 2], [0.0, 0.3, 0.6, 0.9])


def test_reads_odometry(bag: Path) -> None:
    poses = read_poses(bag, "/odom")
    assert poses.frame_id == "odom"
    np.testing.assert_allclose(poses.pose[:, 2], [0.0, -0.3, -0.6, -0.9])


def test_nan_is_kept_and_a_zero_stamp_takes_the_bag_time(bag: Path) -> None:
    poses = read_poses(bag, "/nan")
    assert math.isnan(poses.pose[0, 0])
    assert poses.stamp.tolist() == [5.0]


def test_errors(bag: Path) -> None:
    with pytest.raises(DataFileError, match=r"poses in several frames \(f0, f1\)"):
        read_poses(bag, "/mixed")
    with pytest.raises(DataFileError, match="no topic '/none'"):
        read_poses(bag, "/none")


def test_at_takes_the_nearest_pose_within_the_tolerance() -> None:
    poses = Poses(
        np.array([1.0, 2.0, 3.0]), np.array([[1.0, 0, 0], [2.0, 0, 0], [3.0, 0, 0]]), "odom"
    )
    found, has = poses.at([1.04, 2.6, 3.2, 0.0], tolerance_s=0.5)
    assert has.tolist() == [True, True, True, False]
    assert found[:, 0].tolist() == [1.0, 3.0, 3.0, 0.0]
    with pytest.raises(DataFileError, match="2 stamps but 1 poses"):
        Poses(np.zeros(2), np.zeros((1, 3)), "odom")
