"""legdet: find people in 2D laser range finder scans.

The pipeline flows one way: ``Scan`` -> :func:`segment_scan` -> ``Segments`` ->
:func:`compute_features` -> ``FeatureTable``. Readers turn bags and files into scans.
"""

from legdet.config import Config, FeatureConfig, SegmentConfig, load_config
from legdet.errors import (
    ConfigError,
    DataFileError,
    FeatureError,
    LegdetError,
    ModelFileError,
    ScanError,
)
from legdet.features import FeatureSet, compute_features, feature_set, feature_sets
from legdet.features.table import FeatureTable
from legdet.pipeline import extract_features
from legdet.segment import Segments, segment_scan, segment_scans
from legdet.sensors.laser import SENSORS, Scan, SensorSpec, sensor

__all__ = [
    "SENSORS",
    "Config",
    "ConfigError",
    "DataFileError",
    "FeatureConfig",
    "FeatureError",
    "FeatureSet",
    "FeatureTable",
    "LegdetError",
    "ModelFileError",
    "Scan",
    "ScanError",
    "SegmentConfig",
    "Segments",
    "SensorSpec",
    "compute_features",
    "extract_features",
    "feature_set",
    "feature_sets",
    "load_config",
    "segment_scan",
    "segment_scans",
    "sensor",
]
