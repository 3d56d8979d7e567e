"""Detections written as JSON lines, CSV and bags read back as they were written."""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from legdet.config import SimConfig
from legdet.detect import LegDetector
from legdet.detect.markers import STILL_SPEED_M_S, markers, track_poses
from legdet.detect.output import (
    CSV_HEADER,
    LEGS_TOPIC,
    MARKERS_TOPIC,
    PEOPLE_TOPIC,
    PEOPLE_TRACKED_TOPIC,
    TRACKS_TOPIC,
    DetectionRecord,
    write_detections,
)
from legdet.errors import DataFileError
from legdet.io import read_messages, read_scans
from legdet.results.tracks import Tracks
from legdet.sensors.laser import sensor
from legdet.sim import make_scenario, simulate


def _tracks(k: int, stamp: float) -> Tracks:
    return Tracks(
        stamp=stamp,
        frame_id="laser",
        scan_index=k,
        track_id=np.array([3, 8]),
        x=np.array([1.0, 2.0]),
        y=np.array([0.5, -0.5]),
        vx=np.array([0.0, 1.0]),
        vy=np.array([1.0, 0.0]),
        probability=np.array([0.9, 0.6], np.float32),
        covariance=np.tile(np.eye(2) * 0.01, (2, 1, 1)),
        age=np.array([4, 2]),
        misses=np.array([0, 1]),
    )


@pytest.fixture(scope="module")
def plain() -> list[DetectionRecord]:
    """Four simulated scans with people, then one without any return."""
    detector = LegDetector("simulator")  # the model of simulated LMS200 scans
    scans = simulate(make_scenario("group", 3, n_scans=4), SimConfig()).scans()
    spec = sensor("sick_lms200")
    scans.append(spec.make_scan(np.full(spec.n_beams, np.nan), stamp=scans[-1].stamp + 0.1))
    return [DetectionRecord(s, detector.detect(s, k)) for k, s in enumerate(scans)]


@pytest.fixture(scope="module")
def tracked(plain: list[DetectionRecord]) -> list[DetectionRecord]:
    return [
        DetectionRecord(r.scan, r.detections, _tracks(k, r.scan.stamp)) for k, r in enumerate(plain)
    ]


def test_json_lines_hold_every_scan(tmp_path: Path, plain: list[DetectionRecord]) -> None:
    out = tmp_path / "d.jsonl"
    assert write_detections(out, iter(plain)) == 5
    lines = [json.loads(line) for line in out.read_text(encoding="utf-8").splitlines()]
    assert len(lines) == 5
    for line, record in zip(lines, plain, strict=True):
        d = record.detections
        assert set(line) == {"scan_index", "stamp", "frame_id", "n_segments", "legs", "people"}
        assert (line["scan_index"], line["stamp"], line["n_segments"]) == (
            d.scan_index,
            d.stamp,
            d.n_segments,
        )
        assert [leg["segment"] for leg in line["legs"]] == d.legs.segment.tolist()
        np.testing.assert_allclose([leg["x"] for leg in line["legs"]], d.legs.x, atol=1e-6)
        for person, a, b in zip(line["people"], d.people.left_leg, d.people.right_leg, strict=True):
            assert person["legs"] == ([a] if b < 0 else [a, b])
            assert 0.0 <= person["probability"] <= 1.0
    assert lines[-1]["legs"] == lines[-1]["people"] == []


def test_json_lines_carry_tracks_when_tracking(
    tmp_path: Path, tracked: list[DetectionRecord]
) -> None:
    out = tmp_path / "t.jsonl"
    write_detections(out, tracked)
    first = json.loads(out.read_text(encoding="utf-8").splitlines()[0])
    assert first["tracks"] == [
        {"id": 3, "x": 1.0, "y": 0.5, "vx": 0.0, "vy": 1.0, "probability": 0.9},
        {"id": 8, "x": 2.0, "y": -0.5, "vx": 1.0, "vy": 0.0, "probability": 0.6},
    ]


def test_csv_has_a_row_per_leg_person_and_track(
    tmp_path: Path, plain: list[DetectionRecord], tracked: list[DetectionRecord]
) -> None:
    out = tmp_path / "d.csv"
    assert write_detections(out, plain) == 5
    with out.open(encoding="utf-8", newline="") as f:
        rows = list(csv.DictReader(f))
    assert tuple(rows[0]) == CSV_HEADER
    d = plain[0].detections
    first = [r for r in rows if r["scan_index"] == "0"]
    assert [r["kind"] for r in first] == ["leg"] * d.legs.n + ["person"] * d.people.n
    assert all(r["vx"] == r["vy"] == "" for r in first)
    assert float(first[0]["x"]) == pytest.approx(d.legs.x[0], abs=1e-6)
    empty = [r for r in rows if r["scan_index"] == "4"]
    assert len(empty) == 1
    assert (empty[0]["kind"], empty[0]["id"], empty[0]["x"]) == ("scan", "-1", "")
    write_detections(out, tracked)
    with out.open(encoding="utf-8", newline="") as f:
        tracks = [r for r in csv.DictReader(f) if r["kind"] == "track" and r["scan_index"] == "4"]
    assert [(r["id"], r["vx"], r["vy"]) for r in tracks] == [
        ("3", "0.0", "1.0"),
        ("8", "1.0", "0.0"),
    ]


