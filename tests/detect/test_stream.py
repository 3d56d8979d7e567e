"""The scans of a bag detected in a chosen frame, cut to a region, from one laser or several."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator
from functools import partial
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

from legdet.config import SimConfig
from legdet.detect.detector import LegDetector
from legdet.detect.stream import StreamCounts, detect_stream
from legdet.errors import LegdetError
from legdet.io.bags import (
    LASERSCAN,
    BagTopic,
    MessageBuilder,
    laserscan_message,
    scan_stamp_ns,
    write_bag,
)
from legdet.io.transforms import compose, frame_tree
from legdet.model.default import simulator_model_path
from legdet.sensors.laser import Scan
from legdet.sensors.region import Region
from legdet.sim import make_scenario, simulate

N = 6
STEP_NS = 100_000_000


@pytest.fixture(scope="module")
def scans() -> list[Scan]:
    return list(simulate(make_scenario("group", 3, n_scans=N), SimConfig()).scans())


@pytest.fixture(scope="module")
def detector() -> LegDetector:
    return LegDetector(simulator_model_path())


def _scan_topic(name: str, scans: list[Scan], path: Path) -> BagTopic:
    def messages() -> Iterator[tuple[int, MessageBuilder]]:
        for k, scan in enumerate(scans):
            t = scan_stamp_ns(scan, path, k)
            yield t, partial(laserscan_message, scan=scan, stamp_ns=t)

    return BagTopic(name, LASERSCAN, messages())


def _robot_pose(k: int) -> tuple[float, float, float]:
    """base_link in odom: driving along x and turning."""
    return 0.2 * k, 0.05 * k, 0.1 * k


MOUNT = (0.3, -0.1, math.pi / 6)  # laser in base_link


@pytest.fixture(scope="module")
def robot_bag(
    scans: list[Scan], tmp_path_factory: pytest.TempPathFactory, tf_bags: ModuleType
) -> Path:
    path = tmp_path_factory.mktemp("stream") / "robot.bag"
    odom = [
        (k * STEP_NS, tf_bags.odometry(k * STEP_NS, "odom", "base_link", *_robot_pose(k)))
        for k in range(N)
    ]
    static = tf_bags.tf_message([("base_link", "laser", 0, *MOUNT)])
    write_bag(
        path,
        [
            _scan_topic("/front", scans, path),
            BagTopic("/odom", tf_bags.ODOMETRY, iter(odom)),
            BagTopic("/tf_static", tf_bags.TF, iter([(0, static)]), tf_bags.TF_TYPEDEFS),
        ],
        "ros1",
    )
    return path


def test_outputs_in_odom_are_the_laser_outputs_moved(
    robot_bag: Path, detector: LegDetector
) -> None:
    plain = list(detect_stream(robot_bag, ["/front"], [detector]))
    tree = frame_tree(robot_bag, "odom")
    counts = StreamCounts()
    moved = list(
        detect_stream(robot_bag, ["/front"], [detector], frame="odom", tree=tree, counts=counts)
    )
    assert len(moved) == len(plain) == N
    assert counts.without_transform == {"/front": 0}
    assert sum(d.people.n for _, d in plain) > 0
    for k, ((_, a), (_, b)) in enumerate(zip(plain, moved, strict=True)):
        assert (a.frame_id, b.frame_id) == ("laser", "odom")
        laser_in_odom = compose(np.array(_robot_pose(k)), np.array(MOUNT))[0]
        expected = compose(
            laser_in_odom, np.column_stack([a.people.x, a.people.y, np.zeros(a.people.n)])
        )
        assert np.allclose(b.people.x, expected[:, 0])
        assert np.allclose(b.people.y, expected[:, 1])
        assert b.legs.n == a.legs.n


def test_scans_without_a_transform_are_left_out_and_counted(
    robot_bag: Path, detector: LegDetector
) -> None:
    tree = frame_tree(robot_bag, "odom")
    edge = tree.edges["base_link"]
    short = dataclasses.replace(
        tree,
        edges={
            **tree.edges,
            "base_link": dataclasses.replace(edge, stamp=edge.stamp[:3], pose=edge.pose[:3]),
        },
    )
    counts = StreamCounts()
    kept = list(
        detect_stream(robot_bag, ["/front"], [detector], frame="odom", tree=short, counts=counts)
    )
    indices = [d.scan_index for _, d in kept]
    assert indices[:3] == [0, 1, 2]  # poses at 0, 0.1 and 0.2 s
    assert 4 not in indices
    assert 5 not in indices
    assert counts.without_transform == {"/front": N - len(kept)}
    assert counts.scans == {"/front": N}


def test_a_region_keeps_detections_inside_it(robot_bag: Path, detector: LegDetector) -> None:
    plain = [d for _, d in detect_stream(robot_bag, ["/front"], [detector])]
    behind = Region(bearing_rad=(math.radians(170), math.pi))  # the LMS200 sees -90..90 deg
    assert all(
        d.n_segments == 0
        for _, d in detect_stream(robot_bag, ["/front"], [detector], region=behind)
    )
    near = Region(range_m=(0.0, 2.5))
    cut = [d for _, d in detect_stream(robot_bag, ["/front"], [detector], region=near)]
    legs = np.concatenate([np.hypot(d.legs.x, d.legs.y) for d in cut])
    assert legs.size > 0
    assert legs.max() <= 2.5
    assert sum(d.legs.n for d in cut) < sum(d.legs.n for d in plain)


def _two_laser_bag(
    path: Path, scans: list[Scan], second: str, poses: str, tmp: Path
) -> tuple[Path, Path]:
    """The same scans seen by laser_a on /a and by laser_b on /b; their poses in a file."""
    a = [dataclasses.replace(s, frame_id="laser_a") for s in scans]
    b = [dataclasses.replace(s, frame_id="laser_b", stamp=s.stamp + 0.01) for s in scans]
    write_bag(path, [_scan_topic("/a", a, path), _scan_topic(second, b, path)], "ros1")
    file = tmp / "lasers.toml"
    file.write_text(poses, encoding="utf-8")
    return path, file


def test_two_lasers_on_one_person_report_one(
    scans: list[Scan], detector: LegDetector, tmp_path: Path
) -> None:
    same_place = '[laser_a]\nparent = "base"\n[laser_b]\nparent = "base"\nx = 0.02\n'
    bag, poses = _two_laser_bag(tmp_path / "two.bag", scans, "/b", same_place, tmp_path)
    single = [d for _, d in detect_stream(bag, ["/a"], [detector])]
    counts = StreamCounts()
    joined = [
        d
        for _, d in detect_stream(
            bag,
            ["/a", "/b"],
            [detector, LegDetector(simulator_model_path())],
            frame="base",
            tree=frame_tree(bag, "base", poses),
            counts=counts,
        )
    ]
    assert len(joined) == N
    assert counts.scans == {"/a": N, "/b": N}
    assert [d.people.n for d in joined] == [d.people.n for d in single]
    assert [d.legs.n for d in joined] == [2 * d.legs.n for d in single]
    assert sum(d.people.n for d in single) > 0
    assert counts.duplicates == sum(d.people.n for d in single)


def test_two_lasers_apart_keep_everyone(
    scans: list[Scan], detector: LegDetector, tmp_path: Path
) -> None:
    apart = '[laser_a]\nparent = "base"\n[laser_b]\nparent = "base"\nx = 30.0\nyaw_deg = 180\n'
    bag, poses = _two_laser_bag(tmp_path / "apart.bag", scans, "/b", apart, tmp_path)
    single = [d for _, d in detect_stream(bag, ["/a"], [detector])]
    joined = [
        d
        for _, d in detect_stream(
            bag,
            ["/a", "/b"],
            [detector, detector],
            frame="base",
            tree=frame_tree(bag, "base", poses),
        )
    ]
    assert [d.people.n for d in joined] == [2 * d.people.n for d in single]


def test_several_topics_need_a_frame(robot_bag: Path, detector: LegDetector) -> None:
    with pytest.raises(LegdetError, match="2 lasers are joined in one frame"):
        list(detect_stream(robot_bag, ["/front", "/front"], [detector, detector]))
    with pytest.raises(LegdetError, match="2 topics but 1 detectors"):
        list(detect_stream(robot_bag, ["/front", "/x"], [detector]))
    with pytest.raises(LegdetError, match="no transforms to 'odom'"):
        list(detect_stream(robot_bag, ["/front"], [detector], frame="odom"))
