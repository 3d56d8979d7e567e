"""Feature set ``portable``: the paper's and Leigh's features, free of the scanner's resolution.

A point count, or the spacing of points, measures the scanner as much as the object: the same leg
gives twice the points to a scanner of twice the angular resolution. This set takes the paper's
nine features and Leigh et al.'s that they do not hold, with the count and the boundary
regularity divided by the spacing of neighbouring beams at the segment's range (``r * dtheta``,
read off the segment: :func:`legdet.features.kernels.density_table`), and without Leigh's
distance per point. On the leg_tracker bags, grouped natural F1 is 0.55 with them against 0.51
with ``combined`` (``legdet bench real --recipe real-portable --recipe real-combined``, at the
time; the shipped recipe now uses ``surround``: these features, the segment's neighbours and
the scan's profile around it).
"""

from __future__ import annotations

from legdet.features.feature import Feature, FeatureSet
from legdet.features.leigh import (
    AVG_MEDIAN_DEV,
    BOUNDARY_LENGTH,
    CIRCULARITY,
    DISTANCE_MEDIAN,
    LINEARITY,
    MEAN_ANGULAR_DIFFERENCE,
    MEAN_CURVATURE,
    OCCLUDED_AFTER,
    OCCLUDED_BEFORE,
    RADIUS_KASA,
    STD,
    STD_IAV,
    WIDTH_FIRST_LAST,
)
from legdet.features.paper import ANGLES, AREA, DEPTH, DISTANCE, PERIMETER, RADIUS, SIGMA, WIDTH

__all__ = ["PORTABLE"]


ARC_POINTS = Feature(
    name="arc_points",
    unit="m",
    kernel="density",
    measure="arc_points",
    definition=(
        "Number of points times the spacing of neighbouring beams at the centroid's range "
        "(n r dtheta): the point count in metres of arc, the same for any angular resolution."
    ),
)


RELATIVE_BOUNDARY_REGULARITY = Feature(
    name="relative_boundary_regularity",
    unit="1",
    kernel="density",
    measure="relative_boundary_regularity",
    definition=(
        "Standard deviation of the steps between consecutive points over the spacing of "
        "neighbouring beams at the centroid's range (r dtheta)."
    ),
)


PORTABLE = FeatureSet(
    name="portable",
    version=2,
    description=(
        "the paper's nine and Leigh et al.'s other features, with the point count and spacing "
        "relative to the scanner's resolution, for any scanner"
    ),
    features=(
        DEPTH,
        WIDTH,
        PERIMETER,
        RADIUS,
        SIGMA,
        AREA,
        DISTANCE,
        ARC_POINTS,
        ANGLES,
        STD,
        AVG_MEDIAN_DEV,
        WIDTH_FIRST_LAST,
        LINEARITY,
        CIRCULARITY,
        RADIUS_KASA,
        BOUNDARY_LENGTH,
        RELATIVE_BOUNDARY_REGULARITY,
        MEAN_CURVATURE,
        MEAN_ANGULAR_DIFFERENCE,
        STD_IAV,
        DISTANCE_MEDIAN,
        OCCLUDED_AFTER,
        OCCLUDED_BEFORE,
    ),
    is_resolution_free=True,
)
