from __future__ import annotations

import math
import re
import struct
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pytest
import rosbags.highlevel
import rosbags.rosbag1
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from legdet.errors import DataFileError, ScanError
from legdet.io import open_scans
from legdet.io.bags import BagFormat, laserscan_topics, read_messages, read_scans, write_scans
from legdet.sensors.laser import Scan

Fmt = Literal["ros1", "db3", "mcap"]
FORMATS: tuple[Fmt, ...] = ("ros1", "db3", "mcap")
LASERSCAN = "sensor_msgs/msg/LaserScan"
BLOB = "legdet_test/msg/Blob"
BLOB_MSG = "string label\nfloat64[] values\n"

DATA = Path(__file__).resolve().parents[3] / "shared" / "data" / "leg_tracker"


# --- helpers: scans and hand-written bags ----------------------------------------------------


def make_scans(n_scans: int = 3, n_beams: int = 181) -> list[Scan]:
    rng = np.random.default_rng(7)
    scans = []
    for k in range(n_scans):
        ranges = rng.uniform(0.5, 7.5, n_beams).astype(np.float32)
        ranges[[3, 50]] = np.nan
        ranges[[10, 11]] = np.inf
        ranges[k] = -np.inf
        scans.append(
            Scan(
                ranges=ranges,
                angle_min=-math.pi / 2,
                angle_increment=math.pi / (n_beams - 1),
                range_min=0.05,
                range_max=8.0,
                stamp=1_700_000_000.25 + 0.1 * k,
                time_increment=1e-4,
                frame_id="base_laser",
                intensities=rng.uniform(0, 100, n_beams).astype(np.float32),
            )
        )
    return scans


def assert_same_scans(got: Sequence[Scan], want: Sequence[Scan], stamp_abs: float = 1e-6) -> None:
    assert len(got) == len(want)
    for a, b in zip(got, want, strict=True):
        np.testing.assert_array_equal(a.ranges, b.ranges)
        np.testing.assert_array_equal(a.intensities, b.intensities)
        assert a.angle_min == pytest.approx(b.angle_min, abs=1e-6)
        assert a.angle_increment == pytest.approx(b.angle_increment, rel=1e-6)
        assert a.range_min == pytest.approx(b.range_min, rel=1e-6)
        assert a.range_max == pytest.approx(b.range_max, rel=1e-6)
        assert a.time_increment == pytest.approx(b.time_increment, rel=1e-6)
        assert a.stamp == pytest.approx(b.stamp, abs=stamp_abs)
        assert a.frame_id == b.frame_id


def store_for(fmt: Fmt, *, custom: bool = False) -> Typestore:
    store = get_typestore(Stores.ROS1_NOETIC if fmt == "ros1" else Stores.ROS2_HUMBLE)
    if custom:
        store.register(get_types_from_msg(BLOB_MSG, BLOB))
    return store


def laser_message(
    store: Typestore,
    t_ns: int,
    *,
    n_beams: int = 91,
    angle_max: float = math.pi / 2,
    stamp_ns: int | None = None,
) -> Any:
    types = store.types
    stamp_ns = t_ns if stamp_ns is None else stamp_ns
    header: dict[str, Any] = {
        "stamp": types["builtin_interfaces/msg/Time"](
            sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9
        ),
        "frame_id": "laser",
    }
    header_type: Any = types["std_msgs/msg/Header"]
    if "seq" in header_type.__dataclass_fields__:  # ROS 1 headers only
        header["seq"] = 0
    return types[LASERSCAN](
        header=types["std_msgs/msg/Header"](**header),
        angle_min=-math.pi / 2,
        angle_max=angle_max,
        angle_increment=math.pi / (n_beams - 1),
        time_increment=0.0,
        scan_time=0.1,
        range_min=0.0,
        range_max=8.0,
        ranges=np.full(n_beams, 3.0, np.float32),
        intensities=np.zeros(0, np.float32),
    )


