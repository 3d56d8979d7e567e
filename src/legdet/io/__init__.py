"""Reading and writing scans: ROS bags, plain CSV/NPZ scan files, atomic writes.

Feature tables (Parquet, pyarrow: the ``train`` extra) are in :mod:`legdet.io.tables`.
"""

from legdet.io.atomic import atomic_write
from legdet.io.bags import laserscan_topics, read_messages, read_scans, scan_topics, write_scans
from legdet.io.cloudfiles import read_cloud_file, read_cloud_folder, write_cloud_file
from legdet.io.files import read_scan_file, write_scan_file
from legdet.io.sources import open_scans, scan_source_kind

__all__ = [
    "atomic_write",
    "laserscan_topics",
    "open_scans",
    "read_cloud_file",
    "read_cloud_folder",
    "read_messages",
    "read_scan_file",
    "read_scans",
    "scan_source_kind",
    "scan_topics",
    "write_cloud_file",
    "write_scan_file",
    "write_scans",
]
