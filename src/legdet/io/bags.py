"""Read and write laser scans in ROS bags (ROS 1 ``.bag`` and ROS 2 ``.db3``/``.mcap``).

Reading goes through ``rosbags.highlevel.AnyReader``. Message definitions stored in the bag are
used; only a bag without any falls back to the ROS 2 Humble type store. Messages of types that
legdet does not know (custom types on other topics) are never deserialized, so they do not get in
the way of reading scans. A ROS 1 bag's topics and counts come from rosbags' ROS 1 reader alone
(no type store is built), and its standard LaserScans straight from its chunks
(:mod:`legdet.io.rosbag1`).

A bag is named by its path: a ROS 1 ``.bag`` file, a ROS 2 bag directory (with ``metadata.yaml``),
or the ``.db3``/``.mcap`` file inside such a directory (its directory is read). A bare ``.db3`` or
``.mcap`` file without ``metadata.yaml`` beside it is read on its own.

Every failure to read a bag (missing, not a bag, truncated, corrupt) raises
:class:`~legdet.errors.DataFileError` naming the file; inconsistent scan fields raise
:class:`~legdet.errors.ScanError` from :meth:`Scan.from_ros`.
"""

from __future__ import annotations

import re
import tempfile
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from rosbags.rosbag1 import Reader as Reader1
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag1 import WriterError as Writer1Error
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from legdet.config import PointCloudConfig
from legdet.errors import DataFileError, LegdetError, one_line
from legdet.io.atomic import atomic_write
from legdet.io.laserscan import LASERSCAN, laserscan_reader, scan_from_ros1
from legdet.io.pointcloud import (
    POINTCLOUD2,
    points_from_pointcloud2,
    scan_from_points,
    scan_points_xyz,
)
from legdet.io.rosbag1 import is_standard_laserscan, raw_messages
from legdet.sensors.laser import Scan

if TYPE_CHECKING:  # imported where used: the ROS 2 storages are not needed for ROS 1 bags
    from rosbags.highlevel import AnyReader

__all__ = [
    "LASERSCAN",
    "BagFormat",
    "BagTopic",
    "MessageBuilder",
    "count_scans",
    "laserscan_message",
    "laserscan_topics",
    "message_header",
    "pointcloud2_message",
    "read_messages",
    "read_scans",
    "scan_stamp_ns",
    "scan_topics",
    "topic_types",
    "write_bag",
    "write_scans",
]

BagFormat = Literal["ros1", "db3", "mcap"]

_ROS2_SUFFIXES = (".db3", ".mcap")
_POINTFIELD_FLOAT32 = 7  # sensor_msgs/PointField.FLOAT32

# What rosbags and the libraries under it raise on a file that is not a bag, or a truncated or
# corrupt one, is open-ended: its own errors, struct/EOF/OS errors, LZ4 and zstd errors, and on
# flipped bits AssertionError (ROS 1), OverflowError (MCAP chunks), apsw.CorruptError (SQLite).
# So every exception while reading a user's bag is a read error, named by the file; only legdet's
# own errors pass unchanged (_PASS). A MemoryError is one too: a flipped length field asks for
# terabytes.
_READ_ERRORS: tuple[type[BaseException], ...] = (Exception,)
_PASS: tuple[type[BaseException], ...] = (LegdetError,)


def _bag_location(path: Path) -> Path:
    """Return the path to hand to ``AnyReader`` for the bag named by ``path``.

    Raises:
        DataFileError: If the path does not exist or is not a bag.
    """
    if not path.exists():
        msg = f"{path}: no such file or directory"
        raise DataFileError(msg)
    if path.is_dir():
        if not (path / "metadata.yaml").is_file():
            msg = f"{path}: directory has no metadata.yaml; expected a ROS 2 bag directory"
            raise DataFileError(msg)
        return path
    if path.suffix == ".bag":
        return path
    if path.suffix in _ROS2_SUFFIXES:
        return path.parent if (path.parent / "metadata.yaml").is_file() else path
    msg = (
        f"{path}: not a bag (suffix {path.suffix!r}); expected a ROS 1 .bag file, a ROS 2 bag "
        "directory, or its .db3/.mcap file"
    )
    raise DataFileError(msg)