@pytest.mark.parametrize("name", ["d.bag", "d.mcap", "d_db3"])
def test_a_bag_reads_back(tmp_path: Path, tracked: list[DetectionRecord], name: str) -> None:
    out = tmp_path / name
    assert write_detections(out, iter(tracked), scan_topic="/front") == 5
    scans = list(read_scans(out, "/front"))
    assert len(scans) == 5
    np.testing.assert_array_equal(scans[0].ranges, tracked[0].scan.ranges)
    legs = list(read_messages(out, LEGS_TOPIC))
    people = list(read_messages(out, PEOPLE_TOPIC))
    tracks = list(read_messages(out, TRACKS_TOPIC))
    markers = list(read_messages(out, MARKERS_TOPIC))
    assert len(legs) == len(people) == len(tracks) == len(markers) == 5
    for (t_ns, msg), record in zip(legs, tracked, strict=True):
        assert t_ns == round(record.scan.stamp * 1e9)
        assert msg.header.frame_id == record.scan.frame_id
        assert len(msg.poses) == record.detections.legs.n
        xs = [p.position.x for p in msg.poses]
        np.testing.assert_allclose(xs, record.detections.legs.x)
    assert [len(m.poses) for _, m in people] == [r.detections.people.n for r in tracked]
    yaw = [2 * math.atan2(p.orientation.z, p.orientation.w) for p in tracks[0][1].poses]
    np.testing.assert_allclose(yaw, [math.pi / 2, 0.0], atol=1e-9)  # direction of motion
    _, array = markers[0]
    first, *rest = array.markers
    assert first.action == 3  # DELETEALL
    d = tracked[0].detections
    namespaces = [m.ns for m in rest]
    assert namespaces.count("legdet/legs") == d.legs.n
    assert namespaces.count("legdet/people") == d.people.n
    texts = [m.text for m in rest if m.ns == "legdet/track_ids"]
    assert texts == ["3", "8"]
    assert all(m.type == 3 for m in rest if m.ns != "legdet/track_ids")  # cylinders


@pytest.mark.parametrize("name", ["d.bag", "d.mcap"])
def test_a_bag_holds_the_shared_poses_and_markers(
    tmp_path: Path, plain: list[DetectionRecord], name: str
) -> None:
    still = _tracks(0, plain[0].scan.stamp)
    slow = 0.5 * STILL_SPEED_M_S
    still = Tracks(**{**vars(still), "vx": np.array([slow, 1.0]), "vy": np.array([slow, 1.0])})
    record = DetectionRecord(plain[0].scan, plain[0].detections, still)
    write_detections(tmp_path / name, [record])
    ((_, poses),) = read_messages(tmp_path / name, TRACKS_TOPIC)
    yaw = [2 * math.atan2(p.orientation.z, p.orientation.w) for p in poses.poses]
    np.testing.assert_allclose(yaw, track_poses(still)[:, 2], atol=1e-12)
    assert yaw[0] == 0.0  # a person standing still has no direction
    ((_, array),) = read_messages(tmp_path / name, MARKERS_TOPIC)
    want = markers(record.detections, record.tracks)
    got = [
        (m.ns, m.id, m.type, m.action, m.pose.position.x, m.pose.position.y, m.pose.position.z,
         (m.scale.x, m.scale.y, m.scale.z), (m.color.r, m.color.g, m.color.b, m.color.a), m.text)
        for m in array.markers
    ]  # fmt: skip
    assert got == [  # colours are float32 in the message
        (w.ns, w.marker_id, w.type, w.action, w.x, w.y, w.z, w.scale,
         tuple(float(np.float32(c)) for c in w.rgba), w.text)
        for w in want
    ]  # fmt: skip


def test_a_bag_without_tracking_has_no_track_topic(
    tmp_path: Path, plain: list[DetectionRecord]
) -> None:
    out = tmp_path / "plain.mcap"
    write_detections(out, plain)
    with pytest.raises(DataFileError, match="no topic '/legdet/tracks'"):
        list(read_messages(out, TRACKS_TOPIC))
    assert len(list(read_messages(out, MARKERS_TOPIC))) == 5


