"""Ground truth from bags (simulated recordings), visibility, and pairing with predictions."""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray

from legdet.config import SimConfig
from legdet.errors import ConfigError, DataFileError
from legdet.evaluate.truth import align, keep_visible, read_truth_bag
from legdet.io.bags import LASERSCAN, BagTopic, write_bag
from legdet.results.positions import ScanPositions
from legdet.sensors.laser import Scan, sensor
from legdet.sim.export import write_recording_bag
from legdet.sim.recording import Recording
from legdet.sim.scenarios import make_scenario
from legdet.sim.simulate import simulate

Builder = Callable[[Mapping[str, Any], int | None], object]
POSE_ARRAY = "geometry_msgs/msg/PoseArray"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"


@pytest.fixture(scope="module")
def recording() -> Recording:
    return simulate(make_scenario("group", 3, 6), SimConfig())


@pytest.fixture(scope="module")
def sim_bag(recording: Recording, tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("sim") / "group_bag"
    write_recording_bag(recording, path)
    return path


def in_laser_frame(recording: Recording, k: int) -> NDArray[np.float64]:
    x, y, yaw = recording.robot_pose[k]
    d = recording.person_xy[recording.person_scan == k] - [x, y]
    c, s = math.cos(yaw), math.sin(yaw)
    return np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]])


def test_people_in_map_are_moved_into_the_laser_frame(recording: Recording, sim_bag: Path) -> None:
    truth = read_truth_bag(sim_bag, "/people", min_points=0)
    assert truth.scan_index.tolist() == list(range(6))
    np.testing.assert_allclose(truth.stamp, recording.stamp, atol=1e-9)
    for k in range(6):
        np.testing.assert_allclose(truth.xy[truth.of(k)], in_laser_frame(recording, k), atol=1e-6)
        assert truth.ids[truth.of(k)].tolist() == list(range(25))


def test_only_people_the_laser_sees_are_kept(recording: Recording, sim_bag: Path) -> None:
    truth = read_truth_bag(sim_bag, "/people")
    scans = recording.scans()
    assert 0 < truth.n < 6 * 25  # the LMS200 looks forward over 180 degrees: some are behind
    for k in range(6):
        x, y = scans[k].points()
        for p in truth.xy[truth.of(k)]:
            assert np.count_nonzero(np.hypot(x - p[0], y - p[1]) <= 0.4) >= 3
    # the people kept are those that 3 or more beams hit (the simulator knows: beam_person)
    beam_person = recording.beam_person()
    for k in range(6):
        hits = np.bincount(beam_person[k][beam_person[k] >= 0], minlength=25)
        assert set(truth.ids[truth.of(k)].tolist()) == set(np.flatnonzero(hits >= 3).tolist())


def test_keep_visible_counts_points_near_each_person() -> None:
    spec = sensor("sick_lms200")
    ranges = np.full(spec.n_beams, 8.0, np.float32)
    ranges[175:186] = 2.0  # a blob straight ahead at 2 m (beams around 0 degrees)
    scan = spec.make_scan(ranges)
    truth = ScanPositions.from_scans([0], [0.0], [[[2.1, 0.0], [-2.0, 0.0], [4.0, 0.0]]])
    kept = keep_visible(truth, {0: scan}, min_points=3, radius_m=0.4)
    assert kept.xy.tolist() == [[2.1, 0.0]]
    assert kept.ids.tolist() == [0]
    assert keep_visible(truth, {0: scan}, min_points=0).n == 3
    with pytest.raises(DataFileError, match="no scan for ground-truth scan index 0"):
        keep_visible(truth, {}, min_points=1)