def _unreadable(path: Path, err: BaseException) -> DataFileError:
    """Build the error for a bag that rosbags could not read (one line, whatever it said)."""
    detail = one_line(str(err)) or type(err).__name__
    if isinstance(err, MemoryError):
        detail = "out of memory (a length field in it is absurd, or it is too large)"
    return DataFileError(f"{path}: cannot read bag (not a bag, truncated or corrupt): {detail}")


def _is_utf8(path: Path) -> bool:
    try:
        str(path).encode("utf-8")
    except UnicodeEncodeError:
        return False
    return True


@contextmanager
def _utf8_path(path: Path) -> Iterator[Path]:
    """Yield a UTF-8 name of ``path`` for libraries that take no other (SQLite, the YAML reader).

    A path whose name is not UTF-8 (a file name of bytes in another encoding) is reached
    through a link in a temporary folder: to its folder where its own name is UTF-8 (so a
    file not yet written can be made there), else to itself.
    """
    if _is_utf8(path):
        yield path
        return
    with tempfile.TemporaryDirectory(prefix="legdet-link-") as work:
        absolute = path.absolute()
        if _is_utf8(Path(path.name)):
            link = Path(work) / "folder"
            link.symlink_to(absolute.parent)
            yield link / path.name
        else:
            link = Path(work) / ("bag" + "".join(s for s in path.suffixes if _is_utf8(Path(s))))
            link.symlink_to(absolute)
            yield link


@contextmanager
def _reader(path: Path) -> Iterator[AnyReader]:
    """Open the bag at ``path`` (any name, UTF-8 or not) for the ``with`` block.

    A ROS 1 bag always carries its message definitions, so only a ROS 2 bag gets the Humble type
    store to fall back on (building it costs about half a second).
    """
    from rosbags.highlevel import AnyReader  # noqa: PLC0415 - see TYPE_CHECKING above

    location = _bag_location(path)
    with _utf8_path(location) as usable:
        if location.suffix == ".bag":
            with AnyReader([usable]) as reader:
                yield reader
        else:
            store = get_typestore(Stores.ROS2_HUMBLE)
            with AnyReader([usable], default_typestore=store) as reader:
                yield reader


@contextmanager
def _index(path: Path) -> Iterator[AnyReader | Reader1]:
    """Open the bag at ``path`` to list its topics and connections, not to deserialize.

    A ROS 1 bag is opened with rosbags' ROS 1 reader alone: its connection records hold each
    topic's type and its index the counts, so the type store that ``AnyReader`` would build
    from every stored definition (most of the cost of opening) is not needed.
    """
    location = _bag_location(path)
    if location.suffix != ".bag":
        with _reader(path) as reader:
            yield reader
        return
    with _utf8_path(location) as usable, Reader1(usable) as bag:
        yield bag


def _topic_types(reader: AnyReader | Reader1) -> dict[str, str]:
    """Map each topic of an open bag to its message type name."""
    return {topic: str(info.msgtype) for topic, info in reader.topics.items()}


def _laserscan_names(types: dict[str, str]) -> list[str]:
    return sorted(topic for topic, msgtype in types.items() if msgtype == LASERSCAN)


def _cloud_names(types: dict[str, str]) -> list[str]:
    return sorted(topic for topic, msgtype in types.items() if msgtype == POINTCLOUD2)


def _describe(types: dict[str, str]) -> str:
    """List topics with their types for an error message."""
    if not types:
        return "the bag has no topics"
    return "topics: " + ", ".join(f"{topic} ({types[topic]})" for topic in sorted(types))