def test_a_failure_midway_leaves_no_file(tmp_path: Path, plain: list[DetectionRecord]) -> None:
    def broken() -> Iterator[DetectionRecord]:
        yield plain[0]
        msg = "sensor unplugged"
        raise RuntimeError(msg)

    for name in ("d.jsonl", "d.csv", "d.bag", "d.mcap"):
        with pytest.raises(RuntimeError, match="unplugged"):
            write_detections(tmp_path / name, broken())
    assert list(tmp_path.iterdir()) == []


def test_a_folder_that_is_not_a_bag_is_not_replaced(
    tmp_path: Path, plain: list[DetectionRecord]
) -> None:
    (tmp_path / "keep").mkdir()
    (tmp_path / "keep" / "notes.txt").write_text("mine")
    with pytest.raises(DataFileError, match="not a ROS 2 bag; not replaced"):
        write_detections(tmp_path / "keep", plain)
    assert (tmp_path / "keep" / "notes.txt").read_text() == "mine"


def test_an_mcap_output_is_one_file_that_any_reader_opens(
    tmp_path: Path, tracked: list[DetectionRecord]
) -> None:
    out = tmp_path / "x.mcap"
    assert write_detections(out, tracked, scan_topic="/front") == 5
    assert out.is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.mcap"]  # no folder, no metadata
    assert out.read_bytes()[:8] == b"\x89MCAP0\r\n"
    with AnyReader([out]) as reader:
        topics = {c.topic: (c.msgtype, c.msgcount) for c in reader.connections}
    assert topics == {
        "/front": ("sensor_msgs/msg/LaserScan", 5),
        LEGS_TOPIC: ("geometry_msgs/msg/PoseArray", 5),
        PEOPLE_TOPIC: ("geometry_msgs/msg/PoseArray", 5),
        TRACKS_TOPIC: ("geometry_msgs/msg/PoseArray", 5),
        PEOPLE_TRACKED_TOPIC: ("leg_tracker/msg/PersonArray", 5),
        MARKERS_TOPIC: ("visualization_msgs/msg/MarkerArray", 5),
    }
    assert [len(m.poses) for _, m in read_messages(out, PEOPLE_TOPIC)] == [
        r.detections.people.n for r in tracked
    ]
    write_detections(out, tracked[:2], scan_topic="/front")  # an old file is replaced
    assert len(list(read_scans(out))) == 2


def test_an_mcap_output_does_not_replace_a_folder(
    tmp_path: Path, plain: list[DetectionRecord]
) -> None:
    out = tmp_path / "x.mcap"
    (out / "sub").mkdir(parents=True)
    (out / "metadata.yaml").write_text("old bag folder")
    with pytest.raises(DataFileError, match=r"x\.mcap: is a folder; an \.mcap output is one"):
        write_detections(out, plain)
    assert sorted(p.name for p in out.iterdir()) == ["metadata.yaml", "sub"]


def test_db3_and_other_names_are_still_bag_folders(
    tmp_path: Path, plain: list[DetectionRecord]
) -> None:
    for name in ("d.db3", "d_bag"):
        write_detections(tmp_path / name, plain)
        assert (tmp_path / name / "metadata.yaml").is_file()
        assert len(list(read_scans(tmp_path / name))) == 5


@pytest.mark.parametrize("name", ["d.bag", "d.mcap", "d_db3"])
def test_tracked_people_read_back_as_leg_tracker_person_arrays(
    tmp_path: Path, tracked: list[DetectionRecord], name: str
) -> None:
    out = tmp_path / name
    write_detections(out, tracked, scan_topic="/front")
    with AnyReader([out]) as reader:
        (connection,) = [c for c in reader.connections if c.topic == PEOPLE_TRACKED_TOPIC]
        assert connection.msgtype == "leg_tracker/msg/PersonArray"
        got: list[Any] = [
            reader.deserialize(raw, connection.msgtype)
            for _, _, raw in reader.messages(connections=[connection])
        ]
    assert len(got) == 5
    for msg, record in zip(got, tracked, strict=True):
        t = record.tracks
        assert t is not None
        assert msg.header.frame_id == record.scan.frame_id
        assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == divmod(
            round(record.scan.stamp * 1e9), 1_000_000_000
        )
        assert [p.id for p in msg.people] == t.track_id.tolist()
        np.testing.assert_allclose([p.pose.position.x for p in msg.people], t.x)
        np.testing.assert_allclose([p.pose.position.y for p in msg.people], t.y)
        yaw = [2 * math.atan2(p.pose.orientation.z, p.pose.orientation.w) for p in msg.people]
        np.testing.assert_allclose(yaw, track_poses(t)[:, 2], atol=1e-9)  # direction of motion


def test_a_bag_without_tracking_has_no_people_tracked(
    tmp_path: Path, plain: list[DetectionRecord]
) -> None:
    out = tmp_path / "plain.bag"
    write_detections(out, plain)
    with pytest.raises(DataFileError, match="no topic '/legdet/people_tracked'"):
        list(read_messages(out, PEOPLE_TRACKED_TOPIC))
