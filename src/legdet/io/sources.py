"""Opening any scan source by its path: bags by suffix or folder, scan files by suffix."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

from legdet.errors import DataFileError
from legdet.io.bags import count_scans, read_scans
from legdet.io.files import read_scan_file
from legdet.sensors.laser import Scan

__all__ = ["open_scans", "scan_count"]

_BAG_SUFFIXES = (".bag", ".db3", ".mcap")
_FILE_SUFFIXES = (".csv", ".npz")


def open_scans(path: Path, topic: str | None = None) -> Iterator[Scan]:
    """Yield the scans of a bag or a scan file, chosen by suffix.

    A ``.bag`` file, a directory (ROS 2 bag) or a ``.db3``/``.mcap`` file is read as a bag with
    :func:`read_scans`; a ``.csv`` or ``.npz`` file with :func:`read_scan_file`.

    Args:
        path: The bag or scan file.
        topic: The LaserScan topic of a bag; None picks the only one. Must be None for scan
            files, which have no topics.

    Returns:
        An iterator over the scans in file order; reading errors are raised while iterating.

    Raises:
        DataFileError: If the suffix is none of the supported ones (the message lists them), or
            a topic is given for a scan file.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if path.is_dir() or suffix in _BAG_SUFFIXES:
        return read_scans(path, topic)
    if suffix in _FILE_SUFFIXES:
        if topic is not None:
            msg = f"{path}: a {suffix} scan file has no topics, got topic {topic!r}"
            raise DataFileError(msg)
        return read_scan_file(path)
    supported = ", ".join((*_BAG_SUFFIXES, *_FILE_SUFFIXES))
    msg = (
        f"{path}: unknown scan source suffix {path.suffix!r}; supported: {supported} "
        "or a ROS 2 bag directory"
    )
    raise DataFileError(msg)


def scan_count(path: Path, topic: str | None = None) -> int | None:
    """Return how many scans :func:`open_scans` yields where that is known without reading them.

    Args:
        path: The bag or scan file.
        topic: The LaserScan topic of a bag; None picks the only one.

    Returns:
        The count from a bag's index, or None for a scan file (its scans are counted by reading).

    Raises:
        DataFileError: As :func:`open_scans`.
    """
    path = Path(path)
    if path.is_dir() or path.suffix.lower() in _BAG_SUFFIXES:
        return count_scans(path, topic)
    return None
