"""Batched geometry kernels: one compiled pass over all segments of a scan or a batch.

Each kernel returns a matrix with one row per segment and one column per measure; the feature
units of :mod:`legdet.features.paper`, :mod:`legdet.features.leigh` and
:mod:`legdet.features.portable` each name one column of one kernel.

A kernel's measures are the fields of a NamedTuple class (:class:`ShapeColumns`, ...), each with
its unit and meaning; their order is the column order. The module makes one instance of each whose
values are the column indices (:data:`SHAPE`: ``SHAPE.polygon_area`` is the column of the polygon
area), and the kernel fills its row by name, ``row[SHAPE.polygon_area] = ...``: numba freezes the
global into constants, so naming a column costs nothing and no index is written by hand.
"""

from __future__ import annotations

import math
from typing import NamedTuple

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
    "CONTEXT",
    "CONTEXT_COLUMNS",
    "CONTEXT_RADIUS_M",
    "DENSITY",
    "DENSITY_COLUMNS",
    "LEIGH",
    "LEIGH_COLUMNS",
    "SHAPE",
    "SHAPE_COLUMNS",
    "ContextColumns",
    "DensityColumns",
    "LeighColumns",
    "ShapeColumns",
    "context_table",
    "density_table",
    "leigh_table",
    "shape_table",
]


class ShapeColumns(NamedTuple):
    """The measures of :func:`shape_table`, in column order (a value: that measure's column)."""

    n_points: int
    """Number of points (1)."""
    centroid_x: int
    """x of the mean point (m)."""
    centroid_y: int
    """y of the mean point (m)."""
    chord_extent: int
    """Spread of the points along the chord from first to last point (m)."""
    normal_extent: int
    """Spread of the points across that chord (m)."""
    polyline_length: int
    """Length of the open polyline through the points (m)."""
    chord_length: int
    """Distance from the first to the last point (m)."""
    polygon_perimeter: int
    """Polyline plus closing chord (m)."""
    centroid_distance: int
    """Distance from the sensor to the mean point (m)."""
    polygon_area: int
    """Shoelace area of the closed polygon (m^2)."""
    taubin_radius: int
    """Radius of the Taubin circle fit (m)."""
    taubin_mse: int
    """Mean squared radial error to that circle (m^2)."""
    inscribed_angle_mean: int
    """Mean inscribed angle (rad)."""


SHAPE = ShapeColumns(*range(len(ShapeColumns._fields)))
"""Column index of every measure of :func:`shape_table`."""

SHAPE_COLUMNS: tuple[str, ...] = ShapeColumns._fields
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
    row = np.empty(len(SHAPE), np.float64)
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
        row[SHAPE.n_points] = n
        row[SHAPE.centroid_x] = cx
        row[SHAPE.centroid_y] = cy
        row[SHAPE.chord_extent] = along
        row[SHAPE.normal_extent] = across
        row[SHAPE.polyline_length] = polyline
        row[SHAPE.chord_length] = chord
        row[SHAPE.polygon_perimeter] = polyline + chord
        row[SHAPE.centroid_distance] = math.sqrt(cx * cx + cy * cy)
        row[SHAPE.polygon_area] = polygon_area(sx, sy)
        row[SHAPE.taubin_radius] = radius
        row[SHAPE.taubin_mse] = mse
        row[SHAPE.inscribed_angle_mean] = angle_mean
        for j in range(columns.size):
            out[s, j] = row[columns[j]]
    return out


class LeighColumns(NamedTuple):
    """The measures of :func:`leigh_table`, in the order of Leigh et al. 2015."""

    num_points: int
    """Number of points (1)."""
    std: int
    """Sample standard deviation of the distances to the mean point (m)."""
    avg_median_dev: int
    """Mean distance to the median point (m)."""
    width: int
    """Distance from the first to the last point (m)."""
    linearity: int
    """Sum of squared distances to the total least squares line (m^2)."""
    circularity: int
    """Sum of squared radial errors to the Kasa circle (m^2)."""
    radius: int
    """Radius of the Kasa circle (m)."""
    boundary_length: int
    """Length of the open polyline (m)."""
    boundary_regularity: int
    """Standard deviation of the steps between consecutive points (m)."""
    mean_curvature: int
    """Mean inverse circumradius of each point and its neighbours (1/m)."""
    mean_angular_difference: int
    """Mean turning angle at the interior points (rad)."""
    iav: int
    """Mean inscribed angle (rad)."""
    std_iav: int
    """Standard deviation of the inscribed angles (rad)."""
    distance: int
    """Distance from the sensor to the median point (m)."""
    distance_per_point: int
    """That distance over the number of points (m)."""
    occluded_after: int
    """1 unless the beam after the last point returned a farther range (1)."""
    occluded_before: int
    """1 unless the beam before the first point returned a farther range (1)."""


LEIGH = LeighColumns(*range(len(LeighColumns._fields)))
"""Column index of every measure of :func:`leigh_table`."""

