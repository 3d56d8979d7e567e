"""Opening any scan source by its path: bags, scan files and point clouds by suffix or folder."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Literal

from legdet.config import PointCloudConfig
from legdet.errors import DataFileError
from legdet.io.bags import count_scans, read_scans
from legdet.io.cloudfiles import CLOUD_SUFFIXES, read_cloud_file, read_cloud_folder
from legdet.io.files import read_scan_file
from legdet.sensors.laser import Scan

__all__ = ["SourceKind", "open_scans", "scan_count", "scan_source_kind"]

_BAG_SUFFIXES = (".bag", ".db3", ".mcap")
_FILE_SUFFIXES = (".csv", ".npz")

SourceKind = Literal["bag", "file", "clouds"]
"""A bag (with topics), a scan file, or a point-cloud file or folder of them."""


def scan_source_kind(path: Path) -> SourceKind:
    """Say what kind of scan source a path is, by suffix or folder contents.

    Args:
        path: A bag (``.bag``, ``.db3``, ``.mcap``, a ROS 2 bag folder), a ``.csv`` / ``.npz``
            scan file, a ``.ply`` / ``.pcd`` file or a folder of them.

    Returns:
        ``bag``, ``file`` or ``clouds``.

    Raises:
        DataFileError: If the suffix is none of the supported ones (the message lists them), or
            a folder is neither a ROS 2 bag nor a folder of point clouds.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if path.is_dir():
        if (path / "metadata.yaml").is_file():
            return "bag"
        if any(p.suffix.lower() in CLOUD_SUFFIXES for p in path.iterdir()):
            return "clouds"
        msg = (
            f"{path}: directory has no metadata.yaml and no .ply/.pcd files; expected a ROS 2 "
            "bag directory or a folder of point clouds"
        )
        raise DataFileError(msg)
    if suffix in _BAG_SUFFIXES:
        return "bag"
    if suffix in _FILE_SUFFIXES:
        return "file"
    if suffix in CLOUD_SUFFIXES:
        return "clouds"
    supported = ", ".join((*_BAG_SUFFIXES, *_FILE_SUFFIXES, *CLOUD_SUFFIXES))
    msg = (
        f"{path}: unknown scan source suffix {path.suffix!r}; supported: {supported}, "
        "a ROS 2 bag directory or a folder of .ply/.pcd files"
    )
    raise DataFileError(msg)


def open_scans(
    path: Path, topic: str | None = None, cloud: PointCloudConfig | None = None
) -> Iterator[Scan]:
    """Yield the scans of a bag, a scan file or point clouds, chosen by suffix.

    A ``.bag`` file, a ROS 2 bag directory or a ``.db3``/``.mcap`` file is read as a bag with
    :func:`read_scans` (LaserScan or PointCloud2 topics); a ``.csv`` or ``.npz`` file with
    :func:`read_scan_file`; a ``.ply`` / ``.pcd`` file, or a folder of them in frame-number
    order, with :mod:`legdet.io.cloudfiles`.

    Args:
        path: The bag, scan file, point-cloud file or folder.
        topic: The LaserScan or PointCloud2 topic of a bag; None picks the only one. Must be
            None for other sources, which have no topics.
        cloud: How point clouds become beam grids (default ``PointCloudConfig()``).

    Returns:
        An iterator over the scans in file order; reading errors are raised while iterating.

    Raises:
        DataFileError: If the suffix is none of the supported ones (the message lists them), or
            a topic is given for a source without topics.
    """
    path = Path(path)
    kind = scan_source_kind(path)
    if kind == "bag":
        return read_scans(path, topic, cloud)
    if topic is not None:
        msg = f"{path}: a {path.suffix or 'folder'} scan file has no topics, got topic {topic!r}"
        raise DataFileError(msg)
    if kind == "file":
        return read_scan_file(path)
    if path.is_dir():
        return (item.scan for item in read_cloud_folder(path, cloud))
    return iter([read_cloud_file(path, cloud)])


def scan_count(path: Path, topic: str | None = None) -> int | None:
    """Return how many scans :func:`open_scans` yields where that is known without reading them.

    Args:
        path: The bag or scan file.
        topic: The LaserScan topic of a bag; None picks the only one.

    Returns:
        The count from a bag's index, or None for a scan file or point clouds (counted by
        reading).

    Raises:
        DataFileError: As :func:`open_scans`.
    """
    path = Path(path)
    if scan_source_kind(path) == "bag":
        return count_scans(path, topic)
    return None