def _choose_scan_topic(path: Path, types: dict[str, str], topic: str | None) -> str:
    """Return the scan topic to read (LaserScan or PointCloud2), by name or as the only one.

    Without a name, the only LaserScan topic is taken, or where there is none the only
    PointCloud2 topic.

    Raises:
        DataFileError: If the topic is missing, of another type, or cannot be chosen.
    """
    scans, clouds = _laserscan_names(types), _cloud_names(types)
    listed = ", ".join(scans) if scans else "none"
    if clouds:
        listed += f"; PointCloud2 topics: {', '.join(clouds)}"
    if topic is not None:
        if topic not in types:
            msg = f"{path}: no topic {topic!r}; LaserScan topics: {listed}"
            raise DataFileError(msg)
        if types[topic] not in (LASERSCAN, POINTCLOUD2):
            msg = (
                f"{path}: topic {topic!r} has type {types[topic]}, expected {LASERSCAN} or "
                f"{POINTCLOUD2}; LaserScan topics: {listed}"
            )
            raise DataFileError(msg)
        return topic
    candidates = scans or clouds
    if not candidates:
        msg = f"{path}: no {LASERSCAN} or {POINTCLOUD2} topic; {_describe(types)}"
        raise DataFileError(msg)
    if len(candidates) > 1:
        kind = "LaserScan" if scans else "PointCloud2"
        msg = (
            f"{path}: {len(candidates)} {kind} topics: {', '.join(candidates)}; choose one by name"
        )
        raise DataFileError(msg)
    return candidates[0]


def scan_topics(path: Path) -> list[str]:
    """List the topics a bag's scans can be read from: LaserScan topics, else PointCloud2 ones.

    Args:
        path: A ROS 1 ``.bag`` file, a ROS 2 bag directory, or its ``.db3``/``.mcap`` file.

    Returns:
        The LaserScan topic names, sorted; where there are none, the PointCloud2 topic names.

    Raises:
        DataFileError: If the bag does not exist or cannot be read.
    """
    types = topic_types(path)
    return _laserscan_names(types) or _cloud_names(types)


def laserscan_topics(path: Path) -> list[str]:
    """List the topics of a bag that carry ``sensor_msgs/LaserScan`` messages.

    Args:
        path: A ROS 1 ``.bag`` file, a ROS 2 bag directory, or its ``.db3``/``.mcap`` file.

    Returns:
        The LaserScan topic names, sorted; empty when the bag has none.

    Raises:
        DataFileError: If the bag does not exist or cannot be read.
    """
    path = Path(path)
    try:
        with _index(path) as reader:
            return _laserscan_names(_topic_types(reader))
    except _PASS:
        raise
    except _READ_ERRORS as err:
        raise _unreadable(path, err) from err


def topic_types(path: Path) -> dict[str, str]:
    """Map every topic of a bag to its message type name (ROS 2 form: ``sensor_msgs/msg/Image``).

    Args:
        path: A ROS 1 ``.bag`` file, a ROS 2 bag directory, or its ``.db3``/``.mcap`` file.

    Returns:
        Topic name to message type name.

    Raises:
        DataFileError: If the bag does not exist or cannot be read.
    """
    path = Path(path)
    try:
        with _index(path) as reader:
            return _topic_types(reader)
    except _PASS:
        raise
    except _READ_ERRORS as err:
        raise _unreadable(path, err) from err


def read_messages(path: Path, topic: str) -> Iterator[tuple[int, Any]]:
    """Yield the messages of one topic of a bag, deserialized, in bag order.

    The bag is opened on the first ``next()`` and closed when the iterator is exhausted or
    closed, so errors are raised while iterating.

    Args:
        path: A ROS 1 ``.bag`` file, a ROS 2 bag directory, or its ``.db3``/``.mcap`` file.
        topic: Topic name, of any message type known to the bag.

    Yields:
        The receive time in nanoseconds and the message (a rosbags message dataclass).

    Raises:
        DataFileError: If the bag does not exist, cannot be read, or has no such topic.
    """
    path = Path(path)
    try:
        with _reader(path) as reader:
            types = _topic_types(reader)
            if topic not in types:
                msg = f"{path}: no topic {topic!r}; {_describe(types)}"
                raise DataFileError(msg)
            connections = [c for c in reader.connections if c.topic == topic]
            for connection, t_ns, raw in reader.messages(connections=connections):
                yield int(t_ns), reader.deserialize(raw, connection.msgtype)
    except _PASS:
        raise
    except _READ_ERRORS as err:
        raise _unreadable(path, err) from err