def header(types: Mapping[str, Any], seq: int | None, t: int, frame: str) -> Any:
    fields: dict[str, Any] = {
        "stamp": types["builtin_interfaces/msg/Time"](sec=t // 10**9, nanosec=t % 10**9),
        "frame_id": frame,
    }
    if seq is not None:
        fields["seq"] = seq
    return types["std_msgs/msg/Header"](**fields)


def laser(scan: Scan) -> Builder:
    t = round(scan.stamp * 1e9)

    def build(types: Mapping[str, Any], seq: int | None) -> object:
        return types[LASERSCAN](
            header=header(types, seq, t, scan.frame_id),
            angle_min=scan.angle_min,
            angle_max=scan.angle_max,
            angle_increment=scan.angle_increment,
            time_increment=0.0,
            scan_time=0.1,
            range_min=scan.range_min,
            range_max=scan.range_max,
            ranges=np.array(scan.ranges, np.float32),
            intensities=np.zeros(0, np.float32),
        )

    return build


def pose(types: Mapping[str, Any], x: float, y: float, yaw: float) -> Any:
    q = types["geometry_msgs/msg/Quaternion"](
        x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2)
    )
    point = types["geometry_msgs/msg/Point"](x=x, y=y, z=0.0)
    return types["geometry_msgs/msg/Pose"](position=point, orientation=q)


def people(t: int, frame: str) -> Builder:
    def build(types: Mapping[str, Any], seq: int | None) -> object:
        poses = [pose(types, 3.0, 1.0, 0.0)]
        return types[POSE_ARRAY](header=header(types, seq, t, frame), poses=poses)

    return build


def robot(t: int, frame: str) -> Builder:
    def build(types: Mapping[str, Any], seq: int | None) -> object:
        return types[POSE_STAMPED](
            header=header(types, seq, t, frame), pose=pose(types, 1.0, 0.0, math.pi / 2)
        )

    return build


@pytest.fixture(scope="module")
def poses_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """3 scans; one person at (3, 1) in frame laser and in frame map; the robot at (1, 0) facing
    +y in frames map (/robot_pose) and odom (/odom_pose)."""
    spec = sensor("sick_lms200")
    scans = [
        spec.make_scan(np.full(spec.n_beams, 5.0, np.float32), 1.0 + 0.1 * k) for k in range(3)
    ]
    stamps = [round(s.stamp * 1e9) for s in scans]
    path = tmp_path_factory.mktemp("poses") / "bag"
    write_bag(
        path,
        [
            BagTopic(
                "/scan",
                LASERSCAN,
                iter([(t, laser(s)) for t, s in zip(stamps, scans, strict=True)]),
            ),
            BagTopic("/people_laser", POSE_ARRAY, iter([(t, people(t, "laser")) for t in stamps])),
            BagTopic("/people_map", POSE_ARRAY, iter([(t, people(t, "map")) for t in stamps])),
            BagTopic("/robot_pose", POSE_STAMPED, iter([(t, robot(t, "map")) for t in stamps])),
            BagTopic("/odom_pose", POSE_STAMPED, iter([(t, robot(t, "odom")) for t in stamps])),
        ],
        "db3",
    )
    return path


def test_people_in_the_scan_frame_are_used_as_they_are(poses_bag: Path) -> None:
    truth = read_truth_bag(poses_bag, "/people_laser", min_points=0)
    assert truth.xy.tolist() == [[3.0, 1.0]] * 3
    assert truth.stamp.tolist() == pytest.approx([1.0, 1.1, 1.2])


def test_people_in_map_turn_with_the_robot(poses_bag: Path) -> None:
    # robot at (1, 0) facing +y: the person at (3, 1) is 1 m ahead (x) and 2 m to the right (-y)
    truth = read_truth_bag(poses_bag, "/people_map", min_points=0)
    np.testing.assert_allclose(truth.xy, [[1.0, -2.0]] * 3, atol=1e-9)


def test_poses_in_another_frame_are_an_error(poses_bag: Path) -> None:
    with pytest.raises(
        DataFileError, match=r"frame\(s\) map but the poses on /odom_pose in 'odom'"
    ):
        read_truth_bag(poses_bag, "/people_map", pose_topic="/odom_pose", min_points=0)


def test_the_wrong_message_type_is_an_error(poses_bag: Path) -> None:
    with pytest.raises(DataFileError, match="type geometry_msgs/msg/PoseStamped; expected"):
        read_truth_bag(poses_bag, "/robot_pose", min_points=0)


# --- pairing scans ------------------------------------------------------------------------------


