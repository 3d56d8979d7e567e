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
from legdet.version import legdet_version

__version__ = legdet_version()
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
    "LegDetector",
    "LegdetError",
    "ModelFileError",
    "Scan",
    "ScanError",
    "SegmentConfig",
    "Segments",
    "SensorSpec",
    "Tracker",
    "__version__",
    "compute_features",
    "extract_features",
    "feature_set",
    "feature_sets",
    "load_config",
    "segment_scan",
    "segment_scans",
    "sensor",
]


def __getattr__(name: str) -> object:
    """``legdet.LegDetector`` and ``legdet.Tracker``, imported on first use.

    Detection loads onnx and onnxruntime (about a second), which ``import legdet`` and the
    command line's start would otherwise pay for every command.
    """
    if name == "LegDetector":
        from legdet.detect.detector import LegDetector  # noqa: PLC0415

        return LegDetector
    if name == "Tracker":
        from legdet.track.tracker import Tracker  # noqa: PLC0415

        return Tracker
    msg = f"module 'legdet' has no attribute {name!r}"
    raise AttributeError(msg)
