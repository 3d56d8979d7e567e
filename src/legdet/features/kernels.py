"""Batched geometry kernels: one compiled pass over all segments of a scan or a batch.

Each kernel returns a matrix with one row per segment and one column per measure; the feature
units of :mod:`legdet.features.paper` and :mod:`legdet.features.leigh` pick and combine columns.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from legdet.features.geometry import (
    boundary_steps,
    chord_extents,
    fit_circle_kasa,
    fit_circle_taubin,
    inscribed_angles,
    line_residual,
    mean_point,
    polygon_area,
    polyline_length,
)
from legdet.jit import compiled

__all__ = [
    "DENSITY_COLUMNS",
    "LEIGH_COLUMNS",
    "SHAPE_COLUMNS",
    "density_table",
    "leigh_table",
    "shape_table",
]

SHAPE_COLUMNS = (
    "n_points",
    "centroid_x",
    "centroid_y",
    "chord_extent",
    "normal_extent",
    "polyline_length",
    "chord_length",
    "polygon_perimeter",
    "centroid_distance",
    "polygon_area",
    "taubin_radius",
    "taubin_mse",
    "inscribed_angle_mean",
)
"""Columns of :func:`shape_table`, in order."""


@compiled
def shape_table(
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    offsets: NDArray[np.int64],
    columns: NDArray[np.int64],
) -> NDArray[np.float64]:
    """Shape measures of every segment.

    Args:
        x: x of all points (m), segment after segment.
        y: y of all points (m).
        offsets: Segment starts, shape (n_segments + 1,).
        columns: Which measures to return, as indices into :data:`SHAPE_COLUMNS`, in order.

    Returns:
        Matrix of shape (n_segments, len(columns)).
    """
    n_seg = offsets.size - 1
    out = np.empty((n_seg, columns.size), np.float64)
    row = np.empty(13, np.float64)
    for s in range(n_seg):
        a = offsets[s]
        b = offsets[s + 1]
        sx = x[a:b]
        sy = y[a:b]
        n = b - a
        cx, cy = mean_point(sx, sy)
        along, across = chord_extents(sx, sy)
        _, _, radius, mse = fit_circle_taubin(sx, sy)
        angle_mean, _ = inscribed_angles(sx, sy)
        polyline = polyline_length(sx, sy)
        chord = math.sqrt((sx[n - 1] - sx[0]) ** 2 + (sy[n - 1] - sy[0]) ** 2)
        row[0] = n
        row[1] = cx
        row[2] = cy
        row[3] = along
        row[4] = across
        row[5] = polyline
        row[6] = chord
        row[7] = polyline + chord
        row[8] = math.sqrt(cx * cx + cy * cy)
        row[9] = polygon_area(sx, sy)
        row[10] = radius
        row[11] = mse
        row[12] = angle_mean
        for j in range(columns.size):
            out[s, j] = row[columns[j]]
    return out


LEIGH_COLUMNS = (
    "num_points",
    "std",
    "avg_median_dev",
    "width",
    "linearity",
    "circularity",
    "radius",
    "boundary_length",
    "boundary_regularity",
    "mean_curvature",
    "mean_angular_difference",
    "iav",
    "std_iav",
    "distance",
    "distance_per_point",
    "occluded_after",
    "occluded_before",
)
"""Columns of :func:`leigh_table`, in the order of Leigh et al. 2015."""


@compiled
def leigh_table(
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    offsets: NDArray[np.int64],
    occluded_before: NDArray[np.bool_],
    occluded_after: NDArray[np.bool_],
    columns: NDArray[np.int64],
) -> NDArray[np.float64]:
    """The 17 features of Leigh et al. 2015 for every segment.

    Args:
        x: x of all points (m), segment after segment.
        y: y of all points (m).
        offsets: Segment starts, shape (n_segments + 1,).
        occluded_before: Per segment, whether the beam before its first point is not farther.
        occluded_after: The same after its last point.
        columns: Which measures to return, as indices into :data:`LEIGH_COLUMNS`, in order.

    Returns:
        Matrix of shape (n_segments, len(columns)).
    """
    n_seg = offsets.size - 1
    out = np.empty((n_seg, columns.size), np.float64)
    row = np.empty(17, np.float64)
    for s in range(n_seg):
        a = offsets[s]
        b = offsets[s + 1]
        sx = x[a:b]
        sy = y[a:b]
        n = b - a
        mx, my = mean_point(sx, sy)
        medx = np.median(sx)
        medy = np.median(sy)
        sq = 0.0
        med_dev = 0.0
        for i in range(n):
            sq += (sx[i] - mx) ** 2 + (sy[i] - my) ** 2
            med_dev += math.sqrt((sx[i] - medx) ** 2 + (sy[i] - medy) ** 2)
        step_sum, regularity = boundary_steps(sx, sy)
        # Curvature and turning angle at each interior point, from its two neighbours.
        curvature = 0.0
        turning = 0.0
        for i in range(1, n - 1):
            ax = sx[i - 1] - sx[i]
            ay = sy[i - 1] - sy[i]
            bx = sx[i + 1] - sx[i]
            by = sy[i + 1] - sy[i]
            side_a = math.sqrt(bx * bx + by * by)
            side_b = math.sqrt(ax * ax + ay * ay)
            side_c = math.sqrt((sx[i + 1] - sx[i - 1]) ** 2 + (sy[i + 1] - sy[i - 1]) ** 2)
            prod = side_a * side_b * side_c
            if prod > 0.0:
                # 4 * triangle area / (a b c) = 1 / circumradius; the area from the cross product.
                curvature += 2.0 * abs(ax * by - ay * bx) / prod
            theta = math.atan2(bx * ay - by * ax, bx * ax + by * ay)
            if theta < 0.0:
                theta += 2.0 * math.pi
            turning += theta
        if n >= 3:
            curvature /= n - 2
            turning /= n - 2
        else:
            turning = math.pi
        _, _, radius, mse = fit_circle_kasa(sx, sy)
        iav, std_iav = inscribed_angles(sx, sy)
        distance = math.sqrt(medx * medx + medy * medy)
        row[0] = n
        row[1] = math.sqrt(sq / (n - 1)) if n > 1 else 0.0
        row[2] = med_dev / n
        row[3] = math.sqrt((sx[n - 1] - sx[0]) ** 2 + (sy[n - 1] - sy[0]) ** 2)
        row[4] = n * line_residual(sx, sy)
        row[5] = n * mse
        row[6] = radius
        row[7] = step_sum
        row[8] = regularity
        row[9] = curvature
        row[10] = turning
        row[11] = iav
        row[12] = std_iav
        row[13] = distance
        row[14] = distance / n
        row[15] = 1.0 if occluded_after[s] else 0.0
        row[16] = 1.0 if occluded_before[s] else 0.0
        for j in range(columns.size):
            out[s, j] = row[columns[j]]
    return out


DENSITY_COLUMNS = (
    "beam_step",
    "arc_points",
    "relative_boundary_regularity",
)
"""Columns of :func:`density_table`, in order."""


@compiled
def density_table(
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    beam: NDArray[np.int32],
    offsets: NDArray[np.int64],
    columns: NDArray[np.int64],
) -> NDArray[np.float64]:
    """Point density measures of every segment, relative to the scanner's angular resolution.

    The scanner's angle between neighbouring beams is read off the segment itself: the angle
    the sensor sees between consecutive points, over the beams between them (pairs across the
    seam of a 360-degree scan, whose beam index goes down, are left out). At the centroid's range
    ``r`` neighbouring beams lie ``r * beam_step`` apart, so a count or a spacing divided by it
    no longer depends on the resolution.

    Args:
        x: x of all points (m), segment after segment.
        y: y of all points (m).
        beam: Beam index of every point.
        offsets: Segment starts, shape (n_segments + 1,).
        columns: Which measures to return, as indices into :data:`DENSITY_COLUMNS`, in order.

    Returns:
        Matrix of shape (n_segments, len(columns)); 0 where a segment has one point.
    """
    n_seg = offsets.size - 1
    out = np.empty((n_seg, columns.size), np.float64)
    row = np.empty(3, np.float64)
    for s in range(n_seg):
        a = offsets[s]
        b = offsets[s + 1]
        n = b - a
        angle = 0.0
        beams = 0
        for i in range(a + 1, b):
            gap = beam[i] - beam[i - 1]
            if gap > 0:
                cross = x[i - 1] * y[i] - y[i - 1] * x[i]
                dot = x[i - 1] * x[i] + y[i - 1] * y[i]
                angle += abs(math.atan2(cross, dot))
                beams += gap
        cx, cy = mean_point(x[a:b], y[a:b])
        _, regularity = boundary_steps(x[a:b], y[a:b])
        step_beam = angle / beams if beams > 0 else 0.0
        spacing = step_beam * math.sqrt(cx * cx + cy * cy)
        row[0] = step_beam
        row[1] = n * spacing
        row[2] = regularity / spacing if spacing > 0.0 else 0.0
        for j in range(columns.size):
            out[s, j] = row[columns[j]]
    return out
