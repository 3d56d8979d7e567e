"""Fixtures of the command tests: a robot's bag with odometry and a laser mount."""

from __future__ import annotations

from functools import partial
from pathlib import Path
from typing import Any

import pytest

from legdet.config import SimConfig
from legdet.sim import make_scenario, simulate

ROBOT_STEP_M = 0.05


@pytest.fixture(scope="session")
def robot_step_m() -> float:
    """How far the robot of ``robot_bag`` drives along x between scans (0.1 s apart)."""
    return ROBOT_STEP_M


@pytest.fixture(scope="session")
def robot_bag(tmp_path_factory: pytest.TempPathFactory, tf_bags: Any) -> Path:
    """A standing laser's scans on /front, odometry driving along x, the laser 0.5 m ahead.

    The odometry does not fit the scans (they are a standing laser's): in odom, standing people
    move along x at ``ROBOT_STEP_M`` per scan.
    """
    from legdet.io.bags import BagTopic, laserscan_message, scan_stamp_ns, write_bag

    path = tmp_path_factory.mktemp("robot") / "robot.bag"
    scans = list(simulate(make_scenario("group", 3, n_scans=12), SimConfig()).scans())
    stamps = [scan_stamp_ns(s, path, k) for k, s in enumerate(scans)]
    laser = BagTopic(
        "/front",
        "sensor_msgs/msg/LaserScan",
        iter(
            (t, partial(laserscan_message, scan=s, stamp_ns=t))
            for s, t in zip(scans, stamps, strict=True)
        ),
    )
    odom = BagTopic(
        "/odom",
        tf_bags.ODOMETRY,
        iter(
            (t, tf_bags.odometry(t, "odom", "base_link", ROBOT_STEP_M * k, 0.0, 0.0))
            for k, t in enumerate(stamps)
        ),
    )
    mount = tf_bags.tf_message([("base_link", "laser", 0, 0.5, 0.0, 0.0)])
    static = BagTopic("/tf_static", tf_bags.TF, iter([(0, mount)]), tf_bags.TF_TYPEDEFS)
    write_bag(path, [laser, odom, static], "ros1")
    return path
