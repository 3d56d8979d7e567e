"""Play a plan of LaserScan and Odometry messages into legdet_node and record what it publishes.

Run by tests/ros/test_node.py as a separate process (``python ros_driver.py PLAN RESULT``), so
that rospy (Debian's, appended at the end of ``sys.path`` by ``load_rospy``) never enters the
pytest process. The plan is JSON: ``{"node": "/legdet_node", "scan_topic", "odom_topic",
"steps": [...]}``, each step either a scan (``"topic": "scan"``, stamp, LaserScan fields,
``expect_output``) or an odometry message (``"topic": "odom"``, stamp, frame, x, y, yaw).
Scans are played in lockstep: after each one the driver waits until the node has published all
four outputs with that scan's stamp (or, for a scan that should be dropped, a short while).
The result is JSON: per scan stamp, the legs, people, tracks and markers received.
"""

from __future__ import annotations

import json
import math
import sys
import threading
import time
from pathlib import Path
from typing import Any

from legdet.ros.node import load_rospy

OUTPUTS = ("legs", "people", "tracks", "markers")
CONNECT_TIMEOUT_S = 300.0  # the node subscribes after loading its kernels (compiling them, cold)
OUTPUT_TIMEOUT_S = 15.0
DROPPED_WAIT_S = 1.0


def _key(stamp: Any) -> str:
    return f"{int(stamp.secs)}.{int(stamp.nsecs):09d}"


class Recorder:
    """Keep every output message by topic and stamp."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.got: dict[str, dict[str, Any]] = {}

    def callback(self, name: str) -> Any:
        def store(message: Any) -> None:
            if name == "markers":
                header = message.markers[0].header if message.markers else None
                data: Any = [
                    {
                        "ns": m.ns,
                        "id": m.id,
                        "type": m.type,
                        "action": m.action,
                        "frame": m.header.frame_id,
                        "x": m.pose.position.x,
                        "y": m.pose.position.y,
                        "text": m.text,
                    }
                    for m in message.markers
                ]
            else:
                header = message.header
                data = {
                    "frame": header.frame_id,
                    "poses": [
                        [p.position.x, p.position.y, p.orientation.z, p.orientation.w]
                        for p in message.poses
                    ],
                }
            if header is None:
                return
            with self.lock:
                self.got.setdefault(_key(header.stamp), {})[name] = data

        return store

    def complete(self, key: str) -> bool:
        with self.lock:
            return len(self.got.get(key, {})) == len(OUTPUTS)


def _wait(condition: Any, timeout_s: float) -> bool:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if condition():
            return True
        time.sleep(0.005)
    return bool(condition())


def main(plan_path: Path, result_path: Path) -> int:
    rospy = load_rospy()
    from geometry_msgs.msg import Quaternion
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import LaserScan
    from visualization_msgs.msg import MarkerArray

    plan = json.loads(plan_path.read_text(encoding="utf-8"))
    rospy.init_node("legdet_test_driver", disable_signals=True)
    recorder = Recorder()
    from geometry_msgs.msg import PoseArray

    subscribers = [
        rospy.Subscriber(
            f"{plan['node']}/{name}",
            MarkerArray if name == "markers" else PoseArray,
            recorder.callback(name),
            queue_size=100,
        )
        for name in OUTPUTS
    ]
    scans = rospy.Publisher(plan["scan_topic"], LaserScan, queue_size=100)
    odom = rospy.Publisher(plan["odom_topic"], Odometry, queue_size=100)
    started = time.monotonic()
    connected = _wait(
        lambda: (
            scans.get_num_connections() > 0
            and odom.get_num_connections() > 0
            and all(s.get_num_connections() > 0 for s in subscribers)
        ),
        CONNECT_TIMEOUT_S,
    )
    result: dict[str, Any] = {
        "connected": connected,
        "connect_s": time.monotonic() - started,
        "scans": [],
        "outputs": {},
    }
    started = time.monotonic()
    if connected:
        for step in plan["steps"]:
            stamp = rospy.Time.from_sec(step["stamp"])
            if step["topic"] == "odom":
                message = Odometry()
                message.header.stamp = stamp
                message.header.frame_id = step["frame"]
                message.child_frame_id = "base_link"
                message.pose.pose.position.x = step["x"]
                message.pose.pose.position.y = step["y"]
                yaw = step["yaw"]
                message.pose.pose.orientation = Quaternion(
                    0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0)
                )
                odom.publish(message)
                continue
            scan = LaserScan()
            scan.header.stamp = stamp
            scan.header.frame_id = "laser"
            for field in (
                "angle_min",
                "angle_max",
                "angle_increment",
                "time_increment",
                "range_min",
                "range_max",
            ):
                setattr(scan, field, step[field])
            scan.ranges = step["ranges"]
            scans.publish(scan)
            key = _key(stamp)
            timeout = OUTPUT_TIMEOUT_S if step["expect_output"] else DROPPED_WAIT_S
            done = _wait(lambda key=key: recorder.complete(key), timeout)
            result["scans"].append({"stamp": step["stamp"], "key": key, "complete": done})
        time.sleep(0.2)
    result["play_s"] = time.monotonic() - started
    with recorder.lock:
        result["outputs"] = recorder.got
    result_path.write_text(json.dumps(result), encoding="utf-8")
    rospy.signal_shutdown("plan played")
    return 0


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1]), Path(sys.argv[2])))
