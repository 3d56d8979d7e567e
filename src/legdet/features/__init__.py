"""Features: geometric descriptions of segments, organised in registered feature sets."""

from legdet.features.registry import (
    Feature,
    FeatureSet,
    compute_features,
    feature_set,
    feature_sets,
    register_feature_set,
)

__all__ = [
    "Feature",
    "FeatureSet",
    "compute_features",
    "feature_set",
    "feature_sets",
    "register_feature_set",
]
