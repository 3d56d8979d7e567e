"""Reading and writing scans: ROS bags, plain CSV/NPZ scan files, atomic writes.

Feature tables (Parquet, pyarrow: the ``train`` extra) are in :mod:`legdet.io.tables`.
"""

from legdet.io.atomic import atomic_write
from legdet.io.bags import laserscan_topics, read_messages, read_scans, write_scans
from legdet.io.files import read_scan_file, write_scan_file
from legdet.io.sources import open_scans

__all__ = [
    "atomic_write",
    "laserscan_topics",
    "open_scans",
    "read_messages",
    "read_scan_file",
    "read_scans",
    "write_scan_file",
    "write_scans",
]
