"""legdet: find people in 2D laser range finder scans.

The pipeline flows one way: ``Scan`` -> :func:`segment_scan` -> ``Segments`` ->
:func:`compute_features` -> ``FeatureTable``. Readers turn bags and files into scans.

Every public name is imported on first use (PEP 562): ``import legdet`` and the command line's
start load neither numpy, numba nor pydantic until a name that needs them is used.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from legdet.config import Config, FeatureConfig, SegmentConfig, load_config
    from legdet.detect.detector import LegDetector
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
    from legdet.track.tracker import Tracker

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

_WHERE = {
    "Config": "legdet.config",
    "FeatureConfig": "legdet.config",
    "SegmentConfig": "legdet.config",
    "load_config": "legdet.config",
    "LegDetector": "legdet.detect.detector",
    "ConfigError": "legdet.errors",
    "DataFileError": "legdet.errors",
    "FeatureError": "legdet.errors",
    "LegdetError": "legdet.errors",
    "ModelFileError": "legdet.errors",
    "ScanError": "legdet.errors",
    "FeatureSet": "legdet.features",
    "compute_features": "legdet.features",
    "feature_set": "legdet.features",
    "feature_sets": "legdet.features",
    "FeatureTable": "legdet.features.table",
    "extract_features": "legdet.pipeline",
    "Segments": "legdet.segment",
    "segment_scan": "legdet.segment",
    "segment_scans": "legdet.segment",
    "SENSORS": "legdet.sensors.laser",
    "Scan": "legdet.sensors.laser",
    "SensorSpec": "legdet.sensors.laser",
    "sensor": "legdet.sensors.laser",
    "Tracker": "legdet.track.tracker",
}
"""The module of each public name."""


def __getattr__(name: str) -> object:
    """Import a public name from its module on first use, and keep it."""
    if name == "__version__":
        from legdet.version import legdet_version  # noqa: PLC0415

        value: object = legdet_version()
    elif name in _WHERE:
        value = getattr(import_module(_WHERE[name]), name)
    else:
        msg = f"module 'legdet' has no attribute {name!r}"
        raise AttributeError(msg)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
