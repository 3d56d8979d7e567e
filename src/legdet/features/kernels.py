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
    "CUTOUT_BINS",
    "CUTOUT_COLUMNS",
    "CUTOUT_DEPTH_M",
    "CUTOUT_HALF_WIDTH_M",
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
    "cutout_table",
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
def _scan_starts(scan_index: NDArray[np.int64]) -> NDArray[np.int64]:
    """Where each scan's segments start, and the end: scan ``g`` owns ``starts[g]:starts[g + 1]``.

    A scan's segments are consecutive (``scan_index`` the same along them).
    """
    n = scan_index.size
    starts = np.empty(n + 1, np.int64)
    m = 0
    for s in range(n):
        if s == 0 or scan_index[s] != scan_index[s - 1]:
            starts[m] = s
            m += 1
    starts[m] = n
    return starts[: m + 1]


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
    starts = _scan_starts(scan_index)
    for g in range(starts.size - 1):
        first = starts[g]
        last = starts[g + 1] - 1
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
    return out


CUTOUT_HALF_WIDTH_M = 3.0
"""How far to each side of a segment :func:`cutout_table` looks, along the arc at its range (m).
Version 1 of the ``surround`` set looked 0.8 m; on the leg_tracker folds a wider window ranked
better up to about 3 m (a one-off comparison, in the issue's note)."""

CUTOUT_BINS = 30
"""Bins of :func:`cutout_table` across that width (0.2 m each), half on each side."""

CUTOUT_DEPTH_M = 2.0
"""Depths of :func:`cutout_table` are clipped to this many metres before and behind the segment;
a bin with nothing in it reads as the far limit."""

