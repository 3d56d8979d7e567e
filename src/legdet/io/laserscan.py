"""``sensor_msgs/LaserScan`` messages read straight from their bytes (ROS 1 and ROS 2 CDR).

rosbags' generic deserializer builds a message object field by field, which costs more per scan
than detecting legs in it. A LaserScan has a fixed layout, so its bytes are read here with
``struct`` and ``numpy.frombuffer``. It is used only where the bag's own definition of the type is
the standard one: the ROS 1 MD5 sum or the ROS 2 type hash of the definition that the bag's type
store holds must be :data:`ROS1_MD5` or :data:`ROS2_RIHS01` (every ROS 1 and ROS 2 distribution
since Dashing has the same LaserScan); any other definition goes through rosbags.
``tests/io/test_laserscan.py`` holds both readers equal on generated bags.
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from typing import Any

import numpy as np

from legdet.sensors.laser import Scan

__all__ = [
    "LASERSCAN",
    "ROS1_MD5",
    "ROS2_RIHS01",
    "laserscan_reader",
    "scan_from_cdr",
    "scan_from_ros1",
]

LASERSCAN = "sensor_msgs/msg/LaserScan"
"""Type name of a laser scan message (rosbags uses the ROS 2 form for ROS 1 bags too)."""

ROS1_MD5 = "90c7ef2dc6895d81024acba2ac42f369"
"""MD5 sum of the standard ROS 1 ``sensor_msgs/LaserScan`` definition."""
ROS2_RIHS01 = "RIHS01_64c191398013af96509d518dac71d5164f9382553fce5c1f8cca5be7924bd828"
"""Type hash of the standard ROS 2 ``sensor_msgs/msg/LaserScan`` definition."""

_FIELDS = (
    7  # angle_min, angle_max, angle_increment, time_increment, scan_time, range_min, range_max
)
# Precompiled layouts (a format string formatted per message costs more than the unpacking).
_ROS1_HEAD = struct.Struct("<4I")  # seq, stamp sec, stamp nanosec, frame_id length
_CDR_HEAD = {"<": struct.Struct("<iII"), ">": struct.Struct(">iII")}  # sec, nanosec, frame length
_BODY = {e: struct.Struct(f"{e}{_FIELDS}fI") for e in "<>"}  # the fields, then the ranges' count
_COUNT = {e: struct.Struct(f"{e}I") for e in "<>"}
_FLOAT32 = {e: np.dtype(f"{e}f4") for e in "<>"}

ScanParser = Callable[[bytes | memoryview, int, str], Scan]
"""Reads a message's bytes, the bag's receive time (ns) and where it came from into a scan."""


def _scan(
    sec: int,
    nanosec: int,
    frame: bytes,
    fields: tuple[float, ...],
    ranges: np.ndarray[Any, Any],
    intensities: np.ndarray[Any, Any] | None,
    t_ns: int,
    where: str,
) -> Scan:
    angle_min, angle_max, angle_increment, time_increment, _, range_min, range_max, _ = fields
    return Scan.from_ros(
        ranges,
        angle_min=angle_min,
        angle_max=angle_max,
        angle_increment=angle_increment,
        range_min=range_min,
        range_max=range_max,
        stamp=sec + nanosec * 1e-9 if (sec or nanosec) else t_ns * 1e-9,
        time_increment=time_increment,
        frame_id=frame.decode("utf-8"),
        intensities=intensities,
        where=where,
    )


def _short(where: str, need: int, have: int) -> ValueError:
    return ValueError(f"{where}: LaserScan message of {have} bytes; its fields need {need}")


def _arrays(
    raw: bytes | memoryview, at: int, n_ranges: int, end: str, where: str, *, exact: bool
) -> tuple[np.ndarray[Any, Any], np.ndarray[Any, Any] | None]:
    """Read the ranges (``n_ranges`` at ``at``), then the intensities' count and values."""
    size = len(raw)
    if size < at + 4 * n_ranges + 4:
        raise _short(where, at + 4 * n_ranges + 4, size)
    ranges = np.frombuffer(raw, _FLOAT32[end], n_ranges, at)
    at += 4 * n_ranges
    (n_intensities,) = _COUNT[end].unpack_from(raw, at)
    at += 4
    need = at + 4 * n_intensities
    if (size != need) if exact else (size < need):
        raise _short(where, need, size)
    if n_intensities == 0:
        return ranges, None
    return ranges, np.frombuffer(raw, _FLOAT32[end], n_intensities, at)