def write_bag(
    path: Path, fmt: Fmt, store: Typestore, messages: Sequence[tuple[str, str, int, Any]]
) -> Path:
    """Write (topic, msgtype, t_ns, message) tuples to a bag of the given format."""
    topics = {(topic, msgtype) for topic, msgtype, _, _ in messages}
    if fmt == "ros1":
        with Writer1(path) as w1:
            conns1 = {t: w1.add_connection(t, m, typestore=store) for t, m in sorted(topics)}
            for topic, msgtype, t_ns, msg in messages:
                w1.write(conns1[topic], t_ns, store.serialize_ros1(msg, msgtype))
        return path
    plugin = StoragePlugin.MCAP if fmt == "mcap" else StoragePlugin.SQLITE3
    with Writer2(path, version=9, storage_plugin=plugin) as w2:
        conns2 = {t: w2.add_connection(t, m, typestore=store) for t, m in sorted(topics)}
        for topic, msgtype, t_ns, msg in messages:
            w2.write(conns2[topic], t_ns, store.serialize_cdr(msg, msgtype))
    return path


def bag_name(fmt: Fmt, stem: str = "run1") -> str:
    return f"{stem}.bag" if fmt == "ros1" else stem


def two_scan_topics_bag(tmp_path: Path, fmt: Fmt) -> Path:
    store = store_for(fmt)
    msgs = [
        (topic, LASERSCAN, 10**9 + k, laser_message(store, 10**9 + k))
        for k in range(2)
        for topic in ("/scan", "/scan_rear")
    ]
    return write_bag(tmp_path / bag_name(fmt), fmt, store, msgs)


# --- round trips -----------------------------------------------------------------------------


@pytest.mark.parametrize("fmt", FORMATS)
def test_write_then_read_round_trip(tmp_path: Path, fmt: Fmt) -> None:
    scans = make_scans()
    path = tmp_path / bag_name(fmt)
    write_scans(path, scans, topic="/front", fmt=fmt)
    assert laserscan_topics(path) == ["/front"]
    got = list(read_scans(path))
    assert_same_scans(got, scans)
    assert next(read_scans(path, "/front")).n_beams == 181
    assert [p.name for p in tmp_path.iterdir()] == [path.name]


@pytest.mark.parametrize("fmt", ["db3", "mcap"])
def test_ros2_storage_file_named_after_bag(tmp_path: Path, fmt: Fmt) -> None:
    path = tmp_path / "run1"
    write_scans(path, make_scans(1), fmt=fmt)
    assert sorted(p.name for p in path.iterdir()) == ["metadata.yaml", f"run1.{fmt}"]
    assert "tmp-" not in (path / "metadata.yaml").read_text()
    # The storage file itself names its bag directory.
    assert len(list(read_scans(path / f"run1.{fmt}"))) == 1


def test_an_mcap_name_is_written_as_one_file(tmp_path: Path) -> None:
    path = tmp_path / "run1.mcap"
    write_scans(path, make_scans(2), fmt="mcap")
    assert path.is_file()
    assert [p.name for p in tmp_path.iterdir()] == ["run1.mcap"]
    assert_same_scans(list(read_scans(path)), make_scans(2))


@pytest.mark.parametrize("fmt", ["db3", "mcap"])
def test_bare_storage_file_without_metadata(tmp_path: Path, fmt: Fmt) -> None:
    write_scans(tmp_path / "run1", make_scans(2), fmt=fmt)
    bare = tmp_path / f"bare.{fmt}"
    (tmp_path / "run1" / f"run1.{fmt}").rename(bare)
    assert_same_scans(list(read_scans(bare)), make_scans(2))


def test_write_scans_picks_format_from_suffix(tmp_path: Path) -> None:
    write_scans(tmp_path / "a.bag", make_scans(1))
    write_scans(tmp_path / "b", make_scans(1))
    assert (tmp_path / "a.bag").is_file()
    assert (tmp_path / "b" / "b.db3").is_file()


def test_ros1_bag_has_header_seq(tmp_path: Path) -> None:
    path = tmp_path / "s.bag"
    write_scans(path, make_scans(3))
    seqs = [msg.header.seq for _, msg in read_messages(path, "/scan")]
    assert seqs == [0, 1, 2]