def _message_stamp(message: Any, t_ns: int) -> float:  # noqa: ANN401 - a rosbags dataclass
    header = message.header
    sec, nanosec = int(header.stamp.sec), int(header.stamp.nanosec)
    return sec + nanosec * 1e-9 if (sec or nanosec) else t_ns * 1e-9


def _scan_from_message(
    message: Any,  # noqa: ANN401 - a rosbags dataclass
    msgtype: str,
    t_ns: int,
    where: str,
    cloud: PointCloudConfig,
) -> Scan:
    """Convert a deserialized LaserScan or PointCloud2 message to a :class:`Scan`."""
    stamp = _message_stamp(message, t_ns)
    if msgtype == POINTCLOUD2:
        xyz, intensities = points_from_pointcloud2(message, where)
        return scan_from_points(
            xyz,
            cloud,
            stamp=stamp,
            frame_id=str(message.header.frame_id),
            where=where,
            intensities=intensities,
        )
    return Scan.from_message(message, stamp=stamp, where=where)


def read_scans(
    path: Path, topic: str | None = None, cloud: PointCloudConfig | None = None
) -> Iterator[Scan]:
    """Yield the scans of one LaserScan or PointCloud2 topic of a bag, in bag order.

    The stamp of a scan is its header stamp, or the bag receive time when the header stamp is
    zero. A PointCloud2 message of a planar scanner becomes its beam grid
    (:func:`~legdet.io.pointcloud.scan_from_points`). Messages of the standard LaserScan
    definition are read straight from their bytes (:mod:`legdet.io.laserscan`), others by
    rosbags. The bag is opened on the first ``next()``, so errors are raised while iterating.

    Args:
        path: A ROS 1 ``.bag`` file, a ROS 2 bag directory, or its ``.db3``/``.mcap`` file.
        topic: The topic to read; None picks the only LaserScan topic of the bag, or where there
            is none the only PointCloud2 topic.
        cloud: How point clouds become beam grids (default: ``PointCloudConfig()``).

    Yields:
        One scan per message.

    Raises:
        DataFileError: If the bag does not exist or cannot be read, the topic is missing or of
            another type, ``topic`` is None and the bag has no or several candidate topics (the
            message lists them), or a point cloud does not fit a planar beam grid.
        ScanError: If a message's fields are inconsistent.
    """
    path = Path(path)
    cloud = cloud or PointCloudConfig()
    try:
        with _index(path) as listed:
            chosen = _choose_scan_topic(path, _topic_types(listed), topic)
            connections = [c for c in listed.connections if c.topic == chosen]
            if isinstance(listed, Reader1) and is_standard_laserscan(connections):
                where = f"{path}:{chosen}"
                for stamp_ns, view in raw_messages(listed, connections):
                    yield scan_from_ros1(view, stamp_ns, where)
                return
        with _reader(path) as reader:
            chosen = _choose_scan_topic(path, _topic_types(reader), topic)
            connections = [c for c in reader.connections if c.topic == chosen]
            parse = laserscan_reader(reader.typestore, reader.is2)
            where = f"{path}:{chosen}"
            for index, (connection, t_ns, raw) in enumerate(
                reader.messages(connections=connections)
            ):
                if parse is not None and connection.msgtype != POINTCLOUD2:
                    yield parse(raw, int(t_ns), where)
                    continue
                message = reader.deserialize(raw, connection.msgtype)
                at = f"{where} message {index}" if connection.msgtype == POINTCLOUD2 else where
                yield _scan_from_message(message, str(connection.msgtype), int(t_ns), at, cloud)
    except _PASS:
        raise
    except _READ_ERRORS as err:
        raise _unreadable(path, err) from err


def count_scans(path: Path, topic: str | None = None) -> int:
    """Return how many scans :func:`read_scans` yields, from the bag's index (nothing is read).

    Args:
        path: A ROS 1 ``.bag`` file, a ROS 2 bag directory, or its ``.db3``/``.mcap`` file.
        topic: The LaserScan topic; None picks the only LaserScan topic of the bag.

    Returns:
        The number of messages on the topic.

    Raises:
        DataFileError: As :func:`read_scans`.
    """
    path = Path(path)
    try:
        with _index(path) as reader:
            chosen = _choose_scan_topic(path, _topic_types(reader), topic)
            return sum(c.msgcount for c in reader.connections if c.topic == chosen)
    except _PASS:
        raise
    except _READ_ERRORS as err:
        raise _unreadable(path, err) from err


