"""Reading and writing scans: ROS bags, plain CSV/NPZ scan files, tables and atomic writes."""

from legdet.io.atomic import atomic_write
from legdet.io.bags import laserscan_topics, read_messages, read_scans, write_scans
from legdet.io.files import read_scan_file, write_scan_file
from legdet.io.sources import open_scans
from legdet.io.tables import read_feature_table, write_feature_table

__all__ = [
    "atomic_write",
    "laserscan_topics",
    "open_scans",
    "read_feature_table",
    "read_messages",
    "read_scan_file",
    "read_scans",
    "write_feature_table",
    "write_scan_file",
    "write_scans",
]
