"""Planar transforms from a bag's /tf, /tf_static and odometry, and from a file of poses."""

from __future__ import annotations

import math
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

from legdet.errors import DataFileError
from legdet.io.bags import BagTopic, write_bag, write_scans
from legdet.io.transforms import (
    FrameEdge,
    FrameTree,
    compose,
    frame_tree,
    invert,
    read_frame_tree,
    read_static_poses,
)
from legdet.sensors.laser import Scan

T0 = 10 * 10**9
STEP = 100_000_000  # 0.1 s


def _scan(k: int) -> Scan:
    return Scan(
        np.full(5, 2.0, np.float32), -0.5, 0.25, 0.1, 10.0, (T0 + k * STEP) * 1e-9, 0.0, "laser"
    )


@pytest.fixture(scope="module")
def robot_bag(tmp_path_factory: pytest.TempPathFactory, tf_bags: ModuleType) -> Path:
    """A robot driving along x at 1 m/s in odom; the laser 0.2 m ahead of base_link, at 90 deg."""
    path = tmp_path_factory.mktemp("tf") / "robot.bag"
    ts = [T0 + k * STEP for k in range(5)]
    static = [("/base_link", "laser", 0, 0.2, 0.0, math.pi / 2)]
    write_bag(
        path,
        [
            BagTopic(
                "/tf_static",
                tf_bags.TF,
                iter([(T0, tf_bags.tf_message(static))]),
                tf_bags.TF_TYPEDEFS,
            ),
            BagTopic(
                "/odom",
                tf_bags.ODOMETRY,
                iter(
                    [
                        (t, tf_bags.odometry(t, "odom", "base_link", 0.1 * k, 0.0, 0.0))
                        for k, t in enumerate(ts)
                    ]
                ),
            ),
            BagTopic(
                "/tf",
                tf_bags.TF,
                iter([(T0, tf_bags.tf_message([("map", "odom", T0, 5.0, 0.0, math.pi)]))]),
                tf_bags.TF_TYPEDEFS,
            ),
        ],
        "ros1",
    )
    return path


def test_compose_and_invert_are_planar_rigid_motions() -> None:
    rng = np.random.default_rng(3)
    a = rng.uniform(-3, 3, (20, 3))
    b = rng.uniform(-3, 3, (20, 3))
    assert np.allclose(
        compose(invert(a), compose(a, b)),
        np.column_stack([b[:, :2], np.arctan2(np.sin(b[:, 2]), np.cos(b[:, 2]))]),
    )
    moved = compose(np.array([1.0, 2.0, math.pi / 2]), np.array([1.0, 0.0, 0.0]))
    assert np.allclose(moved, [[1.0, 3.0, math.pi / 2]])


def test_reads_tf_static_and_odometry_and_chains_them(robot_bag: Path) -> None:
    tree = read_frame_tree(robot_bag, frame="odom")
    assert tree.frames == ["base_link", "laser", "map", "odom"]
    assert tree.edges["laser"].is_static
    assert not tree.edges["base_link"].is_static
    stamps = [(T0 + k * STEP) * 1e-9 for k in range(5)]
    pose, found = tree.lookup("odom", "laser", stamps, 0.05)
    assert found.all()
    assert np.allclose(pose[:, 0], 0.2 + 0.1 * np.arange(5))
    assert np.allclose(pose[:, 1], 0.0)
    assert np.allclose(pose[:, 2], math.pi / 2)
    # a point 1 m ahead of the laser is 1 m to the left of the robot in odom
    point = compose(pose[2], np.array([1.0, 0.0, 0.0]))
    assert np.allclose(point[0, :2], [0.4, 1.0])
    # through a common ancestor the other way round: odom in laser is the inverse
    back, ok = tree.lookup("laser", "odom", stamps, 0.05)
    assert ok.all()
    assert np.allclose(compose(pose, back)[:, :2], 0.0, atol=1e-12)
    # up to map (a /tf edge with one stamp): found only near it
    _, near = tree.lookup("map", "laser", [stamps[0], stamps[4]], 0.05)
    assert near.tolist() == [True, False]


