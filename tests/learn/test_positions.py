from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pytest
from numpy.typing import NDArray

from legdet.config import Config
from legdet.errors import DataFileError, FeatureError
from legdet.features.table import FeatureTable
from legdet.io.bags import LASERSCAN, BagTopic, write_bag
from legdet.learn.datasets import class_counts
from legdet.learn.positions import (
    DEFAULT_RADIUS_M,
    LEG_TRACKER_NEGATIVE_TOPICS,
    all_negative,
    label_by_positions,
    labelled_positions_table,
    leg_tracker_table,
    match_positions,
    negatives_table,
    read_positions,
)
from legdet.pipeline import extract_features
from legdet.sensors.laser import Scan

DATA = Path(__file__).resolve().parents[3] / "shared" / "data" / "leg_tracker"
POSE_ARRAY = "geometry_msgs/msg/PoseArray"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
POINT_STAMPED = "geometry_msgs/msg/PointStamped"
T0_NS = 1_700_000_000 * 10**9
PERIOD_NS = 100_000_000

Builder = Callable[[Mapping[str, Any], int | None], object]
Fmt = Literal["ros1", "db3"]


# --- helpers: scans with a leg and a box, and the messages beside them -----------------------


def make_scan(k: int, frame_id: str = "laser") -> Scan:
    """A scan with a leg-sized arc at 1 m (beams 80-87) and a box face at 2 m (beams 120-135)."""
    ranges = np.full(181, math.inf, np.float32)
    ranges[80 + k : 88 + k] = 1.0
    ranges[120:136] = 2.0
    return Scan(
        ranges,
        -math.pi / 2,
        math.pi / 180,
        0.05,
        8.0,
        stamp=(T0_NS + k * PERIOD_NS) * 1e-9,
        frame_id=frame_id,
    )


def leg_centroids(scans: Sequence[Scan]) -> NDArray[np.float64]:
    """Centroid of the leg (segment 0) of each scan."""
    _, table = extract_features(scans, Config(), source="bag", recording="x")
    first = table.segment_index == 0
    return np.column_stack([table.x[first], table.y[first]])


def header(types: Mapping[str, Any], seq: int | None, stamp_ns: int, frame_id: str) -> Any:
    fields: dict[str, Any] = {
        "stamp": types["builtin_interfaces/msg/Time"](
            sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9
        ),
        "frame_id": frame_id,
    }
    if seq is not None:
        fields["seq"] = seq
    return types["std_msgs/msg/Header"](**fields)