def scan_from_ros1(raw: bytes | memoryview, t_ns: int, where: str) -> Scan:
    """Read a ROS 1 ``sensor_msgs/LaserScan`` message from its serialized bytes.

    Args:
        raw: The message as stored in the bag (little-endian, no padding).
        t_ns: The bag's receive time (ns), the stamp when the header's is zero.
        where: Bag and topic, for error messages.

    Returns:
        The scan.

    Raises:
        ValueError: If the bytes are shorter or longer than the fields they state.
        ScanError: If the fields contradict each other (:meth:`Scan.from_ros`).
    """
    size = len(raw)
    if size < 16:
        raise _short(where, 16, size)
    _, sec, nanosec, n_frame = _ROS1_HEAD.unpack_from(raw, 0)
    at = 16 + n_frame
    if size < at + 4 * _FIELDS + 4:
        raise _short(where, at + 4 * _FIELDS + 4, size)
    fields = _BODY["<"].unpack_from(raw, at)
    ranges, intensities = _arrays(raw, at + 4 * _FIELDS + 4, fields[-1], "<", where, exact=True)
    frame = bytes(raw[16 : 16 + n_frame])
    return _scan(sec, nanosec, frame, fields, ranges, intensities, t_ns, where)


def scan_from_cdr(raw: bytes | memoryview, t_ns: int, where: str) -> Scan:
    """Read a ROS 2 ``sensor_msgs/msg/LaserScan`` message from its CDR bytes.

    Args:
        raw: The message as stored in the bag: the 4-byte encapsulation header (plain CDR, little
            or big endian), then the fields, each aligned to its size from after the header.
        t_ns: The bag's receive time (ns), the stamp when the header's is zero.
        where: Bag and topic, for error messages.

    Returns:
        The scan.

    Raises:
        ValueError: If the encapsulation is not plain CDR, or the bytes are shorter than the
            fields they state.
        ScanError: If the fields contradict each other (:meth:`Scan.from_ros`).
    """
    size = len(raw)
    if size < 16:
        raise _short(where, 16, size)
    if raw[0] != 0 or raw[1] not in (0, 1):
        msg = f"{where}: CDR encapsulation {bytes(raw[:2]).hex()}; expected 0000 or 0001"
        raise ValueError(msg)
    end = "<" if raw[1] == 1 else ">"
    sec, nanosec, n_frame = _CDR_HEAD[end].unpack_from(raw, 4)
    at = 16 + n_frame  # the string's length counts its NUL
    at += -(at - 4) % 4
    if n_frame == 0 or size < at + 4 * _FIELDS + 4:
        raise _short(where, at + 4 * _FIELDS + 4, size)
    frame = bytes(raw[16 : 16 + n_frame - 1])
    fields = _BODY[end].unpack_from(raw, at)
    ranges, intensities = _arrays(raw, at + 4 * _FIELDS + 4, fields[-1], end, where, exact=False)
    return _scan(sec, nanosec, frame, fields, ranges, intensities, t_ns, where)


def laserscan_reader(typestore: Any, is_ros2: bool) -> ScanParser | None:  # noqa: ANN401 - rosbags' Typestore
    """Return the byte reader for a bag's LaserScan messages, if the bag defines the standard type.

    Args:
        typestore: The open bag's type store (``AnyReader.typestore``), holding its definitions.
        is_ros2: The bag is a ROS 2 bag (CDR), else ROS 1.

    Returns:
        :func:`scan_from_cdr` or :func:`scan_from_ros1`, or None where the bag's LaserScan is
        defined otherwise (then rosbags deserializes it).
    """
    try:
        if is_ros2:
            return scan_from_cdr if typestore.hash_rihs01(LASERSCAN) == ROS2_RIHS01 else None
        return scan_from_ros1 if typestore.generate_msgdef(LASERSCAN)[1] == ROS1_MD5 else None
    except Exception:
        return None