def scan_stamp_ns(scan: Scan, path: Path, index: int) -> int:
    """Return a scan's stamp in integer nanoseconds, which a bag needs to be non-negative.

    Args:
        scan: The scan.
        path: The bag being written, for the error message.
        index: The scan's index in the stream, for the error message.

    Returns:
        The stamp (ns).

    Raises:
        DataFileError: If the stamp is negative.
    """
    stamp_ns = round(scan.stamp * 1e9)
    if stamp_ns < 0:
        msg = f"{path}: scan {index} has stamp {scan.stamp} s; a bag needs stamps >= 0"
        raise DataFileError(msg)
    return int(stamp_ns)


def message_header(
    types: Mapping[str, Any], seq: int | None, *, stamp_ns: int, frame_id: str
) -> object:
    """Build a ``std_msgs/Header`` of a type store.

    Args:
        types: The type store's message classes by name.
        seq: Header sequence number (ROS 1), or None (ROS 2 headers have none).
        stamp_ns: Stamp (ns).
        frame_id: Frame.

    Returns:
        The header message.
    """
    sec, nanosec = divmod(stamp_ns, 1_000_000_000)
    header_fields: dict[str, Any] = {
        "stamp": types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec),
        "frame_id": frame_id,
    }
    if seq is not None:
        header_fields["seq"] = seq
    return types["std_msgs/msg/Header"](**header_fields)


def laserscan_message(
    types: Mapping[str, Any], seq: int | None, *, scan: Scan, stamp_ns: int
) -> object:
    """Build a ``sensor_msgs/LaserScan`` message of a type store from a scan.

    Args:
        types: The type store's message classes by name.
        seq: Header sequence number (ROS 1), or None.
        scan: The scan.
        stamp_ns: Its stamp (ns), as :func:`scan_stamp_ns` gives it.

    Returns:
        The message (a :data:`MessageBuilder` once ``scan`` and ``stamp_ns`` are bound).
    """
    return types[LASERSCAN](
        header=message_header(types, seq, stamp_ns=stamp_ns, frame_id=scan.frame_id),
        angle_min=scan.angle_min,
        angle_max=scan.angle_max,
        angle_increment=scan.angle_increment,
        time_increment=scan.time_increment,
        scan_time=0.0,
        range_min=scan.range_min,
        range_max=scan.range_max,
        ranges=np.array(scan.ranges, dtype=np.float32),
        intensities=np.array(scan.intensities, dtype=np.float32),
    )


def pointcloud2_message(
    types: Mapping[str, Any],
    seq: int | None,
    *,
    scan: Scan,
    stamp_ns: int,
    height_m: float = 0.0,
) -> object:
    """Build a ``sensor_msgs/PointCloud2`` of a scan's returns (x, y, z float32, unorganized).

    As ``laser_geometry`` projects a LaserScan: beams without a return are left out.

    Args:
        types: The type store's message classes by name.
        seq: Header sequence number (ROS 1), or None.
        scan: The scan.
        stamp_ns: Its stamp (ns).
        height_m: The points' z (m).

    Returns:
        The message.
    """
    xyz = scan_points_xyz(scan, height_m).astype(np.float32)
    fields = [
        types["sensor_msgs/msg/PointField"](
            name=name, offset=4 * k, datatype=_POINTFIELD_FLOAT32, count=1
        )
        for k, name in enumerate(("x", "y", "z"))
    ]
    return types[POINTCLOUD2](
        header=message_header(types, seq, stamp_ns=stamp_ns, frame_id=scan.frame_id),
        height=1,
        width=xyz.shape[0],
        fields=fields,
        is_bigendian=False,
        point_step=12,
        row_step=12 * xyz.shape[0],
        data=np.frombuffer(xyz.astype("<f4").tobytes(), np.uint8).copy(),
        is_dense=True,
    )