def laser(scan: Scan) -> Builder:
    stamp_ns = round(scan.stamp * 1e9)

    def build(types: Mapping[str, Any], seq: int | None) -> object:
        return types[LASERSCAN](
            header=header(types, seq, stamp_ns, scan.frame_id),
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


def point(types: Mapping[str, Any], xy: Sequence[float]) -> Any:
    return types["geometry_msgs/msg/Point"](x=float(xy[0]), y=float(xy[1]), z=0.0)


def pose(types: Mapping[str, Any], xy: Sequence[float]) -> Any:
    quaternion = types["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)
    return types["geometry_msgs/msg/Pose"](position=point(types, xy), orientation=quaternion)


def pose_array(points: NDArray[np.float64], stamp_ns: int = 0, frame_id: str = "laser") -> Builder:
    def build(types: Mapping[str, Any], seq: int | None) -> object:
        poses = [pose(types, p) for p in points]
        return types[POSE_ARRAY](header=header(types, seq, stamp_ns, frame_id), poses=poses)

    return build


def point_stamped(xy: Sequence[float], stamp_ns: int, frame_id: str = "laser") -> Builder:
    def build(types: Mapping[str, Any], seq: int | None) -> object:
        return types[POINT_STAMPED](
            header=header(types, seq, stamp_ns, frame_id), point=point(types, xy)
        )

    return build


def pose_stamped(xy: Sequence[float], stamp_ns: int, frame_id: str = "laser") -> Builder:
    def build(types: Mapping[str, Any], seq: int | None) -> object:
        return types[POSE_STAMPED](
            header=header(types, seq, stamp_ns, frame_id), pose=pose(types, xy)
        )

    return build


def scan_topic(scans: Sequence[Scan], name: str = "/scan") -> BagTopic:
    return BagTopic(name, LASERSCAN, [(round(s.stamp * 1e9), laser(s)) for s in scans])


def unstamped_positions(
    scans: Sequence[Scan], per_scan: Sequence[NDArray[np.float64]], name: str = "/legs"
) -> BagTopic:
    """PoseArrays with a zero stamp, each written 1 us before its scan (as in leg_tracker)."""
    messages = [
        (round(s.stamp * 1e9) - 1000, pose_array(p, frame_id=s.frame_id))
        for s, p in zip(scans, per_scan, strict=True)
    ]
    return BagTopic(name, POSE_ARRAY, messages)


def bag_path(tmp_path: Path, fmt: Fmt = "ros1", stem: str = "run") -> Path:
    return tmp_path / (f"{stem}.bag" if fmt == "ros1" else stem)


def leg_positions(scans: Sequence[Scan]) -> list[NDArray[np.float64]]:
    """Scan 0: its leg, 3 cm off; scan 1: nobody; scan 2: its leg and a point in empty space."""
    legs = leg_centroids(scans)
    return [
        legs[[0]] + [0.03, 0.0],
        np.zeros((0, 2)),
        np.vstack([legs[2], [5.0, 5.0]]),
    ]


# --- pairing and labelling -------------------------------------------------------------------


@pytest.mark.parametrize("fmt", ["ros1", "db3"])
def test_unstamped_positions_pair_by_order_and_label_the_leg(tmp_path: Path, fmt: Fmt) -> None:
    scans = [make_scan(k) for k in range(3)]
    positions = leg_positions(scans)
    path = bag_path(tmp_path, fmt)
    write_bag(path, [scan_topic(scans), unstamped_positions(scans, positions)], fmt)

    got_scans, got = read_positions(path, "/scan", "/legs")
    assert len(got_scans) == 3
    for a, b in zip(got, positions, strict=True):
        np.testing.assert_allclose(a, b)

    table = labelled_positions_table(path, "/scan", "/legs", Config())
    assert table.n_rows == 6
    assert table.scan_index.tolist() == [0, 0, 1, 1, 2, 2]
    assert table.label.tolist() == [1, -1, -1, -1, 1, -1]
    assert set(table.recording.tolist()) == {f"{path.name}:/scan"}
    assert set(table.source.tolist()) == {"bag"}
    assert "/legs" in table.metadata["labels"]


def test_recording_name_and_radius_are_used(tmp_path: Path) -> None:
    scans = [make_scan(k) for k in range(3)]
    path = bag_path(tmp_path)
    write_bag(path, [scan_topic(scans), unstamped_positions(scans, leg_positions(scans))])
    table = labelled_positions_table(path, "/scan", "/legs", Config(), 0.02, recording="r1")
    assert set(table.recording.tolist()) == {"r1"}
    assert table.label.tolist() == [-1, -1, -1, -1, 1, -1]  # the 3 cm offset is too far


def test_unstamped_count_mismatch_raises(tmp_path: Path) -> None:
    scans = [make_scan(k) for k in range(3)]
    path = bag_path(tmp_path)
    write_bag(path, [scan_topic(scans), unstamped_positions(scans[:2], leg_positions(scans)[:2])])
    with pytest.raises(
        DataFileError, match=r"run\.bag: 2 messages on /legs but 3 scans on /scan; .* by order"
    ):
        read_positions(path, "/scan", "/legs")


def test_stamped_positions_pair_by_nearest_stamp(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    scans = [make_scan(k) for k in range(3)]
    legs = leg_centroids(scans)
    stamp = [round(s.stamp * 1e9) for s in scans]
    messages = [
        (stamp[2] + 20_000_000, pose_array(legs[[2]], stamp[2] + 20_000_000)),  # 20 ms late
        (stamp[0] - 30_000_000, pose_array(legs[[0]], stamp[0] - 30_000_000)),  # 30 ms early
        (stamp[2] + 10**10, pose_array(legs[[1]], stamp[2] + 10**10)),  # 10 s late: no scan
    ]
    path = bag_path(tmp_path)
    write_bag(path, [scan_topic(scans), BagTopic("/legs", POSE_ARRAY, messages)])
    with caplog.at_level(logging.WARNING, logger="legdet.learn.positions"):
        _, positions = read_positions(path, "/scan", "/legs")
    assert "1 of 3 positions messages have no scan on /scan within 0.05 s" in caplog.text
    assert [p.shape[0] for p in positions] == [1, 0, 1]
    np.testing.assert_allclose(positions[0], legs[[0]])
    np.testing.assert_allclose(positions[2], legs[[2]])
    _, strict = read_positions(path, "/scan", "/legs", tolerance_s=0.025)
    assert [p.shape[0] for p in strict] == [0, 0, 1]


def test_point_stamped_and_pose_stamped_messages_join_per_scan(tmp_path: Path) -> None:
    scans = [make_scan(k) for k in range(2)]
    stamp = [round(s.stamp * 1e9) for s in scans]
    points = BagTopic(
        "/points",
        POINT_STAMPED,
        [
            (stamp[1], point_stamped((1.0, 2.0), stamp[1])),
            (stamp[1], point_stamped((3.0, 4.0), stamp[1])),
        ],
    )
    poses = BagTopic("/poses", POSE_STAMPED, [(stamp[0], pose_stamped((0.5, -0.5), stamp[0]))])
    path = bag_path(tmp_path)
    write_bag(path, [scan_topic(scans), points, poses])
    _, by_point = read_positions(path, "/scan", "/points")
    assert by_point[0].shape == (0, 2)
    np.testing.assert_allclose(by_point[1], [[1.0, 2.0], [3.0, 4.0]])
    _, by_pose = read_positions(path, "/scan", "/poses")
    np.testing.assert_allclose(by_pose[0], [[0.5, -0.5]])
    assert by_pose[1].shape == (0, 2)


def test_mixed_stamps_raise(tmp_path: Path) -> None:
    scans = [make_scan(k) for k in range(2)]
    stamp = round(scans[1].stamp * 1e9)
    messages = [
        (stamp - 1000, pose_array(np.zeros((0, 2)))),
        (stamp, pose_array(np.zeros((0, 2)), stamp)),
    ]
    path = bag_path(tmp_path)
    write_bag(path, [scan_topic(scans), BagTopic("/legs", POSE_ARRAY, messages)])
    with pytest.raises(DataFileError, match=r"/legs: 1 of 2 messages have a stamp; expected all"):
        read_positions(path, "/scan", "/legs")


def test_positions_in_another_frame_raise(tmp_path: Path) -> None:
    scans = [make_scan(0)]
    messages = [(round(scans[0].stamp * 1e9), pose_array(np.zeros((1, 2)), frame_id="map"))]
    path = bag_path(tmp_path)
    write_bag(path, [scan_topic(scans), BagTopic("/legs", POSE_ARRAY, messages)])
    with pytest.raises(
        DataFileError, match=r"message 0 is in frame 'map' but its scan 0 .* 'laser'"
    ):
        read_positions(path, "/scan", "/legs")


def test_positions_topic_of_another_type_raises(tmp_path: Path) -> None:
    scans = [make_scan(k) for k in range(2)]
    path = bag_path(tmp_path)
    write_bag(path, [scan_topic(scans), scan_topic(scans, "/scan2")])
    with pytest.raises(
        DataFileError, match=r"run\.bag:/scan2: type sensor_msgs/msg/LaserScan; expected one of"
    ):
        read_positions(path, "/scan", "/scan2")


def test_missing_positions_topic_raises(tmp_path: Path) -> None:
    path = bag_path(tmp_path)
    write_bag(path, [scan_topic([make_scan(0)])])
    with pytest.raises(DataFileError, match=r"no topic '/legs'"):
        read_positions(path, "/scan", "/legs")


# --- matching on hand-made tables ------------------------------------------------------------


def hand_table(x: Sequence[float], scan_index: Sequence[int], recording: str = "r") -> FeatureTable:
    n = len(x)
    return FeatureTable(
        feature_set="test",
        columns=("a",),
        values=np.zeros((n, 1)),
        source=np.full(n, "file"),
        recording=np.full(n, recording),
        scan_index=np.asarray(scan_index),
        segment_index=np.zeros(n, np.int64),
        stamp=np.zeros(n),
        x=np.asarray(x, np.float64),
        y=np.zeros(n),
        range=np.abs(np.asarray(x, np.float64)),
        label=np.zeros(n, np.int8),
    )


def test_match_positions_counts_ambiguities() -> None:
    # scan 0: segments at x=0, 0.15, 1; scan 1: segments at x=0, 2 (no position in scan 2)
    table = hand_table([0.0, 0.15, 1.0, 0.0, 2.0], [0, 0, 0, 1, 1])
    positions = [np.array([[0.07, 0.0], [0.1, 0.0], [5.0, 0.0]]), np.array([[2.0, 0.05]])]
    matches = match_positions(table, [*positions, np.zeros((0, 2))], radius_m=0.1)
    pairs = sorted(zip(matches.row.tolist(), matches.position.tolist(), strict=True))
    assert pairs == [(0, 0), (0, 1), (1, 0), (1, 1), (4, 3)]
    assert matches.n_positions == 4
    assert matches.n_matched_positions == 3
    assert matches.n_matched_rows == 3
    assert matches.n_rows_at_several_positions == 2
    assert matches.n_positions_at_several_rows == 2


def test_label_by_positions_leaves_the_rest_unknown() -> None:
    table = hand_table([0.0, 1.0, 0.0, 2.0], [0, 0, 1, 1])
    out = label_by_positions(table, [np.array([[0.02, 0.0]]), np.zeros((0, 2))])
    assert out.label.tolist() == [1, -1, -1, -1]
    assert DEFAULT_RADIUS_M == 0.1


def test_all_negative() -> None:
    assert all_negative(hand_table([0.0, 1.0], [0, 3])).label.tolist() == [0, 0]


@pytest.mark.parametrize(
    ("table", "positions", "radius", "match"),
    [
        (hand_table([0.0], [0]), [np.zeros((1, 2))], 0.0, "radius_m 0.0; expected > 0"),
        (hand_table([0.0], [2]), [np.zeros((1, 2))], 0.1, "a row of scan 2 but positions for 1"),
        (hand_table([0.0], [0]), [np.zeros((1, 3))], 0.1, r"scan 0 have shape \(1, 3\)"),
        (hand_table([0.0], [0]), [np.full((1, 2), np.nan)], 0.1, "or are not finite"),
        (
            FeatureTable.concatenate([hand_table([0.0], [0], "a"), hand_table([0.0], [0], "b")]),
            [np.zeros((1, 2))],
            0.1,
            r"holds 2 recordings \(a, b\)",
        ),
    ],
)
def test_match_positions_errors(
    table: FeatureTable, positions: list[NDArray[np.float64]], radius: float, match: str
) -> None:
    with pytest.raises(FeatureError, match=match):
        match_positions(table, positions, radius)


# --- negatives and the leg_tracker layout ----------------------------------------------------


def test_negatives_table_reads_every_laserscan_topic(tmp_path: Path) -> None:
    scans = [make_scan(k) for k in range(2)]
    path = bag_path(tmp_path, stem="empty_room")
    extra = unstamped_positions(scans, [np.zeros((0, 2))] * 2)
    write_bag(path, [scan_topic(scans, "/front"), scan_topic(scans, "/rear"), extra])
    table = negatives_table(path, None, Config())
    assert table.n_rows == 8
    assert (table.label == 0).all()
    assert sorted(set(table.recording.tolist())) == [
        "empty_room.bag:/front",
        "empty_room.bag:/rear",
    ]
    rear = negatives_table(path, ["/rear"], Config())
    assert set(rear.recording.tolist()) == {"empty_room.bag:/rear"}
    assert rear.n_rows == 4


def test_negatives_table_needs_a_laserscan_topic(tmp_path: Path) -> None:
    path = bag_path(tmp_path)
    write_bag(path, [unstamped_positions([make_scan(0)], [np.zeros((0, 2))])])
    with pytest.raises(DataFileError, match="no LaserScan topic to read negatives from"):
        negatives_table(path, None, Config())


def test_leg_tracker_table_on_a_layout_like_it(tmp_path: Path) -> None:
    scans = [make_scan(k, "right_laser") for k in range(3)]
    legs = leg_centroids(scans)
    positions = [legs[[0]], legs[[1]], np.zeros((0, 2))]
    topics = [
        scan_topic(scans, "/training_scan"),
        unstamped_positions(scans, positions, "/leg_cluster_positions"),
    ]
    write_bag(tmp_path / "positive_1_extracted.bag", topics)
    write_bag(tmp_path / "positive_3_extracted.bag", topics)
    write_bag(
        tmp_path / "negative_2.bag", [scan_topic(scans, t) for t in LEG_TRACKER_NEGATIVE_TOPICS]
    )
    table = leg_tracker_table(tmp_path, Config())
    assert class_counts(table) == {"legs": 4, "not_legs": 18, "unknown": 8}
    assert table.recording[0] == "positive_1_extracted.bag:/training_scan"
    assert "negative_2.bag" in table.metadata["labels"]


def test_leg_tracker_table_on_another_folder_raises(tmp_path: Path) -> None:
    with pytest.raises(DataFileError, match=r"found 0 positive bags and no negative_2\.bag"):
        leg_tracker_table(tmp_path, Config())


# --- the real leg_tracker bags ---------------------------------------------------------------


@pytest.mark.skipif(not DATA.is_dir(), reason=f"leg_tracker bags not found at {DATA}")
def test_real_leg_tracker_counts() -> None:
    bag = DATA / "positive_1_extracted.bag"
    scans, positions = read_positions(bag, "/training_scan", "/leg_cluster_positions")
    assert len(scans) == len(positions) == 197
    assert sum(p.shape[0] for p in positions) == 324
    table = leg_tracker_table(DATA, Config())
    counts = class_counts(table)
    assert 1_500 <= counts["legs"] <= 2_000
    assert counts["not_legs"] > 10_000
    assert counts["unknown"] > 10_000
    assert np.unique(table.recording).size == 9
