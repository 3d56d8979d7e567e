"""Feature set ``leigh``: the 17 features of Leigh et al. 2015, the published baseline.

A. Leigh, J. Pineau, N. Olmedo, H. Zhang, "Person tracking and identification using a 2D laser
range finder", ICRA 2015 (code: angusleigh/leg_tracker). Written from the definitions; where the
reference code differs from its own definition (means divided by n instead of by the number of
interior points, boundary length 0 for two points), legdet follows the definition. Median points
take the median of x and of y separately, as the reference code does.
"""

from __future__ import annotations

from legdet.features.feature import Feature, FeatureSet
from legdet.features.paper import PAPER

__all__ = ["COMBINED", "LEIGH"]


NUM_POINTS = Feature(
    name="num_points",
    unit="1",
    kernel="leigh",
    measure="num_points",
    definition="Number of points of the segment.",
)


STD = Feature(
    name="std",
    unit="m",
    kernel="leigh",
    measure="std",
    definition=(
        "Standard deviation of the points' distances to their mean point (sample form; 0 if n=1)."
    ),
)


AVG_MEDIAN_DEV = Feature(
    name="avg_median_dev",
    unit="m",
    kernel="leigh",
    measure="avg_median_dev",
    definition="Mean distance of the points to the median point.",
)


WIDTH_FIRST_LAST = Feature(
    name="width_first_last",
    unit="m",
    kernel="leigh",
    measure="width",
    definition="Distance between the first and the last point.",
)


LINEARITY = Feature(
    name="linearity",
    unit="m^2",
    kernel="leigh",
    measure="linearity",
    definition=(
        "Sum of squared orthogonal distances of the points to their best (total least squares) "
        "line."
    ),
)


CIRCULARITY = Feature(
    name="circularity",
    unit="m^2",
    kernel="leigh",
    measure="circularity",
    definition="Sum of squared radial errors to the least-squares (Kasa) circle of the points.",
)


RADIUS_KASA = Feature(
    name="radius_kasa",
    unit="m",
    kernel="leigh",
    measure="radius",
    definition=(
        "Radius of the least-squares (Kasa) circle of the points; 10 m for straight segments."
    ),
)


BOUNDARY_LENGTH = Feature(
    name="boundary_length",
    unit="m",
    kernel="leigh",
    measure="boundary_length",
    definition="Length of the open polyline through the points in scan order.",
)


BOUNDARY_REGULARITY = Feature(
    name="boundary_regularity",
    unit="m",
    kernel="leigh",
    measure="boundary_regularity",
    definition=(
        "Standard deviation of the distances between consecutive points (0 with under 3 points)."
    ),
)


MEAN_CURVATURE = Feature(
    name="mean_curvature",
    unit="1/m",
    kernel="leigh",
    measure="mean_curvature",
    definition=(
        "Mean inverse circumradius of each point with its two neighbours (0 with under 3 points)."
    ),
)


MEAN_ANGULAR_DIFFERENCE = Feature(
    name="mean_angular_difference",
    unit="rad",
    kernel="leigh",
    measure="mean_angular_difference",
    definition=(
        "Mean counter-clockwise angle at each interior point from next to previous neighbour."
    ),
)


IAV = Feature(
    name="iav",
    unit="rad",
    kernel="leigh",
    measure="iav",
    definition=(
        "Mean inscribed angle first-point / interior point / last-point (pi on a straight line)."
    ),
)


STD_IAV = Feature(
    name="std_iav",
    unit="rad",
    kernel="leigh",
    measure="std_iav",
    definition="Standard deviation of the inscribed angles (0 with under 4 points).",
)


DISTANCE_MEDIAN = Feature(
    name="distance_median",
    unit="m",
    kernel="leigh",
    measure="distance",
    definition="Distance from the sensor to the median point of the segment.",
)


DISTANCE_PER_POINT = Feature(
    name="distance_per_point",
    unit="m",
    kernel="leigh",
    measure="distance_per_point",
    definition="Distance to the median point divided by the number of points.",
)


OCCLUDED_AFTER = Feature(
    name="occluded_after",
    unit="1",
    kernel="leigh",
    measure="occluded_after",
    definition=(
        "1 unless the beam after the last point returned a farther range or no range at all "
        "(something nearer may hide the object's continuation; version 2: no return, as out of "
        "range or blanked, no longer counts as hiding)."
    ),
)


OCCLUDED_BEFORE = Feature(
    name="occluded_before",
    unit="1",
    kernel="leigh",
    measure="occluded_before",
    definition=(
        "1 unless the beam before the first point returned a farther range or no range at all "
        "(something nearer may hide the object's continuation; version 2: no return, as out of "
        "range or blanked, no longer counts as hiding)."
    ),
)


LEIGH = FeatureSet(
    name="leigh",
    version=2,
    description="the 17 features of Leigh et al. 2015 (ICRA), the published baseline",
    features=(
        NUM_POINTS,
        STD,
        AVG_MEDIAN_DEV,
        WIDTH_FIRST_LAST,
        LINEARITY,
        CIRCULARITY,
        RADIUS_KASA,
        BOUNDARY_LENGTH,
        BOUNDARY_REGULARITY,
        MEAN_CURVATURE,
        MEAN_ANGULAR_DIFFERENCE,
        IAV,
        STD_IAV,
        DISTANCE_MEDIAN,
        DISTANCE_PER_POINT,
        OCCLUDED_AFTER,
        OCCLUDED_BEFORE,
    ),
)


COMBINED = FeatureSet(
    name="combined",
    version=2,
    description=(
        "the paper's nine features and the eleven of Leigh et al. 2015 that they do not "
        "already hold (shape spread, curvature, angles, boundary and occlusion)"
    ),
    features=(
        *PAPER.features,
        STD,
        AVG_MEDIAN_DEV,
        LINEARITY,
        CIRCULARITY,
        RADIUS_KASA,
        BOUNDARY_REGULARITY,
        MEAN_CURVATURE,
        MEAN_ANGULAR_DIFFERENCE,
        STD_IAV,
        OCCLUDED_AFTER,
        OCCLUDED_BEFORE,
    ),
)
