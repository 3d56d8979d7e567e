"""LaserScan messages read from their bytes equal rosbags' own deserialization."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from legdet.io.bags import BagFormat, laserscan_message, read_scans, write_scans
from legdet.io.laserscan import (
    ROS1_MD5,
    ROS2_RIHS01,
    laserscan_reader,
    scan_from_cdr,
    scan_from_ros1,
)
from legdet.sensors.laser import Scan


def _scans() -> list[Scan]:
    rng = np.random.default_rng(3)
    scans = []
    for k, (n, frame) in enumerate([(181, "laser"), (32, "a"), (7, "front_laser_x"), (360, "")]):
        ranges = rng.uniform(0.1, 9.0, n).astype(np.float32)
        ranges[::5] = np.inf
        ranges[1::7] = np.nan
        scans.append(
            Scan(
                ranges=ranges,
                angle_min=-1.2 + 0.1 * k,
                angle_increment=2.0 * np.pi / 360 if n == 360 else 0.01,
                range_min=0.05,
                range_max=10.0,
                stamp=1e9 + 0.1 * k if k != 2 else 0.0,
                time_increment=1e-5 * k,
                frame_id=frame,
                intensities=rng.uniform(0, 100, n).astype(np.float32)
                if k % 2
                else np.zeros(0, np.float32),
            )
        )
    return scans


def _generic(bag: Path) -> list[Scan]:
    """The scans as rosbags deserializes them (the path legdet took for every message)."""
    scans = []
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
        for connection, t_ns, raw in reader.messages():
            m: Any = reader.deserialize(raw, connection.msgtype)
            sec, nanosec = m.header.stamp.sec, m.header.stamp.nanosec
            stamp = sec + nanosec * 1e-9 if (sec or nanosec) else t_ns * 1e-9
            scans.append(Scan.from_message(m, stamp=stamp))
    return scans


def _same(a: Scan, b: Scan) -> None:
    np.testing.assert_array_equal(a.ranges, b.ranges)
    np.testing.assert_array_equal(a.intensities, b.intensities)
    for name in ("angle_min", "angle_increment", "range_min", "range_max", "stamp"):
        assert getattr(a, name) == getattr(b, name), name
    assert (a.time_increment, a.frame_id) == (b.time_increment, b.frame_id)


@pytest.mark.parametrize(("fmt", "name"), [("ros1", "s.bag"), ("db3", "s"), ("mcap", "s")])
def test_bytes_reader_equals_rosbags(tmp_path: Path, fmt: BagFormat, name: str) -> None:
    scans = _scans()
    write_scans(tmp_path / name, scans, fmt=fmt)
    bag = tmp_path / name
    fast = list(read_scans(bag))
    generic = _generic(bag)
    assert len(fast) == len(generic) == len(scans)
    for a, b in zip(fast, generic, strict=True):
        _same(a, b)


def _message(store: Any, scan: Scan, seq: int | None = None) -> object:
    return laserscan_message(store.types, seq, scan=scan, stamp_ns=123)


@pytest.mark.parametrize("little_endian", [True, False])
def test_big_and_little_endian_cdr(little_endian: bool) -> None:
    store = get_typestore(Stores.ROS2_HUMBLE)
    for scan in _scans():
        message = _message(store, scan)
        raw = store.serialize_cdr(message, "sensor_msgs/msg/LaserScan", little_endian=little_endian)
        back: Any = store.deserialize_cdr(raw, "sensor_msgs/msg/LaserScan")
        want = Scan.from_message(back, stamp=back.header.stamp.nanosec * 1e-9)
        _same(scan_from_cdr(bytes(raw), 123, "x"), want)


def test_the_standard_hashes_are_those_of_rosbags_stores() -> None:
    for store in (Stores.ROS2_HUMBLE, Stores.ROS2_JAZZY):
        assert get_typestore(store).hash_rihs01("sensor_msgs/msg/LaserScan") == ROS2_RIHS01
    noetic = get_typestore(Stores.ROS1_NOETIC)
    assert noetic.generate_msgdef("sensor_msgs/msg/LaserScan")[1] == ROS1_MD5
    assert laserscan_reader(noetic, is_ros2=False) is scan_from_ros1
    assert laserscan_reader(get_typestore(Stores.ROS2_HUMBLE), is_ros2=True) is scan_from_cdr


def test_another_definition_goes_through_rosbags() -> None:
    store = get_typestore(Stores.EMPTY)
    humble = dict(get_typestore(Stores.ROS2_HUMBLE).fielddefs)  # Header, Time
    del humble["sensor_msgs/msg/LaserScan"]
    store.register(humble)
    store.register(
        get_types_from_msg(
            "std_msgs/Header header\nfloat32 angle_min\nfloat64[] ranges",
            "sensor_msgs/msg/LaserScan",
        )
    )
    assert laserscan_reader(store, is_ros2=True) is None
    assert laserscan_reader(store, is_ros2=False) is None
    assert laserscan_reader(get_typestore(Stores.EMPTY), is_ros2=False) is None


def test_truncated_and_padded_messages_are_refused() -> None:
    store = get_typestore(Stores.ROS1_NOETIC)
    raw = bytes(store.serialize_ros1(_message(store, _scans()[1], 0), "sensor_msgs/msg/LaserScan"))
    assert scan_from_ros1(raw, 0, "x").n_beams == 32
    for bad in (raw[:10], raw[:40], raw[:-4], raw + b"\0"):
        with pytest.raises(ValueError, match=r"x: LaserScan message of \d+ bytes"):
            scan_from_ros1(bad, 0, "x")
    cdr = bytes(
        get_typestore(Stores.ROS2_HUMBLE).serialize_cdr(
            _message(get_typestore(Stores.ROS2_HUMBLE), _scans()[1]), "sensor_msgs/msg/LaserScan"
        )
    )
    with pytest.raises(ValueError, match="x: LaserScan message of"):
        scan_from_cdr(cdr[:-8], 0, "x")
    with pytest.raises(ValueError, match="CDR encapsulation 0003"):
        scan_from_cdr(b"\0\3" + cdr[2:], 0, "x")