MessageBuilder = Callable[[Mapping[str, Any], int | None], object]
"""Builds one message from a type store's types and a header sequence number (ROS 1) or None."""


@dataclass(frozen=True)
class BagTopic:
    """One topic to write.

    Attributes:
        name: Topic name.
        msgtype: Message type, e.g. ``geometry_msgs/msg/PoseArray``.
        messages: (bag time in ns, message builder) pairs.
        typedefs: Custom message types the topic needs beyond the standard ones, as (type name,
            ``.msg`` text) pairs in dependency order, e.g. ``("leg_tracker/msg/Person", ...)``;
            they are registered in the writer's type store, and the bag stores their definitions.
    """

    name: str
    msgtype: str
    messages: Iterable[tuple[int, MessageBuilder]]
    typedefs: tuple[tuple[str, str], ...] = ()


def _register_typedefs(store: Typestore, topics: Sequence[BagTopic]) -> None:
    for topic in topics:
        for name, text in topic.typedefs:
            store.register(get_types_from_msg(text, name))


def _write_ros1(tmp: Path, topics: Sequence[BagTopic]) -> None:
    store = get_typestore(Stores.ROS1_NOETIC)
    _register_typedefs(store, topics)
    with Writer1(tmp) as writer:
        for topic in topics:
            connection = writer.add_connection(topic.name, topic.msgtype, typestore=store)
            for seq, (t_ns, build) in enumerate(topic.messages):
                message = build(store.types, seq)
                writer.write(connection, t_ns, store.serialize_ros1(message, topic.msgtype))


def _write_ros2(tmp: Path, path: Path, topics: Sequence[BagTopic], fmt: BagFormat) -> None:
    from rosbags.rosbag2 import StoragePlugin  # noqa: PLC0415 - see TYPE_CHECKING above
    from rosbags.rosbag2 import Writer as Writer2  # noqa: PLC0415
    from rosbags.rosbag2 import WriterError as Writer2Error  # noqa: PLC0415

    store = get_typestore(Stores.ROS2_HUMBLE)
    _register_typedefs(store, topics)
    plugin = StoragePlugin.MCAP if fmt == "mcap" else StoragePlugin.SQLITE3
    try:
        with (
            _utf8_path(tmp) as usable,
            Writer2(usable, version=9, storage_plugin=plugin) as writer,
        ):
            for topic in topics:
                connection = writer.add_connection(topic.name, topic.msgtype, typestore=store)
                for t_ns, build in topic.messages:
                    message = build(store.types, None)
                    writer.write(connection, t_ns, store.serialize_cdr(message, topic.msgtype))
    except Writer2Error as err:
        msg = f"{path}: cannot write bag: {err}"
        raise DataFileError(msg) from err
    _rename_storage_file(tmp, path.name, f".{fmt}")


def _write_mcap_file(tmp: Path, path: Path, topics: Sequence[BagTopic]) -> None:
    """Write topics to one MCAP file at ``tmp`` (no bag folder, no ``metadata.yaml``).

    The rosbag2 writer makes a bag folder; its one storage file is self-contained (schemas,
    channels, messages), so it is moved out as the output and the folder is dropped.
    """
    with tempfile.TemporaryDirectory(prefix=f"{tmp.name}.bag-", dir=tmp.parent) as work:
        bag = Path(work) / "bag"
        _write_ros2(bag, path, topics, "mcap")
        (storage,) = bag.glob("*.mcap")
        storage.rename(tmp)


def _rename_storage_file(bag_dir: Path, name: str, suffix: str) -> None:
    """Give the storage file of a ROS 2 bag written under a temporary name the final name.

    The writer names the file after the (temporary) directory and records that name in
    ``metadata.yaml``; both are changed to ``{name}{suffix}``. Where the metadata does not hold
    the old name verbatim (the YAML writer quoted odd characters), the file keeps its name, which
    readers follow through the metadata all the same.
    """
    old = f"{bag_dir.name}{suffix}"
    new = re.sub(r"[^A-Za-z0-9_.-]", "_", name.removesuffix(suffix)) + suffix
    meta = bag_dir / "metadata.yaml"
    text = meta.read_text(encoding="utf-8")
    if text.count(old) != 2 or (bag_dir / new).exists():
        return
    (bag_dir / old).rename(bag_dir / new)
    meta.write_text(text.replace(old, new), encoding="utf-8")