@pytest.mark.parametrize("fmt", FORMATS)
def test_zero_header_stamp_uses_bag_time(tmp_path: Path, fmt: Fmt) -> None:
    store = store_for(fmt)
    msgs = [("/scan", LASERSCAN, 5 * 10**9 + 250, laser_message(store, 0, stamp_ns=0))]
    path = write_bag(tmp_path / bag_name(fmt), fmt, store, msgs)
    (scan,) = read_scans(path)
    assert scan.stamp == pytest.approx(5.00000025, abs=1e-12)


@pytest.mark.parametrize("fmt", FORMATS)
def test_custom_type_on_other_topic_does_not_break_reading(tmp_path: Path, fmt: Fmt) -> None:
    store = store_for(fmt, custom=True)
    blob = store.types[BLOB](label="hi", values=np.array([1.0, 2.0]))
    msgs = [
        ("/scan", LASERSCAN, 10**9, laser_message(store, 10**9)),
        ("/blob", BLOB, 10**9 + 1, blob),
        ("/scan", LASERSCAN, 2 * 10**9, laser_message(store, 2 * 10**9)),
    ]
    path = write_bag(tmp_path / bag_name(fmt), fmt, store, msgs)
    assert laserscan_topics(path) == ["/scan"]
    scans = list(read_scans(path))
    assert [s.stamp for s in scans] == pytest.approx([1.0, 2.0])
    assert all(s.n_beams == 91 for s in scans)
    ((t_ns, got),) = read_messages(path, "/blob")
    assert t_ns == 10**9 + 1
    assert got.label == "hi"
    np.testing.assert_array_equal(got.values, [1.0, 2.0])


def test_no_scans_make_an_empty_topic(tmp_path: Path) -> None:
    path = tmp_path / "none.bag"
    write_scans(path, [])
    assert laserscan_topics(path) == ["/scan"]
    assert list(read_scans(path)) == []


def test_read_messages_in_bag_order(tmp_path: Path) -> None:
    path = tmp_path / "s.bag"
    write_scans(path, make_scans(3))
    times = [t for t, _ in read_messages(path, "/scan")]
    assert times == sorted(times)
    assert len(times) == 3


def test_open_scans_dispatches_bags(tmp_path: Path) -> None:
    write_scans(tmp_path / "a.bag", make_scans(2))
    write_scans(tmp_path / "b", make_scans(2), fmt="mcap")
    assert len(list(open_scans(tmp_path / "a.bag"))) == 2
    assert len(list(open_scans(tmp_path / "b", "/scan"))) == 2
    assert len(list(open_scans(tmp_path / "b" / "b.mcap"))) == 2


# --- errors ----------------------------------------------------------------------------------


def test_missing_bag(tmp_path: Path) -> None:
    with pytest.raises(DataFileError, match=r"nope\.bag: no such file or directory"):
        list(read_scans(tmp_path / "nope.bag"))
    with pytest.raises(DataFileError, match="no such file"):
        laserscan_topics(tmp_path / "nope")


def test_directory_without_metadata(tmp_path: Path) -> None:
    (tmp_path / "d").mkdir()
    with pytest.raises(DataFileError, match=r"directory has no metadata\.yaml"):
        list(read_scans(tmp_path / "d"))


def test_not_a_bag_suffix(tmp_path: Path) -> None:
    (tmp_path / "x.txt").write_text("x")
    with pytest.raises(DataFileError, match=r"x\.txt: not a bag \(suffix '\.txt'\)"):
        list(read_scans(tmp_path / "x.txt"))


@pytest.mark.parametrize("content", [b"", b"garbage " * 100, b"#ROSBAG V2.0\n" + b"\0" * 64])
def test_garbage_ros1_bag(tmp_path: Path, content: bytes) -> None:
    path = tmp_path / "junk.bag"
    path.write_bytes(content)
    with pytest.raises(DataFileError, match=r"junk\.bag: cannot read bag"):
        list(read_scans(path))
    with pytest.raises(DataFileError, match=r"junk\.bag: cannot read bag"):
        laserscan_topics(path)


def test_truncated_ros1_bag(tmp_path: Path) -> None:
    path = tmp_path / "whole.bag"
    write_scans(path, make_scans(5))
    cut = tmp_path / "cut.bag"
    data = path.read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(DataFileError, match=r"cut\.bag: cannot read bag .*truncated or corrupt"):
        list(read_scans(cut))


