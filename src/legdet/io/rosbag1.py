"""The raw messages of a ROS 1 bag's topics, read straight from its chunks.

``rosbags.rosbag1.Reader.messages`` parses each message's record header into a dictionary of
fields and copies its bytes out of a stream; ``AnyReader`` adds a merge over bags and, when it
opens, parses every message definition stored in the bag into a type store. Reading a scan that
way costs more than detecting legs in it. A LaserScan topic of the standard definition needs
none of it (:mod:`legdet.io.laserscan` reads the bytes): the reader's own index says where each
message is (receive time, chunk, offset in the chunk), so each chunk is decompressed once and
each message is a view of the chunk's bytes. ``tests/io/test_rosbag1.py`` holds the messages
equal to ``Reader.messages``'s on bags of several chunks, compressions and connections.
"""

from __future__ import annotations

import heapq
import struct
from collections.abc import Iterator, Sequence

from rosbags.interfaces import Connection
from rosbags.rosbag1 import Reader

from legdet.io.laserscan import LASERSCAN, ROS1_MD5

__all__ = ["is_standard_laserscan", "raw_messages"]

_U32 = struct.Struct("<I")
# A record header field is its length (uint32), "name=" and the value: op is one byte.
_OP_MESSAGE = b"\x04\x00\x00\x00op=\x02"
_OP_CONNECTION = b"\x04\x00\x00\x00op=\x07"


def is_standard_laserscan(connections: Sequence[Connection]) -> bool:
    """Say whether every connection carries the standard ``sensor_msgs/LaserScan``.

    ROS 1 matches message types by the MD5 sum that each connection states (the recorder computed
    it from the definition), and so does this.

    Args:
        connections: Connections of a ROS 1 bag (``Reader.connections``).

    Returns:
        True when there is at least one and each is a LaserScan of :data:`ROS1_MD5`.
    """
    return bool(connections) and all(
        c.msgtype == LASERSCAN and c.digest == ROS1_MD5 for c in connections
    )


def raw_messages(
    reader: Reader, connections: Sequence[Connection]
) -> Iterator[tuple[int, memoryview]]:
    """Yield the messages of some connections of an open bag, in the order of ``Reader.messages``.

    Args:
        reader: The open bag.
        connections: Its connections to read (of one topic, or several).

    Yields:
        The receive time (ns) and the message's bytes: a read-only view of its decompressed
        chunk (copy what must outlive the next message).

    Raises:
        ValueError: If a chunk is shorter than its index says, or the index points at
            anything but a message.
    """
    bio = reader.bio
    if bio is None:
        msg = f"{reader.path}: the bag is not open"
        raise ValueError(msg)
    current, data, view = -1, b"", memoryview(b"")
    for entry in heapq.merge(*(reader.indexes[c.id] for c in connections)):
        if entry.chunk_pos != current:
            chunk = reader.chunks[entry.chunk_pos]
            bio.seek(chunk.datapos)
            stored = bio.read(chunk.datasize)
            if len(stored) != chunk.datasize:
                msg = f"chunk at byte {entry.chunk_pos}: {len(stored)} of {chunk.datasize} bytes"
                raise ValueError(msg)
            data = chunk.decompressor(stored)
            view = memoryview(data).toreadonly()
            current = entry.chunk_pos
        at, size = entry.offset, len(data)
        while True:  # as Reader.messages: connection records may come before the message
            end = at + 4 + (_U32.unpack_from(data, at)[0] if at + 4 <= size else size)
            if end + 4 > size:
                msg = f"chunk at byte {entry.chunk_pos}, offset {at}: record runs past the chunk"
                raise ValueError(msg)
            (n_data,) = _U32.unpack_from(data, end)
            if data.find(_OP_MESSAGE, at + 4, end) >= 0:
                break
            if data.find(_OP_CONNECTION, at + 4, end) < 0:
                msg = f"chunk at byte {entry.chunk_pos}, offset {at}: not a message record"
                raise ValueError(msg)
            at = end + 4 + n_data
        start = end + 4
        if start + n_data > size:
            msg = f"chunk at byte {entry.chunk_pos}, offset {at}: record runs past the chunk"
            raise ValueError(msg)
        yield entry.time, view[start : start + n_data]