CUTOUT_COLUMNS: tuple[str, ...] = tuple(
    f"cutout_{side}_{k}" for side in ("near", "far") for k in range(CUTOUT_BINS // 2)
)
"""Columns of :func:`cutout_table`, in order: for each band of distance from the segment (0 the
innermost), the nearer of the depths on its two sides, then the farther."""


@compiled
def _wrapped(angle: float) -> float:
    """A difference of two angles in [-pi, pi] as one in [-pi, pi]."""
    if angle > math.pi:
        return angle - 2.0 * math.pi
    if angle < -math.pi:
        return angle + 2.0 * math.pi
    return angle


@compiled
def _cutout_edge(
    profile: NDArray[np.float64], u0: float, d0: float, u1: float, d1: float, bin_width: float
) -> None:
    """Lower ``profile`` to the depth of the edge from (u0, d0) to (u1, d1) at each bin it spans."""
    if u1 < u0:
        u0, d0, u1, d1 = u1, d1, u0, d0
    n = profile.size
    lo = max(math.floor((u0 + CUTOUT_HALF_WIDTH_M) / bin_width), 0)
    hi = min(math.floor((u1 + CUTOUT_HALF_WIDTH_M) / bin_width), n - 1)
    for j in range(lo, hi + 1):
        centre = (j + 0.5) * bin_width - CUTOUT_HALF_WIDTH_M
        if u1 > u0:
            c = min(max(centre, u0), u1)
            d = d0 + (d1 - d0) * (c - u0) / (u1 - u0)
        else:
            d = min(d0, d1)
        profile[j] = min(profile[j], d)


@compiled
def _cutout_segment(
    profile: NDArray[np.float64],
    theta: NDArray[np.float64],
    rho: NDArray[np.float64],
    a: int,
    b: int,
    centre: float,
    r: float,
    reach: float,
) -> None:
    """Draw the points ``a:b`` of one segment, joined, into the profile of a window.

    A segment's points run one way round the sensor, so the first one in the window is found by
    bisection; the points just before and after it are drawn too, for the edges into it. Points
    closer than a quarter of a bin along the arc are thinned to that spacing (a near segment of a
    fine scanner has dozens in a bin), which changes a depth by millimetres.
    """
    bin_width = 2.0 * CUTOUT_HALF_WIDTH_M / profile.size
    last = b - 1
    span = _wrapped(theta[last] - theta[a])
    sign = 1.0 if span >= 0.0 else -1.0
    stride = 1
    if last > a and abs(span) > 0.0:
        stride = max(1, int(0.25 * bin_width / (r * abs(span) / (last - a))))
    lo = a
    hi = last
    while lo < hi:
        mid = (lo + hi) // 2
        if sign * _wrapped(theta[mid] - centre) < -reach:
            lo = mid + 1
        else:
            hi = mid
    k = max(lo - 1, a)
    angle0 = _wrapped(theta[k] - centre)
    d0 = min(max(rho[k] - r, -CUTOUT_DEPTH_M), CUTOUT_DEPTH_M)
    _cutout_edge(profile, r * angle0, d0, r * angle0, d0, bin_width)
    while k < last and sign * angle0 <= reach:
        k = min(k + stride, last)
        angle1 = _wrapped(theta[k] - centre)
        d1 = min(max(rho[k] - r, -CUTOUT_DEPTH_M), CUTOUT_DEPTH_M)
        _cutout_edge(profile, r * angle0, d0, r * angle1, d1, bin_width)
        angle0 = angle1
        d0 = d1


@compiled
def cutout_table(
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    offsets: NDArray[np.int64],
    scan_index: NDArray[np.int64],
    columns: NDArray[np.int64],
) -> NDArray[np.float64]:
    """The scan's depth profile across a window centred on each segment (a DROW-style cutout).

    The window runs :data:`CUTOUT_HALF_WIDTH_M` to each side of the segment's mean point, along
    the arc at its range, in :data:`CUTOUT_BINS` bins. A bin holds the nearest depth of the scan
    there relative to the segment's range (negative: nearer the sensor), clipped to
    :data:`CUTOUT_DEPTH_M`; the points of every segment of the same scan count, joined point to
    point within a segment (so a coarse scanner's sparser points draw the same profile), and a
    bin with nothing reads as the far limit. The window is measured in metres, not beams, so the
    profile does not depend on the scanner's resolution. The two bins at the same distance on
    either side give the nearer and the farther depth, so a scan that runs the other way gives
    the same values (an orientation chosen per segment, such as the fuller side first, flips
    between nearly even sides). Bearings wrap, so on a 360-degree scan a window runs across the
    seam where the scan starts and ends.

    Args:
        x: x of all points (m), segment after segment.
        y: y of all points (m).
        offsets: Segment starts, shape (n_segments + 1,).
        scan_index: Scan of each segment; a scan's segments are consecutive, in scan order.
        columns: Which bins to return, as indices into :data:`CUTOUT_COLUMNS`, in order.

    Returns:
        Matrix of shape (n_segments, len(columns)).
    """
    n_seg = offsets.size - 1
    out = np.empty((n_seg, columns.size), np.float64)
    n_points = x.size
    theta = np.empty(n_points, np.float64)
    rho = np.empty(n_points, np.float64)
    for k in range(n_points):
        theta[k] = math.atan2(y[k], x[k])
        rho[k] = math.sqrt(x[k] * x[k] + y[k] * y[k])
    # each segment's mean point's range and bearing, and its angular half-extent (to skip the
    # segments outside a window at once)
    radius = np.empty(n_seg, np.float64)
    bearing = np.empty(n_seg, np.float64)
    extent = np.zeros(n_seg, np.float64)
    for t in range(n_seg):
        cx, cy = mean_point(x[offsets[t] : offsets[t + 1]], y[offsets[t] : offsets[t + 1]])
        radius[t] = max(math.sqrt(cx * cx + cy * cy), 1e-6)
        bearing[t] = math.atan2(cy, cx)
        for k in range(offsets[t], offsets[t + 1]):
            extent[t] = max(extent[t], abs(_wrapped(theta[k] - bearing[t])))
    half = CUTOUT_BINS // 2
    profile = np.empty(CUTOUT_BINS, np.float64)
    row = np.empty(CUTOUT_BINS, np.float64)
    starts = _scan_starts(scan_index)
    for g in range(starts.size - 1):
        first = starts[g]
        last = starts[g + 1] - 1
        for s in range(first, last + 1):
            r = radius[s]
            centre = bearing[s]
            # the window's half-angle, never past a right angle (a 360-degree scan's back)
            reach = min(CUTOUT_HALF_WIDTH_M / r, 0.5 * math.pi)
            profile[:] = CUTOUT_DEPTH_M
            for t in range(first, last + 1):
                if abs(_wrapped(bearing[t] - centre)) - extent[t] > reach:
                    continue  # no point of it in the window
                _cutout_segment(profile, theta, rho, offsets[t], offsets[t + 1], centre, r, reach)
            for k in range(half):
                left = profile[half - 1 - k]
                right = profile[half + k]
                row[k] = min(left, right)
                row[half + k] = max(left, right)
            for j in range(columns.size):
                out[s, j] = row[columns[j]]
    return out