LEIGH_COLUMNS: tuple[str, ...] = LeighColumns._fields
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
    row = np.empty(len(LEIGH), np.float64)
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
        row[LEIGH.num_points] = n
        row[LEIGH.std] = math.sqrt(sq / (n - 1)) if n > 1 else 0.0
        row[LEIGH.avg_median_dev] = med_dev / n
        row[LEIGH.width] = math.sqrt((sx[n - 1] - sx[0]) ** 2 + (sy[n - 1] - sy[0]) ** 2)
        row[LEIGH.linearity] = n * line_residual(sx, sy)
        row[LEIGH.circularity] = n * mse
        row[LEIGH.radius] = radius
        row[LEIGH.boundary_length] = step_sum
        row[LEIGH.boundary_regularity] = regularity
        row[LEIGH.mean_curvature] = curvature
        row[LEIGH.mean_angular_difference] = turning
        row[LEIGH.iav] = iav
        row[LEIGH.std_iav] = std_iav
        row[LEIGH.distance] = distance
        row[LEIGH.distance_per_point] = distance / n
        row[LEIGH.occluded_after] = 1.0 if occluded_after[s] else 0.0
        row[LEIGH.occluded_before] = 1.0 if occluded_before[s] else 0.0
        for j in range(columns.size):
            out[s, j] = row[columns[j]]
    return out


class DensityColumns(NamedTuple):
    """The measures of :func:`density_table`, in column order."""

    beam_step: int
    """Angle between neighbouring beams, read off the segment (rad)."""
    arc_points: int
    """Number of points times the beam spacing at the centroid's range (m)."""
    relative_boundary_regularity: int
    """Boundary regularity over that beam spacing (1)."""


DENSITY = DensityColumns(*range(len(DensityColumns._fields)))
"""Column index of every measure of :func:`density_table`."""

DENSITY_COLUMNS: tuple[str, ...] = DensityColumns._fields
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
    row = np.empty(len(DENSITY), np.float64)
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
        row[DENSITY.beam_step] = step_beam
        row[DENSITY.arc_points] = n * spacing
        row[DENSITY.relative_boundary_regularity] = regularity / spacing if spacing > 0.0 else 0.0
        for j in range(columns.size):
            out[s, j] = row[columns[j]]
    return out


CONTEXT_RADIUS_M = 5.0
"""How far :func:`context_table` looks for a segment's neighbours (m): a distance beyond it, or
no neighbour at all, reads as this value."""


class ContextColumns(NamedTuple):
    """The measures of :func:`context_table`, in column order: what lies around a segment."""

    neighbour_distance: int
    """Distance from the mean point to the nearest other segment's mean point in the scan (m)."""
    neighbour_width: int
    """First-to-last width of that nearest segment (m)."""
    side_gap_near: int
    """Distance to the nearer of the segments just before and after it in the scan (m)."""
    side_gap_far: int
    """Distance to the farther of them (m)."""


CONTEXT = ContextColumns(*range(len(ContextColumns._fields)))
"""Column index of every measure of :func:`context_table`."""

CONTEXT_COLUMNS: tuple[str, ...] = ContextColumns._fields
"""Columns of :func:`context_table`, in order."""


@compiled
def context_table(
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    offsets: NDArray[np.int64],
    scan_index: NDArray[np.int64],
    columns: NDArray[np.int64],
) -> NDArray[np.float64]:
    """Measures of each segment's surroundings: the other segments of its own scan.

    A leg has its partner leg a few decimetres away and free space beside it; a piece of wall
    has more wall just before and after it in the scan. Distances run between mean points and
    stop at :data:`CONTEXT_RADIUS_M` (no neighbour reads as that radius, and its width as 0), so
    they do not depend on the scanner's resolution or field of view beyond that radius. The
    segments before and after are those next in the scan's order; the first and last segments
    of a scan have none on that side (for a 360-degree scan too: the seam is not closed).

    Args:
        x: x of all points (m), segment after segment.
        y: y of all points (m).
        offsets: Segment starts, shape (n_segments + 1,).
        scan_index: Scan of each segment; a scan's segments are consecutive, in scan order.
        columns: Which measures to return, as indices into :data:`CONTEXT_COLUMNS`, in order.

    Returns:
        Matrix of shape (n_segments, len(columns)).
    """
    n_seg = offsets.size - 1
    out = np.empty((n_seg, columns.size), np.float64)
    cx = np.empty(n_seg, np.float64)
    cy = np.empty(n_seg, np.float64)
    width = np.empty(n_seg, np.float64)
    for s in range(n_seg):
        a = offsets[s]
        b = offsets[s + 1]
        cx[s], cy[s] = mean_point(x[a:b], y[a:b])
        width[s] = math.sqrt((x[b - 1] - x[a]) ** 2 + (y[b - 1] - y[a]) ** 2)
    row = np.empty(len(CONTEXT), np.float64)
    first = 0
    while first < n_seg:
        last = first
        while last + 1 < n_seg and scan_index[last + 1] == scan_index[first]:
            last += 1
        for s in range(first, last + 1):
            nearest = CONTEXT_RADIUS_M
            nearest_width = 0.0
            for t in range(first, last + 1):
                if t != s:
                    d = math.sqrt((cx[t] - cx[s]) ** 2 + (cy[t] - cy[s]) ** 2)
                    if d < nearest:
                        nearest = d
                        nearest_width = width[t]
            before = CONTEXT_RADIUS_M
            if s > first:
                before = min(before, math.sqrt((cx[s - 1] - cx[s]) ** 2 + (cy[s - 1] - cy[s]) ** 2))
            after = CONTEXT_RADIUS_M
            if s < last:
                after = min(after, math.sqrt((cx[s + 1] - cx[s]) ** 2 + (cy[s + 1] - cy[s]) ** 2))
            row[CONTEXT.neighbour_distance] = nearest
            row[CONTEXT.neighbour_width] = nearest_width
            row[CONTEXT.side_gap_near] = min(before, after)
            row[CONTEXT.side_gap_far] = max(before, after)
            for j in range(columns.size):
                out[s, j] = row[columns[j]]
        first = last + 1
    return out