def scans_at(indices: list[int], stamps: list[float]) -> ScanPositions:
    return ScanPositions.from_scans(indices, stamps, [[[float(i), 0.0]] for i in indices])


def test_align_listed_keeps_the_common_scans(caplog: pytest.LogCaptureFixture) -> None:
    pred = scans_at([0, 1, 2, 3], [0.0, 0.1, 0.2, 0.3])
    truth = scans_at([3, 1, 5], [0.3, 0.1, 0.5])
    with caplog.at_level(logging.WARNING):
        a = align(pred, truth, annotated="listed")
    assert a.predictions.scan_index.tolist() == a.truth.scan_index.tolist() == [3, 1]
    assert "1 ground-truth scans have no prediction, 2 prediction scans no ground truth" in (
        caplog.text
    )
    assert (a.n_unlisted, a.n_prediction_scans_left_out, a.n_predictions_left_out) == (0, 2, 2)
    assert (a.n_truth_scans_left_out, a.n_truth_left_out) == (1, 1)


def test_align_all_takes_unlisted_prediction_scans_as_empty() -> None:
    # truth lists scans 1 and 3 (and 5, which has no prediction scan); scans 0 and 2 of the
    # predictions were annotated too, with nobody in them: their detections must count.
    pred = scans_at([0, 1, 2, 3], [0.0, 0.1, 0.2, 0.3])
    truth = scans_at([3, 1, 5], [0.3, 0.1, 0.5])
    a = align(pred, truth)  # annotated="all" is the default
    assert a.annotated == "all"
    assert a.predictions.scan_index.tolist() == a.truth.scan_index.tolist() == [0, 1, 2, 3]
    assert a.truth.counts.tolist() == [0, 1, 0, 1]
    assert a.truth.xy[:, 0].tolist() == [1.0, 3.0]  # scan k's truth is at x = k
    assert a.predictions.n == 4
    assert (a.n_unlisted, a.n_prediction_scans_left_out, a.n_predictions_left_out) == (2, 0, 0)
    assert (a.n_truth_scans_left_out, a.n_truth_left_out) == (1, 1)


def test_align_all_by_stamp_uses_the_prediction_scans() -> None:
    pred = scans_at([0, 1, 2], [10.0, 10.1, 10.2])
    truth = scans_at([6, 5], [10.11, 10.01])  # other numbering, other order
    a = align(pred, truth, annotated="all")
    assert a.truth.scan_index.tolist() == [0, 1, 2]
    assert a.truth.stamp.tolist() == [10.0, 10.1, 10.2]
    assert a.truth.xy[:, 0].tolist() == [5.0, 6.0]
    assert a.truth.counts.tolist() == [1, 1, 0]
    assert a.n_unlisted == 1


def test_align_by_stamp_when_indices_differ_in_time() -> None:
    pred = scans_at([0, 1, 2], [10.0, 10.1, 10.2])
    truth = scans_at([5, 6, 7], [10.01, 10.11, 10.5])  # other numbering; 10.5 has no scan
    a = align(pred, truth, annotated="listed")
    assert a.predictions.scan_index.tolist() == [0, 1]
    assert a.truth.scan_index.tolist() == [5, 6]
    shifted = scans_at([0, 1, 2], [10.1, 10.2, 10.3])  # same numbers, other times
    a = align(pred, shifted, annotated="listed")
    pairs = zip(a.predictions.scan_index.tolist(), a.truth.scan_index.tolist(), strict=True)
    assert list(pairs) == [(1, 0), (2, 1)]


def test_align_without_stamps_goes_by_index() -> None:
    a = align(scans_at([0, 1], [0.0, 0.0]), scans_at([1, 2], [3.0, 4.0]), annotated="listed")
    assert a.predictions.scan_index.tolist() == [1]


def test_align_errors() -> None:
    with pytest.raises(DataFileError, match="no scan of the predictions"):
        align(scans_at([0], [1.0]), scans_at([1], [5.0]))
    with pytest.raises(ConfigError, match="annotated 'some'; expected all or listed"):
        align(scans_at([0], [1.0]), scans_at([0], [1.0]), annotated="some")  # type: ignore[arg-type]