def write_scans(
    path: Path,
    scans: Iterable[Scan],
    topic: str = "/scan",
    fmt: BagFormat | None = None,
    *,
    overwrite: bool = False,
) -> None:
    """Write scans as LaserScan messages to a new bag, atomically.

    Each message is stamped (header and bag time) with the scan's stamp; ``scan_time`` is 0
    (unknown). ROS 1 bags use the ROS 1 Noetic type store (with ``header.seq`` counting from 0),
    ROS 2 bags the Humble store in bag format version 9.

    Args:
        path: The bag to create: a ``.bag`` file for ``"ros1"``, a directory for ROS 2.
        scans: The scans, in bag order.
        topic: Topic name.
        fmt: ``"ros1"``, ``"db3"`` (sqlite3) or ``"mcap"``; None picks ``"ros1"`` for a
            ``.bag`` path and ``"db3"`` otherwise.
        overwrite: Replace an existing ROS 2 bag directory (an existing ``.bag`` file is always
            replaced).

    Raises:
        DataFileError: If the suffix does not fit the format (readers tell ROS 1 from ROS 2 by
            the ``.bag`` suffix), a stamp is negative, or the bag cannot be written.
    """
    path = Path(path)

    def messages() -> Iterator[tuple[int, MessageBuilder]]:
        for index, scan in enumerate(scans):
            stamp_ns = scan_stamp_ns(scan, path, index)
            yield stamp_ns, partial(laserscan_message, scan=scan, stamp_ns=stamp_ns)

    write_bag(path, [BagTopic(topic, LASERSCAN, messages())], fmt, overwrite=overwrite)


def write_bag(
    path: Path,
    topics: Sequence[BagTopic],
    fmt: BagFormat | None = None,
    *,
    overwrite: bool = False,
) -> None:
    """Write topics of any message types to a new bag, atomically.

    A path ending in ``.mcap`` written as ``"mcap"`` becomes one MCAP file, which Foxglove opens
    and every reader here reads on its own; other ROS 2 names become bag folders.

    Args:
        path: The bag to create: a ``.bag`` file for ``"ros1"``, one ``.mcap`` file, or a
            directory for ROS 2.
        topics: The topics and their messages.
        fmt: ``"ros1"``, ``"db3"`` or ``"mcap"``; None picks by the suffix as in
            :func:`write_scans`.
        overwrite: Replace an existing ROS 2 bag directory (an existing file is always
            replaced).

    Raises:
        DataFileError: If the suffix does not fit the format, the bag cannot be written, or a
            ``.mcap`` file would replace a folder.
    """
    path = Path(path)
    if fmt is None:
        fmt = "ros1" if path.suffix == ".bag" else "db3"
    if (fmt == "ros1") != (path.suffix == ".bag"):
        msg = (
            f"{path}: format {fmt!r} does not fit the name; a ROS 1 bag needs the suffix .bag "
            "and a ROS 2 bag directory any other"
        )
        raise DataFileError(msg)
    one_file = fmt == "mcap" and path.suffix == ".mcap"
    if one_file and path.is_dir():
        msg = (
            f"{path}: is a folder; an .mcap output is one MCAP file, so the folder is not "
            "replaced (remove it, or name another output)"
        )
        raise DataFileError(msg)
    try:
        with atomic_write(path, overwrite=overwrite) as tmp:
            if one_file:
                _write_mcap_file(tmp, path, topics)
            elif fmt == "ros1":
                _write_ros1(tmp, topics)
            else:
                _write_ros2(tmp, path, topics, fmt)
    except (Writer1Error, OSError) as err:  # a ROS 2 writer's errors: _write_ros2
        if isinstance(err, DataFileError):
            raise
        msg = f"{path}: cannot write bag: {err}"
        raise DataFileError(msg) from err
