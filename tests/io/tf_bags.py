"""Messages of transforms for generated bags: tf2_msgs/TFMessage and nav_msgs/Odometry.

Loaded by the ``tf_bags`` fixture (tests/conftest.py); each function returns a message builder
for :class:`legdet.io.bags.BagTopic`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

Builder = Callable[[Mapping[str, Any], int | None], object]
Transform = tuple[str, str, int, float, float, float]
"""parent, child, stamp (ns), x (m), y (m), yaw (rad)"""

TF = "tf2_msgs/msg/TFMessage"
ODOMETRY = "nav_msgs/msg/Odometry"


def header(types: Mapping[str, Any], seq: int | None, t: int, frame: str) -> Any:
    fields: dict[str, Any] = {
        "stamp": types["builtin_interfaces/msg/Time"](sec=t // 10**9, nanosec=t % 10**9),
        "frame_id": frame,
    }
    if seq is not None:
        fields["seq"] = seq
    return types["std_msgs/msg/Header"](**fields)


def _quaternion(types: Mapping[str, Any], yaw: float) -> Any:
    return types["geometry_msgs/msg/Quaternion"](
        x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2)
    )


def tf_message(transforms: Sequence[Transform]) -> Builder:
    def build(types: Mapping[str, Any], seq: int | None) -> object:
        return types[TF](
            transforms=[
                types["geometry_msgs/msg/TransformStamped"](
                    header=header(types, seq, t, parent),
                    child_frame_id=child,
                    transform=types["geometry_msgs/msg/Transform"](
                        translation=types["geometry_msgs/msg/Vector3"](x=x, y=y, z=0.3),
                        rotation=_quaternion(types, yaw),
                    ),
                )
                for parent, child, t, x, y, yaw in transforms
            ]
        )

    return build


def odometry(t: int, parent: str, child: str, x: float, y: float, yaw: float) -> Builder:
    def build(types: Mapping[str, Any], seq: int | None) -> object:
        covariance = np.zeros(36)
        point = types["geometry_msgs/msg/Point"](x=x, y=y, z=0.0)
        with_cov = types["geometry_msgs/msg/PoseWithCovariance"](
            pose=types["geometry_msgs/msg/Pose"](
                position=point, orientation=_quaternion(types, yaw)
            ),
            covariance=covariance,
        )
        zero = types["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
        twist = types["geometry_msgs/msg/TwistWithCovariance"](
            twist=types["geometry_msgs/msg/Twist"](linear=zero, angular=zero), covariance=covariance
        )
        return types[ODOMETRY](
            header=header(types, seq, t, parent), child_frame_id=child, pose=with_cov, twist=twist
        )

    return build


TF_TYPEDEFS = (("tf2_msgs/msg/TFMessage", "geometry_msgs/TransformStamped[] transforms\n"),)
"""tf2_msgs is not in the ROS 1 Noetic type store of rosbags: the bag carries its definition."""