def test_a_stamp_without_odometry_nearby_is_not_found(robot_bag: Path) -> None:
    tree = read_frame_tree(robot_bag, frame="odom")
    pose, found = tree.lookup("odom", "laser", [T0 * 1e-9 - 5.0], 0.05)
    assert not found[0]
    assert np.array_equal(pose, np.zeros((1, 3)))


def test_errors_name_the_frames_and_topics(robot_bag: Path, tmp_path: Path) -> None:
    tree = read_frame_tree(robot_bag, frame="odom")
    with pytest.raises(
        DataFileError, match=r"no transform to or from frame 'odmo'; frames: base_link, laser"
    ):
        tree.lookup("odmo", "laser", [0.0], 0.1)
    lonely = FrameTree({"a": FrameEdge("b", "a", np.zeros(0), np.zeros((1, 3)), "x")}, "t")
    with pytest.raises(DataFileError, match="are not linked"):
        lonely.merged(tree).lookup("odom", "a", [0.0], 0.1)
    scans_only = tmp_path / "scans.bag"
    write_scans(scans_only, [_scan(0)], "/front")
    with pytest.raises(
        DataFileError,
        match=(
            r"no transforms to put outputs in frame 'odom'.*"
            r"topics: /front \(sensor_msgs/msg/LaserScan\)"
        ),
    ):
        read_frame_tree(scans_only, frame="odom")
    with pytest.raises(DataFileError, match="cycle"):
        FrameTree(
            {
                "a": FrameEdge("b", "a", np.zeros(0), np.zeros((1, 3)), "x"),
                "b": FrameEdge("a", "b", np.zeros(0), np.zeros((1, 3)), "x"),
            }
        )


def test_a_frame_with_two_parents_is_refused(tmp_path: Path, tf_bags: ModuleType) -> None:
    path = tmp_path / "two.bag"
    message = tf_bags.tf_message([("odom", "base", T0, 0, 0, 0), ("map", "base", T0, 0, 0, 0)])
    write_bag(
        path, [BagTopic("/tf", tf_bags.TF, iter([(T0, message)]), tf_bags.TF_TYPEDEFS)], "ros1"
    )
    with pytest.raises(DataFileError, match="frame 'base' has two parents, 'odom'"):
        read_frame_tree(path, frame="odom")


def test_static_poses_file(tmp_path: Path) -> None:
    poses = tmp_path / "lasers.toml"
    poses.write_text(
        '[left_laser]\nparent = "base_link"\nx = 0.5\ny = 0.25\nyaw_deg = 90\n'
        '[rear_laser]\nparent = "base_link"\nyaw_deg = 180\n',
        encoding="utf-8",
    )
    tree = read_static_poses(poses)
    pose, found = tree.lookup("base_link", "left_laser", [0.0, 100.0], 0.1)
    assert found.all()
    assert np.allclose(pose, [[0.5, 0.25, math.pi / 2]] * 2)
    rear, _ = tree.lookup("left_laser", "rear_laser", [0.0], 0.1)
    assert np.allclose(compose(pose[0], rear), [[0.0, 0.0, -math.pi]]) or np.allclose(
        compose(pose[0], rear), [[0.0, 0.0, math.pi]]
    )
    # a scan file has no tf: the file alone serves; a bag without tf: the file alone too
    assert frame_tree(tmp_path / "s.npz", "base_link", poses).frames == tree.frames


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("[a]\nx = 1\n", r"\[a\]: parent = None; expected the parent frame's name"),
        ('[a]\nparent = "b"\nx = "one"\n', r"\[a\]: x = 'one'; expected a number"),
        ('[a]\nparent = "b"\nx = nan\n', r"\[a\]: x = nan; expected a finite number"),
        ('[a]\nparent = "b"\nz = 1.0\n', r"\[a\]: unknown field 'z'"),
        ("a = 1\n", r"\[a\]: expected a table"),
        ("[a\n", "not valid TOML"),
    ],
)
def test_static_poses_errors(tmp_path: Path, text: str, match: str) -> None:
    poses = tmp_path / "p.toml"
    poses.write_text(text, encoding="utf-8")
    with pytest.raises(DataFileError, match=match):
        read_static_poses(poses)


def test_a_scan_file_without_static_poses_has_no_transforms(tmp_path: Path) -> None:
    with pytest.raises(DataFileError, match="a scan file has no transforms"):
        frame_tree(tmp_path / "s.npz", "odom")
