"""Pure geometry of point sets, compiled: circle fits, polygon measures, angles.

Each function works on one ordered point set (the points of one segment, in scan order). The
batched kernels in :mod:`legdet.features.kernels` call them for every segment.

Degenerate input has documented finite values, never NaN:

* a circle fit of fewer than 3 points, or of points that are (nearly) collinear, or whose fitted
  radius exceeds :data:`RADIUS_CAP_M`, returns the cap as radius (a straight line is a circle of
  infinite radius) and, as error, the residual of the best straight line through the points;
  one point (or points that all coincide) has radius 0 and error 0, and two points a radius of
  half their distance and error 0;
* angles at coincident points are 0 (``atan2(0, 0)``).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from legdet.jit import compiled

__all__ = [
    "RADIUS_CAP_M",
    "chord_extents",
    "fit_circle_kasa",
    "fit_circle_taubin",
    "inscribed_angles",
    "line_residual",
    "mean_point",
    "polygon_area",
    "polyline_length",
]

RADIUS_CAP_M = 10.0
"""Radius given to straight or nearly straight point sets by the circle fits (m)."""


@compiled
def mean_point(x: NDArray[np.float64], y: NDArray[np.float64]) -> tuple[float, float]:
    """Mean of the points (m): the centroid of a segment.

    Args:
        x: x of the points (m), shape (n,), n >= 1.
        y: y of the points (m), shape (n,).

    Returns:
        ``(mean x, mean y)``.
    """
    mx = 0.0
    my = 0.0
    for i in range(x.size):
        mx += x[i]
        my += y[i]
    return mx / x.size, my / x.size


@compiled
def _moments(
    x: NDArray[np.float64], y: NDArray[np.float64]
) -> tuple[float, float, float, float, float]:
    """Mean and second central moments (means, not sums): mx, my, Mxx, Myy, Mxy."""
    n = x.size
    mx, my = mean_point(x, y)
    mxx = 0.0
    myy = 0.0
    mxy = 0.0
    for i in range(n):
        u = x[i] - mx
        v = y[i] - my
        mxx += u * u
        myy += v * v
        mxy += u * v
    return mx, my, mxx / n, myy / n, mxy / n


@compiled
def _is_point(spread: float, mx: float, my: float) -> bool:
    """Whether points with this mean squared distance to their mean ``(mx, my)`` all coincide.

    Centring points that are all equal leaves rounding noise of about (1e-16 |mean|)^2, so the
    test is relative to the mean's size (and absolute below 1e-15 m).
    """
    return spread <= 1e-24 * (mx * mx + my * my) + 1e-30


@compiled
def line_residual(x: NDArray[np.float64], y: NDArray[np.float64]) -> float:
    """Mean squared orthogonal distance of the points to their best straight line (m^2).

    Args:
        x: x of the points (m), shape (n,), n >= 1.
        y: y of the points (m), shape (n,).

    Returns:
        The smallest eigenvalue of the points' covariance matrix (population form).
    """
    _, _, mxx, myy, mxy = _moments(x, y)
    half = 0.5 * (mxx - myy)
    return max(0.0, 0.5 * (mxx + myy) - math.sqrt(half * half + mxy * mxy))


@compiled
def _circle_error(
    x: NDArray[np.float64], y: NDArray[np.float64], cx: float, cy: float, r: float
) -> float:
    total = 0.0
    for i in range(x.size):
        d = math.sqrt((x[i] - cx) ** 2 + (y[i] - cy) ** 2) - r
        total += d * d
    return total / x.size


@compiled
def _degenerate_circle(
    x: NDArray[np.float64], y: NDArray[np.float64]
) -> tuple[float, float, float, float]:
    """Documented answer of the circle fits for sets too small or too straight to fit."""
    n = x.size
    if n == 1:
        return x[0], y[0], 0.0, 0.0
    if n == 2:
        half = 0.5 * math.sqrt((x[1] - x[0]) ** 2 + (y[1] - y[0]) ** 2)
        return 0.5 * (x[0] + x[1]), 0.5 * (y[0] + y[1]), half, 0.0
    mx, my, mxx, myy, mxy = _moments(x, y)
    # Centre: one cap away from the centroid, along the line's normal (the smaller eigenvector).
    half = 0.5 * (mxx - myy)
    lam_min = 0.5 * (mxx + myy) - math.sqrt(half * half + mxy * mxy)
    nx = mxy
    ny = lam_min - mxx
    norm = math.sqrt(nx * nx + ny * ny)
    if norm == 0.0:
        nx, ny, norm = (0.0, 1.0, 1.0) if mxx >= myy else (1.0, 0.0, 1.0)
    return (
        mx + RADIUS_CAP_M * nx / norm,
        my + RADIUS_CAP_M * ny / norm,
        RADIUS_CAP_M,
        max(0.0, lam_min),
    )


@compiled
def fit_circle_taubin(
    x: NDArray[np.float64], y: NDArray[np.float64]
) -> tuple[float, float, float, float]:
    """Fit a circle to points with Taubin's algebraic method (G. Taubin 1991).

    Newton's method on the characteristic polynomial, as in N. Chernov's reference implementation
    ("Circular and linear regression", 2010); exact on noise-free arcs.

    Args:
        x: x of the points (m), shape (n,), n >= 1.
        y: y of the points (m), shape (n,).

    Returns:
        Centre x, centre y, radius (m) and the mean squared radial error of the points (m^2).
        Degenerate sets get the values of the module docstring.
    """
    n = x.size
    if n < 3:
        return _degenerate_circle(x, y)
    mx, my = mean_point(x, y)
    mxx = 0.0
    myy = 0.0
    mxy = 0.0
    mxz = 0.0
    myz = 0.0
    mzz = 0.0
    for i in range(n):
        u = x[i] - mx
        v = y[i] - my
        z = u * u + v * v
        mxx += u * u
        myy += v * v
        mxy += u * v
        mxz += u * z
        myz += v * z
        mzz += z * z
    mxx /= n
    myy /= n
    mxy /= n
    mxz /= n
    myz /= n
    mzz /= n
    mz = mxx + myy
    if _is_point(mz, mx, my):
        return mx, my, 0.0, 0.0
    cov_xy = mxx * myy - mxy * mxy
    var_z = mzz - mz * mz
    a3 = 4.0 * mz
    a2 = -3.0 * mz * mz - mzz
    a1 = var_z * mz + 4.0 * cov_xy * mz - mxz * mxz - myz * myz
    a0 = mxz * (mxz * myy - myz * mxy) + myz * (myz * mxx - mxz * mxy) - var_z * cov_xy
    xnew = 0.0
    ynew = 1e20
    for _ in range(50):
        yold = ynew
        ynew = a0 + xnew * (a1 + xnew * (a2 + xnew * a3))
        if abs(ynew) > abs(yold):
            xnew = 0.0
            break
        dy = a1 + xnew * (2.0 * a2 + 3.0 * xnew * a3)
        if dy == 0.0:
            break
        xold = xnew
        xnew = xold - ynew / dy
        if xnew != 0.0 and abs((xnew - xold) / xnew) < 1e-12:
            break
    xnew = max(xnew, 0.0)
    det = xnew * xnew - xnew * mz + cov_xy
    # Collinear points make det vanish against the scale of the set (mz^2).
    if abs(det) <= 1e-12 * mz * mz:
        return _degenerate_circle(x, y)
    ux = (mxz * (myy - xnew) - myz * mxy) / (2.0 * det)
    uy = (myz * (mxx - xnew) - mxz * mxy) / (2.0 * det)
    r = math.sqrt(ux * ux + uy * uy + mz)
    if not r <= RADIUS_CAP_M:
        return _degenerate_circle(x, y)
    cx = ux + mx
    cy = uy + my
    return cx, cy, r, _circle_error(x, y, cx, cy, r)


@compiled
def fit_circle_kasa(
    x: NDArray[np.float64], y: NDArray[np.float64]
) -> tuple[float, float, float, float]:
    """Fit a circle by plain algebraic least squares (Kasa 1976), as Leigh et al. 2015 do.

    Minimises the sum of ``(x^2 + y^2 - 2 a x - 2 b y + c)^2``, solved in closed form on centred
    points.

    Args:
        x: x of the points (m), shape (n,), n >= 1.
        y: y of the points (m), shape (n,).

    Returns:
        Centre x, centre y, radius (m) and the mean squared radial error (m^2); degenerate sets
        as in the module docstring.
    """
    n = x.size
    if n < 3:
        return _degenerate_circle(x, y)
    mx, my, suu, svv, suv = _moments(x, y)
    suuu = 0.0
    svvv = 0.0
    suvv = 0.0
    svuu = 0.0
    for i in range(n):
        u = x[i] - mx
        v = y[i] - my
        suuu += u * u * u
        svvv += v * v * v
        suvv += u * v * v
        svuu += v * u * u
    suuu /= n
    svvv /= n
    suvv /= n
    svuu /= n
    det = suu * svv - suv * suv
    scale = (suu + svv) ** 2
    if _is_point(suu + svv, mx, my):
        return mx, my, 0.0, 0.0
    if abs(det) <= 1e-12 * scale:
        return _degenerate_circle(x, y)
    bu = 0.5 * (suuu + suvv)
    bv = 0.5 * (svvv + svuu)
    ua = (bu * svv - bv * suv) / det
    va = (bv * suu - bu * suv) / det
    r = math.sqrt(ua * ua + va * va + suu + svv)
    if not r <= RADIUS_CAP_M:
        return _degenerate_circle(x, y)
    cx = ua + mx
    cy = va + my
    return cx, cy, r, _circle_error(x, y, cx, cy, r)


@compiled
def polyline_length(x: NDArray[np.float64], y: NDArray[np.float64]) -> float:
    """Length of the open polyline through the points in order (m).

    Args:
        x: x of the points (m), shape (n,).
        y: y of the points (m), shape (n,).

    Returns:
        Sum of the distances between consecutive points; 0 for one point.
    """
    total = 0.0
    for i in range(1, x.size):
        total += math.sqrt((x[i] - x[i - 1]) ** 2 + (y[i] - y[i - 1]) ** 2)
    return total


@compiled
def boundary_steps(x: NDArray[np.float64], y: NDArray[np.float64]) -> tuple[float, float]:
    """Total length and sample standard deviation of the steps between consecutive points (m).

    Args:
        x: x of the points (m), shape (n,).
        y: y of the points (m), shape (n,).

    Returns:
        ``(length, regularity)``: the polyline's length (0 for one point) and the standard
        deviation of its steps (0 with fewer than two steps).
    """
    step_sum = 0.0
    step_sq = 0.0
    for i in range(1, x.size):
        step = math.sqrt((x[i] - x[i - 1]) ** 2 + (y[i] - y[i - 1]) ** 2)
        step_sum += step
        step_sq += step * step
    n_steps = x.size - 1
    if n_steps < 2:
        return step_sum, 0.0
    return step_sum, math.sqrt(max(step_sq - step_sum * step_sum / n_steps, 0.0) / (n_steps - 1))


@compiled
def polygon_area(x: NDArray[np.float64], y: NDArray[np.float64]) -> float:
    """Area of the closed polygon through the points in order, by the shoelace formula (m^2).

    Computed relative to the first vertex, for precision far from the sensor.

    Args:
        x: x of the vertices (m), shape (n,).
        y: y of the vertices (m), shape (n,).

    Returns:
        The absolute area; 0 for fewer than 3 points.
    """
    n = x.size
    if n < 3:
        return 0.0
    # Relative to the first vertex (the area does not depend on the origin).
    ox = x[0]
    oy = y[0]
    twice = 0.0
    for i in range(1, n - 1):
        twice += (x[i] - ox) * (y[i + 1] - oy) - (x[i + 1] - ox) * (y[i] - oy)
    return 0.5 * abs(twice)


@compiled
def chord_extents(x: NDArray[np.float64], y: NDArray[np.float64]) -> tuple[float, float]:
    """Extent of the points along and across their chord, the line from first to last point (m).

    When first and last point coincide, the chord direction is taken perpendicular to the line of
    sight to the centroid (the direction a chord of a seen object has).

    Args:
        x: x of the points (m), shape (n,).
        y: y of the points (m), shape (n,).

    Returns:
        ``(along, across)``: the spread of the projections onto the chord direction and onto its
        normal.
    """
    n = x.size
    dx = x[n - 1] - x[0]
    dy = y[n - 1] - y[0]
    norm = math.sqrt(dx * dx + dy * dy)
    if norm <= 1e-12:
        mx, my, _, _, _ = _moments(x, y)
        dx = -my
        dy = mx
        norm = math.sqrt(dx * dx + dy * dy)
        if norm <= 1e-12:
            dx, dy, norm = 1.0, 0.0, 1.0
    ux = dx / norm
    uy = dy / norm
    lo_a = math.inf
    hi_a = -math.inf
    lo_c = math.inf
    hi_c = -math.inf
    for i in range(n):
        a = x[i] * ux + y[i] * uy
        c = -x[i] * uy + y[i] * ux
        lo_a = min(lo_a, a)
        hi_a = max(hi_a, a)
        lo_c = min(lo_c, c)
        hi_c = max(hi_c, c)
    return hi_a - lo_a, hi_c - lo_c


@compiled
def _angle_at(ax: float, ay: float, bx: float, by: float) -> float:
    """Counter-clockwise angle from vector a to vector b, in [0, 2 pi)."""
    theta = math.atan2(ax * by - ay * bx, ax * bx + ay * by)
    if theta < 0.0:
        theta += 2.0 * math.pi
    return theta


@compiled
def inscribed_angles(x: NDArray[np.float64], y: NDArray[np.float64]) -> tuple[float, float]:
    """Mean and standard deviation of the inscribed angles of the interior points (rad).

    The inscribed angle at interior point ``p_i`` is the counter-clockwise angle from
    ``p_first - p_i`` to ``p_last - p_i`` (Xavier et al. 2005, "inscribed angle variance").
    On a circular arc it is the same at every point (inscribed angle theorem): pi / 2 on a
    semicircle, pi on a straight line, below pi for an arc that bulges towards a sensor scanning
    counter-clockwise (a leg) and above pi for a hollow (a corner seen from inside).

    Args:
        x: x of the points (m), shape (n,), in scan order.
        y: y of the points (m), shape (n,).

    Returns:
        ``(mean, std)``; ``(pi, 0)`` when there is no interior point (n < 3).
    """
    n = x.size
    if n < 3:
        return math.pi, 0.0
    total = 0.0
    total2 = 0.0
    for i in range(1, n - 1):
        theta = _angle_at(x[0] - x[i], y[0] - y[i], x[n - 1] - x[i], y[n - 1] - y[i])
        total += theta
        total2 += theta * theta
    k = n - 2
    mean = min(total / k, 2.0 * math.pi)  # a sum of angles near 2 pi may round above it
    var = total2 / k - mean * mean
    return mean, math.sqrt(max(var, 0.0) * k / (k - 1)) if k > 1 else 0.0
