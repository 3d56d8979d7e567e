"""A ROS 1 bag's messages read straight from its chunks equal rosbags' ``Reader.messages``."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag1 import Reader, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from legdet.io.bags import laserscan_message, read_scans
from legdet.io.laserscan import LASERSCAN, scan_from_ros1
from legdet.io.rosbag1 import is_standard_laserscan, raw_messages
from legdet.sensors.laser import Scan

STORE = get_typestore(Stores.ROS1_NOETIC)
STRING = "std_msgs/msg/String"


def _scan(k: int) -> Scan:
    ranges = np.linspace(0.5, 5.0, 40, dtype=np.float32) + np.float32(0.01 * k)
    return Scan(ranges, -1.0, 0.05, 0.1, 8.0, stamp=10.0 + 0.1 * k, frame_id=f"laser{k % 3}")


def _laserscan(k: int) -> bytes:
    message = laserscan_message(STORE.types, k, scan=_scan(k), stamp_ns=int(1e10) + k)
    return bytes(STORE.serialize_ros1(message, LASERSCAN))


def _string(k: int) -> bytes:
    return bytes(STORE.serialize_ros1(STORE.types[STRING](data="x" * k), STRING))


def _write(path: Path, compression: Writer.CompressionFormat | None, threshold: int) -> None:
    """Two LaserScan connections on /scan (interleaved, times out of order) and a String topic."""
    writer = Writer(path)
    if compression is not None:
        writer.set_compression(compression)
    writer.chunk_threshold = threshold
    with writer:
        scan_a = writer.add_connection("/scan", LASERSCAN, typestore=STORE, callerid="/a")
        scan_b = writer.add_connection("/scan", LASERSCAN, typestore=STORE, callerid="/b")
        text = writer.add_connection("/chatter", STRING, typestore=STORE)
        for k in range(60):
            t_ns = 1_000_000 * ((7 * k) % 60)  # a permutation of the times
            writer.write(scan_a if k % 2 else scan_b, t_ns, _laserscan(k))
            writer.write(text, t_ns + 1, _string(k))


COMPRESSIONS = [None, Writer.CompressionFormat.BZ2, Writer.CompressionFormat.LZ4]


@pytest.mark.parametrize("compression", COMPRESSIONS)
@pytest.mark.parametrize("threshold", [1 << 20, 3_000])
def test_messages_equal_those_of_rosbags(
    tmp_path: Path, compression: Writer.CompressionFormat | None, threshold: int
) -> None:
    bag = tmp_path / "b.bag"
    _write(bag, compression, threshold)
    with Reader(bag) as reader:
        assert len(reader.chunks) > (threshold < 10_000)
        for topics in (["/scan"], ["/chatter"], ["/scan", "/chatter"]):
            connections = [c for c in reader.connections if c.topic in topics]
            want = [(t, raw) for _, t, raw in reader.messages(connections)]
            have = [(t, bytes(raw)) for t, raw in raw_messages(reader, connections)]
            assert have == want


def test_scans_of_several_connections_equal_the_parsed_messages(tmp_path: Path) -> None:
    bag = tmp_path / "b.bag"
    _write(bag, Writer.CompressionFormat.LZ4, 3_000)
    scans = list(read_scans(bag, "/scan"))
    with Reader(bag) as reader:
        connections = [c for c in reader.connections if c.topic == "/scan"]
        want = [scan_from_ros1(raw, t, "x") for _, t, raw in reader.messages(connections)]
    assert len(scans) == len(want) == 60
    for a, b in zip(scans, want, strict=True):
        np.testing.assert_array_equal(a.ranges, b.ranges)
        assert (a.stamp, a.frame_id) == (b.stamp, b.frame_id)
        assert not a.ranges.flags.writeable


def test_the_standard_laserscan_is_told_by_its_md5(tmp_path: Path) -> None:
    bag = tmp_path / "b.bag"
    _write(bag, None, 1 << 20)
    with Reader(bag) as reader:
        scans = [c for c in reader.connections if c.topic == "/scan"]
        assert is_standard_laserscan(scans)
        assert not is_standard_laserscan([])
        assert not is_standard_laserscan([c for c in reader.connections if c.topic != "/scan"])
        assert not is_standard_laserscan([scans[0]._replace(digest="0" * 32)])


def test_a_connection_record_before_the_message_is_stepped_over(tmp_path: Path) -> None:
    bag = tmp_path / "b.bag"
    _write(bag, None, 1 << 20)
    with Reader(bag) as reader:
        scans = [c for c in reader.connections if c.topic == "/scan"]
        want = [bytes(raw) for _, raw in raw_messages(reader, scans)]
        first = min(e for c in scans for e in reader.indexes[c.id])  # the chunk's first message
        entries = next(reader.indexes[c.id] for c in scans if first in reader.indexes[c.id])
        assert first.offset > 0  # its connection record comes first in the chunk
        entries[entries.index(first)] = first._replace(offset=0)
        assert [bytes(raw) for _, raw in raw_messages(reader, scans)] == want


@pytest.mark.parametrize(
    ("shift", "error"), [(4, "not a message record"), (9, "record runs past the chunk")]
)
def test_an_index_that_points_elsewhere_is_refused(tmp_path: Path, shift: int, error: str) -> None:
    bag = tmp_path / "b.bag"
    _write(bag, None, 1 << 20)
    with Reader(bag) as reader:
        scans = [c for c in reader.connections if c.topic == "/scan"]
        entries = reader.indexes[scans[0].id]
        entries[0] = entries[0]._replace(offset=entries[0].offset + shift)
        with pytest.raises(ValueError, match=rf"chunk at byte \d+, offset \d+: {error}"):
            list(raw_messages(reader, scans))


def test_a_short_chunk_is_refused(tmp_path: Path) -> None:
    bag = tmp_path / "b.bag"
    _write(bag, None, 1 << 20)
    with Reader(bag) as reader:
        (position,) = reader.chunks
        chunk = reader.chunks[position]
        reader.chunks[position] = chunk._replace(datasize=reader.path.stat().st_size)
        with pytest.raises(ValueError, match=r"chunk at byte \d+: \d+ of \d+ bytes"):
            list(raw_messages(reader, reader.connections))


def test_a_laserscan_of_another_definition_is_read_by_rosbags(tmp_path: Path) -> None:
    """Ranges as float64 (another MD5 sum): not the byte reader's layout, so rosbags reads it."""
    store = get_typestore(Stores.ROS1_NOETIC)
    del store.fielddefs[LASERSCAN]
    text = "\n".join(
        ["std_msgs/Header header"]
        + [f"float32 {name}" for name in ("angle_min", "angle_max", "angle_increment")]
        + [f"float32 {name}" for name in ("time_increment", "scan_time", "range_min", "range_max")]
        + ["float64[] ranges", "float32[] intensities"]
    )
    store.register(get_types_from_msg(text, LASERSCAN))
    scan = _scan(1)
    header = STORE.types["std_msgs/msg/Header"](
        seq=0, stamp=STORE.types["builtin_interfaces/msg/Time"](sec=5, nanosec=0), frame_id="f"
    )
    message = store.types[LASERSCAN](
        header=header,
        angle_min=scan.angle_min,
        angle_max=scan.angle_max,
        angle_increment=scan.angle_increment,
        time_increment=0.0,
        scan_time=0.0,
        range_min=scan.range_min,
        range_max=scan.range_max,
        ranges=scan.ranges.astype(np.float64),
        intensities=np.zeros(0, np.float32),
    )
    bag = tmp_path / "other.bag"
    with Writer(bag) as writer:
        connection = writer.add_connection("/scan", LASERSCAN, typestore=store)
        writer.write(connection, 1, bytes(store.serialize_ros1(message, LASERSCAN)))
    with Reader(bag) as reader:
        assert not is_standard_laserscan(reader.connections)
    (read,) = read_scans(bag)
    np.testing.assert_array_equal(read.ranges, scan.ranges)
    assert (read.stamp, read.frame_id) == (5.0, "f")
