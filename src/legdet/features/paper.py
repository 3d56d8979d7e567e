"""Feature set ``paper``: the nine features of the paper's section 5.3.

``angles``: the paper says "sum of the internal angles of the polygon", but for any simple polygon
that sum is (n - 2) * pi, a function of the point count alone. legdet uses the mean inscribed angle
instead (see :func:`legdet.features.geometry.inscribed_angles`): pi for a straight segment, pi / 2
for a half circle, so it measures how round the segment is, independently of its point count.
"""

from __future__ import annotations

from legdet.features.feature import Feature, FeatureSet

__all__ = ["PAPER"]


DEPTH = Feature(
    name="depth",
    unit="m",
    kernel="shape",
    measure="normal_extent",
    definition="Front-to-back extent: spread of the points across the chord (first to last point).",
)


WIDTH = Feature(
    name="width",
    unit="m",
    kernel="shape",
    measure="chord_extent",
    definition=(
        "Side-to-side extent: spread of the points along the chord, perpendicular to the depth."
    ),
)


PERIMETER = Feature(
    name="perimeter",
    unit="m",
    kernel="shape",
    measure="polygon_perimeter",
    definition=(
        "Perimeter of the closed polygon of the points: their polyline plus the closing chord."
    ),
)


RADIUS = Feature(
    name="radius",
    unit="m",
    kernel="shape",
    measure="taubin_radius",
    definition="Radius of the Taubin (1991) algebraic circle fit; 10 m for straight segments.",
)


SIGMA = Feature(
    name="sigma",
    unit="m^2",
    kernel="shape",
    measure="taubin_mse",
    definition=(
        "Mean squared radial error of the points to the Taubin circle (straight line if capped)."
    ),
)


AREA = Feature(
    name="area",
    unit="m^2",
    kernel="shape",
    measure="polygon_area",
    definition="Area of the closed polygon of the points by the shoelace formula.",
)


DISTANCE = Feature(
    name="distance",
    unit="m",
    kernel="shape",
    measure="centroid_distance",
    definition="Distance from the sensor to the centroid (mean point) of the segment.",
)


N_POINTS = Feature(
    name="n_points",
    unit="1",
    kernel="shape",
    measure="n_points",
    definition="Number of points of the segment.",
)


ANGLES = Feature(
    name="angles",
    unit="rad",
    kernel="shape",
    measure="inscribed_angle_mean",
    definition=(
        "Mean inscribed angle first-point / interior point / last-point (pi on a straight line)."
    ),
)


PAPER = FeatureSet(
    name="paper",
    version=1,
    description="the nine geometric features of the paper, section 5.3",
    features=(DEPTH, WIDTH, PERIMETER, RADIUS, SIGMA, AREA, DISTANCE, N_POINTS, ANGLES),
)