def test_corrupt_lz4_chunk_while_iterating(tmp_path: Path) -> None:
    store = store_for("ros1")
    path = tmp_path / "lz4.bag"
    writer = Writer1(path)
    writer.set_compression(Writer1.CompressionFormat.LZ4)
    with writer:
        conn = writer.add_connection("/scan", LASERSCAN, typestore=store)
        for k in range(50):
            t_ns = 10**9 + k * 10**8
            writer.write(conn, t_ns, store.serialize_ros1(laser_message(store, t_ns), LASERSCAN))
    data = bytearray(path.read_bytes())
    # A chunk record: header length, header (with compression=lz4), data length, LZ4 frame.
    field = data.index(b"compression=lz4")
    start = next(
        s
        for s in range(field - 64, field)
        if s + 4 <= field < s + 4 + struct.unpack_from("<I", data, s)[0] < s + 4 + 256
    )
    frame = start + 8 + struct.unpack_from("<I", data, start)[0]
    data[frame : frame + 64] = b"\xff" * 64  # breaks the LZ4 frame magic
    path.write_bytes(bytes(data))
    with pytest.raises(DataFileError, match=r"lz4\.bag: cannot read bag .*LZ4"):
        list(read_scans(path))


@pytest.mark.parametrize("fmt", ["db3", "mcap"])
def test_truncated_ros2_bag(tmp_path: Path, fmt: Fmt) -> None:
    path = tmp_path / "r2"
    write_scans(path, make_scans(5), fmt=fmt)
    storage = path / f"r2.{fmt}"
    data = storage.read_bytes()
    storage.write_bytes(data[: len(data) // 2])
    with pytest.raises(DataFileError, match=r"r2: cannot read bag"):
        list(read_scans(path))


def test_bad_metadata_yaml(tmp_path: Path) -> None:
    path = tmp_path / "r2"
    write_scans(path, make_scans(1))
    (path / "metadata.yaml").write_text("rosbag2_bagfile_information: [unclosed\n")
    with pytest.raises(DataFileError, match=r"r2: cannot read bag"):
        list(read_scans(path))


@pytest.mark.parametrize("fmt", FORMATS)
def test_no_laserscan_topic(tmp_path: Path, fmt: Fmt) -> None:
    store = store_for(fmt, custom=True)
    blob = store.types[BLOB](label="x", values=np.zeros(0))
    path = write_bag(tmp_path / bag_name(fmt), fmt, store, [("/blob", BLOB, 1, blob)])
    kinds = "sensor_msgs/msg/LaserScan or sensor_msgs/msg/PointCloud2"
    expected = f"{path}: no {kinds} topic; topics: /blob ({BLOB})"
    with pytest.raises(DataFileError, match=re.escape(expected)):
        list(read_scans(path))
    assert laserscan_topics(path) == []


def test_empty_bag_has_no_topics(tmp_path: Path) -> None:
    path = tmp_path / "empty.bag"
    with Writer1(path):
        pass
    with pytest.raises(
        DataFileError,
        match="no sensor_msgs/msg/LaserScan or sensor_msgs/msg/PointCloud2 topic; the bag has no",
    ):
        list(read_scans(path, None))


@pytest.mark.parametrize("fmt", FORMATS)
def test_topic_not_found(tmp_path: Path, fmt: Fmt) -> None:
    path = two_scan_topics_bag(tmp_path, fmt)
    expected = f"{path}: no topic '/scna'; LaserScan topics: /scan, /scan_rear"
    with pytest.raises(DataFileError, match=re.escape(expected)):
        list(read_scans(path, "/scna"))


def test_topic_not_found_message_names_file_as_given(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    two_scan_topics_bag(tmp_path, "ros1")
    monkeypatch.chdir(tmp_path)
    with pytest.raises(
        DataFileError, match=r"^run1\.bag: no topic '/scna'; LaserScan topics: /scan, /scan_rear$"
    ):
        list(read_scans(Path("run1.bag"), "/scna"))


@pytest.mark.parametrize("fmt", FORMATS)
def test_several_laserscan_topics_need_a_choice(tmp_path: Path, fmt: Fmt) -> None:
    path = two_scan_topics_bag(tmp_path, fmt)
    with pytest.raises(DataFileError, match="2 LaserScan topics: /scan, /scan_rear; choose one"):
        list(read_scans(path))
    assert len(list(read_scans(path, "/scan_rear"))) == 2
    assert laserscan_topics(path) == ["/scan", "/scan_rear"]


def test_topic_is_not_a_laserscan(tmp_path: Path) -> None:
    store = store_for("ros1", custom=True)
    blob = store.types[BLOB](label="x", values=np.zeros(0))
    msgs = [("/blob", BLOB, 1, blob), ("/scan", LASERSCAN, 2, laser_message(store, 2))]
    path = write_bag(tmp_path / "m.bag", "ros1", store, msgs)
    with pytest.raises(
        DataFileError,
        match=f"topic '/blob' has type {BLOB}, expected {LASERSCAN} or sensor_msgs/msg/PointCl"
        "oud2; LaserScan topics: /scan",
    ):
        list(read_scans(path, "/blob"))


def test_read_messages_unknown_topic(tmp_path: Path) -> None:
    path = tmp_path / "s.bag"
    write_scans(path, make_scans(1))
    with pytest.raises(DataFileError, match=re.escape("no topic '/x'; topics: /scan (sensor_msgs")):
        list(read_messages(path, "/x"))


def test_read_messages_missing_bag(tmp_path: Path) -> None:
    with pytest.raises(DataFileError, match="no such file"):
        list(read_messages(tmp_path / "gone.bag", "/scan"))


@pytest.mark.parametrize("fmt", FORMATS)
def test_inconsistent_scan_fields_raise_scan_error(tmp_path: Path, fmt: Fmt) -> None:
    store = store_for(fmt)
    bad = laser_message(store, 1, n_beams=91, angle_max=0.0)  # 91 beams over half the span
    path = write_bag(tmp_path / bag_name(fmt), fmt, store, [("/scan", LASERSCAN, 1, bad)])
    with pytest.raises(ScanError, match=re.escape(f"{path}:/scan: ranges has 91 beams")):
        list(read_scans(path))


def test_write_format_must_fit_suffix(tmp_path: Path) -> None:
    with pytest.raises(DataFileError, match="format 'ros1' does not fit the name"):
        write_scans(tmp_path / "a", make_scans(1), fmt="ros1")
    with pytest.raises(DataFileError, match="format 'mcap' does not fit the name"):
        write_scans(tmp_path / "a.bag", make_scans(1), fmt="mcap")


@pytest.mark.parametrize("fmt", FORMATS)
def test_negative_stamp_cannot_be_written(tmp_path: Path, fmt: Fmt) -> None:
    scan = Scan(ranges=np.ones(4, np.float32), angle_min=0.0, angle_increment=0.1, range_min=0.0,
                range_max=5.0, stamp=-1.0)  # fmt: skip
    path = tmp_path / bag_name(fmt)
    with pytest.raises(DataFileError, match=r"scan 0 has stamp -1\.0 s; a bag needs stamps >= 0"):
        write_scans(path, [scan], fmt=fmt)
    assert list(tmp_path.iterdir()) == []


def test_existing_ros2_bag_needs_overwrite(tmp_path: Path) -> None:
    path = tmp_path / "r2"
    write_scans(path, make_scans(1))
    with pytest.raises(DataFileError, match="exists already as a directory; pass overwrite=True"):
        write_scans(path, make_scans(3))
    assert len(list(read_scans(path))) == 1
    write_scans(path, make_scans(3), overwrite=True)
    assert len(list(read_scans(path))) == 3
    assert [p.name for p in tmp_path.iterdir()] == ["r2"]


# --- the real bags in shared/data ------------------------------------------------------------

needs_data = pytest.mark.skipif(
    not DATA.is_dir(), reason=f"leg_tracker bags not found at {DATA} (shared/ beside the repo)"
)


@needs_data
def test_real_positive_bags() -> None:
    bags = sorted(DATA.glob("positive_*_extracted.bag"))
    assert bags
    for path in bags:
        scans = list(read_scans(path, "/training_scan"))
        assert scans, path
        for scan in scans:
            assert scan.n_beams == 768
            assert abs(scan.n_beams * scan.angle_increment) == pytest.approx(4.712, abs=0.01)
        stamps = [s.stamp for s in scans]
        assert stamps == sorted(stamps)


@needs_data
def test_real_negative_bag_has_three_scan_topics() -> None:
    path = DATA / "negative_2.bag"
    topics = laserscan_topics(path)
    assert len(topics) == 3
    with pytest.raises(DataFileError, match=re.escape(f"3 LaserScan topics: {', '.join(topics)}")):
        next(read_scans(path))


@needs_data
def test_real_leg_cluster_positions() -> None:
    path = DATA / "positive_1_extracted.bag"
    messages = list(read_messages(path, "/leg_cluster_positions"))
    assert messages
    assert any(len(msg.poses) > 0 for _, msg in messages)
    _, first = next(m for m in messages if len(m[1].poses) > 0)
    pose = first.poses[0]
    assert math.isfinite(pose.position.x)
    assert math.isfinite(pose.position.y)


# --- flipped bits: any failure is a DataFileError naming the bag --------------------------------


@pytest.mark.parametrize("fmt", FORMATS)
def test_flipped_bits_are_read_errors_naming_the_bag(tmp_path: Path, fmt: Fmt) -> None:
    whole = tmp_path / bag_name(fmt, "whole")
    write_scans(whole, make_scans(5), fmt=fmt)
    storage = whole if fmt == "ros1" else whole / f"whole.{fmt}"
    data = storage.read_bytes()
    refused: list[str] = []
    for offset in range(0, len(data), max(1, len(data) // 100)):
        flipped = bytearray(data)
        flipped[offset] ^= 0xFF
        storage.write_bytes(bytes(flipped))
        try:
            list(read_scans(whole))
        except DataFileError as err:
            refused.append(str(err))
        except ScanError:
            pass  # the bytes still decode, to a scan whose fields do not fit
    assert refused
    assert all(m.startswith(f"{whole}: ") for m in refused), refused


@pytest.mark.parametrize("kind", [AssertionError, OverflowError, NotImplementedError, TypeError])
def test_any_exception_of_the_reader_is_a_read_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, kind: type[Exception]
) -> None:
    path, folder = tmp_path / "run.bag", tmp_path / "run2"
    write_scans(path, make_scans(2))
    write_scans(folder, make_scans(2), fmt="db3")

    def broken(*_args: object, **_kwargs: object) -> None:
        raise kind

    monkeypatch.setattr(rosbags.highlevel.AnyReader, "messages", broken)
    with pytest.raises(DataFileError, match=rf"run2: cannot read bag .*: {kind.__name__}$"):
        list(read_scans(folder))
    with pytest.raises(DataFileError, match=r"run\.bag: cannot read bag"):
        list(read_messages(path, "/scan"))
    # A ROS 1 bag's LaserScans are read by the ROS 1 reader alone (legdet.io.rosbag1).
    monkeypatch.setattr(rosbags.rosbag1.Reader, "open", broken)
    with pytest.raises(DataFileError, match=rf"run\.bag: cannot read bag .*: {kind.__name__}$"):
        list(read_scans(path))


@pytest.mark.parametrize(("fmt", "name"), [("ros1", "c.bag"), ("db3", "c"), ("mcap", "c")])
def test_scans_are_counted_from_the_index(tmp_path: Path, fmt: BagFormat, name: str) -> None:
    from legdet.io.bags import count_scans
    from legdet.io.files import write_scan_file
    from legdet.io.sources import scan_count

    scans = [
        Scan(np.full(11, 2.0, np.float32), -0.5, 0.1, 0.0, 5.0, stamp=1.0 + k) for k in range(7)
    ]
    bag = tmp_path / name
    write_scans(bag, scans, topic="/front", fmt=fmt)
    assert count_scans(bag) == scan_count(bag, "/front") == len(list(read_scans(bag))) == 7
    with pytest.raises(DataFileError, match="no topic '/rear'"):
        count_scans(bag, "/rear")
    write_scan_file(tmp_path / "s.csv", scans)
    assert scan_count(tmp_path / "s.csv") is None
