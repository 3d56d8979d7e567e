from __future__ import annotations

import math
from collections.abc import Callable

import circle_fit
import numpy as np
import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray

from legdet.features.geometry import (
    RADIUS_CAP_M,
    chord_extents,
    fit_circle_kasa,
    fit_circle_taubin,
    inscribed_angles,
    line_residual,
    polygon_area,
    polyline_length,
)

Points = tuple[NDArray[np.float64], NDArray[np.float64]]
Fit = Callable[[NDArray[np.float64], NDArray[np.float64]], tuple[float, float, float, float]]

FITS: list[Fit] = [fit_circle_taubin, fit_circle_kasa]


def _arc(
    cx: float,
    cy: float,
    radius: float,
    start: float,
    span: float,
    n: int,
    *,
    clockwise: bool = False,
) -> Points:
    t = start + (-1.0 if clockwise else 1.0) * np.linspace(0.0, span, n)
    return cx + radius * np.cos(t), cy + radius * np.sin(t)


@st.composite
def arcs(draw: st.DrawFn, max_span_deg: float = 350.0) -> tuple[Points, float, float, float, float]:
    """Noise-free arc points with their centre, radius and span (rad)."""
    cx = draw(st.floats(-10.0, 10.0))
    cy = draw(st.floats(-10.0, 10.0))
    radius = draw(st.floats(0.02, 5.0))
    span = math.radians(draw(st.floats(20.0, max_span_deg)))
    start = draw(st.floats(0.0, 2.0 * math.pi))
    n = draw(st.integers(5, 60))
    clockwise = draw(st.booleans())
    return _arc(cx, cy, radius, start, span, n, clockwise=clockwise), cx, cy, radius, span


@st.composite
def noisy_arcs(draw: st.DrawFn, max_noise: float = 0.05, max_span_deg: float = 350.0) -> Points:
    """Arc points with Gaussian noise of up to ``max_noise`` times the radius."""
    (x, y), _, _, radius, _ = draw(arcs(max_span_deg))
    seed = draw(st.integers(0, 2**32 - 1))
    noise = draw(st.floats(0.001, max_noise)) * radius
    rng = np.random.default_rng(seed)
    return x + rng.normal(0.0, noise, x.size), y + rng.normal(0.0, noise, y.size)


def _rigid(
    x: NDArray[np.float64], y: NDArray[np.float64], angle: float, dx: float, dy: float
) -> Points:
    c, s = math.cos(angle), math.sin(angle)
    return c * x - s * y + dx, s * x + c * y + dy


# --- circle fits on exact arcs ----------------------------------------------------------------


@settings(max_examples=200, deadline=None)
@given(arcs())
def test_taubin_is_exact_on_noise_free_arcs(arc: tuple[Points, float, float, float, float]) -> None:
    (x, y), cx, cy, radius, _ = arc
    fx, fy, fr, mse = fit_circle_taubin(x, y)
    assert fr == pytest.approx(radius, rel=1e-6)
    assert math.hypot(fx - cx, fy - cy) <= 1e-6 * radius
    assert 0.0 <= mse <= (1e-6 * radius) ** 2


@settings(max_examples=200, deadline=None)
@given(arcs())
def test_kasa_is_exact_on_noise_free_arcs(arc: tuple[Points, float, float, float, float]) -> None:
    (x, y), cx, cy, radius, _ = arc
    fx, fy, fr, mse = fit_circle_kasa(x, y)
    assert fr == pytest.approx(radius, rel=1e-6)
    assert math.hypot(fx - cx, fy - cy) <= 1e-6 * radius
    assert 0.0 <= mse <= (1e-6 * radius) ** 2


def test_three_points_give_their_circumcircle() -> None:
    x, y = np.array([1.0, 0.0, -1.0]), np.array([0.0, 1.0, 0.0])
    for fit in FITS:
        cx, cy, r, mse = fit(x + 2.0, y - 3.0)
        assert (cx, cy, r) == pytest.approx((2.0, -3.0, 1.0), abs=1e-12)
        assert mse == pytest.approx(0.0, abs=1e-24)


@settings(max_examples=200, deadline=None)
@given(noisy_arcs())
def test_taubin_agrees_with_circle_fit_taubin_svd(points: Points) -> None:
    x, y = points
    xc, yc, rc, _ = circle_fit.taubinSVD(np.column_stack([x, y]))
    assume(rc < 0.9 * RADIUS_CAP_M)
    fx, fy, fr, mse = fit_circle_taubin(x, y)
    assert fr == pytest.approx(rc, rel=1e-6)
    assert math.hypot(fx - xc, fy - yc) <= 1e-6 * rc
    residuals = np.hypot(x - xc, y - yc) - rc
    assert mse == pytest.approx(float(np.mean(residuals**2)), rel=1e-4, abs=1e-15)


@settings(max_examples=100, deadline=None)
@given(noisy_arcs())
def test_fitted_error_is_the_mean_squared_radial_error(points: Points) -> None:
    x, y = points
    for fit in FITS:
        cx, cy, r, mse = fit(x, y)
        assume(r < RADIUS_CAP_M)
        expected = float(np.mean((np.hypot(x - cx, y - cy) - r) ** 2))
        assert mse == pytest.approx(expected, rel=1e-9, abs=1e-18)


# --- polygons ---------------------------------------------------------------------------------


def test_unit_square() -> None:
    x, y = np.array([0.0, 1.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0, 1.0])
    assert polygon_area(x, y) == pytest.approx(1.0)
    assert polygon_area(x[::-1].copy(), y[::-1].copy()) == pytest.approx(1.0)
    assert polyline_length(x, y) == pytest.approx(3.0)
    assert chord_extents(x, y) == pytest.approx((1.0, 1.0))


def test_unit_square_far_from_the_origin() -> None:
    x, y = np.array([0.0, 1.0, 1.0, 0.0]) + 1e4, np.array([0.0, 0.0, 1.0, 1.0]) - 1e4
    assert polygon_area(x, y) == pytest.approx(1.0, rel=1e-12)


def test_right_triangle() -> None:
    x, y = np.array([0.0, 3.0, 0.0]), np.array([0.0, 0.0, 4.0])
    assert polygon_area(x, y) == pytest.approx(6.0)
    assert polyline_length(x, y) == pytest.approx(8.0)  # 3 + 5, open
    assert polyline_length(x, y) + math.hypot(x[-1] - x[0], y[-1] - y[0]) == pytest.approx(12.0)


@pytest.mark.parametrize("n", [3, 4, 5, 6, 12, 50])
def test_regular_polygon(n: int) -> None:
    radius = 1.7
    x, y = _arc(0.3, -0.2, radius, 0.4, 2.0 * math.pi * (n - 1) / n, n)
    side = 2.0 * radius * math.sin(math.pi / n)
    assert polygon_area(x, y) == pytest.approx(0.5 * n * radius**2 * math.sin(2.0 * math.pi / n))
    assert polyline_length(x, y) == pytest.approx((n - 1) * side)
    closing = math.hypot(x[-1] - x[0], y[-1] - y[0])
    assert polyline_length(x, y) + closing == pytest.approx(n * side)


def test_fewer_than_three_points_have_no_area() -> None:
    assert polygon_area(np.array([0.0, 1.0]), np.array([0.0, 1.0])) == 0.0
    assert polygon_area(np.array([2.0]), np.array([5.0])) == 0.0
    assert polyline_length(np.array([2.0]), np.array([5.0])) == 0.0


def test_chord_extents_of_an_arc() -> None:
    # A semicircle of radius 1: 2 m along its chord and 1 m across it.
    x, y = _arc(0.0, 0.0, 1.0, 0.0, math.pi, 181)
    along, across = chord_extents(x, y)
    assert along == pytest.approx(2.0)
    assert across == pytest.approx(1.0, rel=1e-6)


def test_chord_extents_with_coincident_ends_use_the_line_of_sight() -> None:
    x, y = np.array([3.0, 3.0, 3.2, 3.0]), np.array([0.0, 0.5, 0.2, 0.0])
    along, across = chord_extents(x, y)
    # The centroid is at (3.05, 0.175); the chord direction is perpendicular to it.
    u = np.array([-0.175, 3.05]) / math.hypot(0.175, 3.05)
    proj_along = x * u[0] + y * u[1]
    proj_across = -x * u[1] + y * u[0]
    assert along == pytest.approx(float(np.ptp(proj_along)))
    assert across == pytest.approx(float(np.ptp(proj_across)))


# --- rotation and translation invariance ------------------------------------------------------


@settings(max_examples=150, deadline=None)
@given(
    noisy_arcs(max_noise=0.01, max_span_deg=300.0),
    st.floats(-math.pi, math.pi),
    st.floats(-20.0, 20.0),
    st.floats(-20.0, 20.0),
)
def test_measures_are_invariant_under_rigid_motion(
    points: Points, angle: float, dx: float, dy: float
) -> None:
    x, y = points
    u, v = _rigid(x, y, angle, dx, dy)
    _, _, r0, e0 = fit_circle_taubin(x, y)
    assume(abs(r0 - RADIUS_CAP_M) > 0.5)
    _, _, r1, e1 = fit_circle_taubin(u, v)
    scale = float(np.ptp(x) + np.ptp(y))
    assert r1 == pytest.approx(r0, rel=1e-6)
    assert e1 == pytest.approx(e0, rel=1e-4, abs=1e-12 * scale**2)
    _, _, k0, ke0 = fit_circle_kasa(x, y)
    assume(abs(k0 - RADIUS_CAP_M) > 0.5)
    _, _, k1, ke1 = fit_circle_kasa(u, v)
    assert k1 == pytest.approx(k0, rel=1e-6)
    assert ke1 == pytest.approx(ke0, rel=1e-4, abs=1e-12 * scale**2)
    tol = 1e-9 * max(scale, 1.0)
    assert polygon_area(u, v) == pytest.approx(polygon_area(x, y), rel=1e-7, abs=tol * scale)
    assert polyline_length(u, v) == pytest.approx(polyline_length(x, y), rel=1e-9, abs=tol)
    chord0 = math.hypot(x[-1] - x[0], y[-1] - y[0])
    chord1 = math.hypot(u[-1] - u[0], v[-1] - v[0])
    assert chord1 == pytest.approx(chord0, rel=1e-9, abs=tol)
    assert chord_extents(u, v) == pytest.approx(chord_extents(x, y), rel=1e-7, abs=tol)
    assert inscribed_angles(u, v) == pytest.approx(inscribed_angles(x, y), rel=1e-7, abs=1e-7)
    assert line_residual(u, v) == pytest.approx(line_residual(x, y), rel=1e-6, abs=1e-12 * scale**2)


# --- degenerate input -------------------------------------------------------------------------


@pytest.mark.parametrize("fit", FITS)
def test_one_point_has_radius_zero(fit: Fit) -> None:
    cx, cy, r, mse = fit(np.array([1.5]), np.array([-2.0]))
    assert (cx, cy, r, mse) == (1.5, -2.0, 0.0, 0.0)


@pytest.mark.parametrize("fit", FITS)
def test_two_points_have_half_their_distance_as_radius(fit: Fit) -> None:
    cx, cy, r, mse = fit(np.array([1.0, 4.0]), np.array([1.0, 5.0]))
    assert (cx, cy, r, mse) == pytest.approx((2.5, 3.0, 2.5, 0.0))


@pytest.mark.parametrize("fit", FITS)
@settings(max_examples=100, deadline=None)
@given(
    n=st.integers(3, 40),
    x0=st.floats(-20.0, 20.0),
    y0=st.floats(-20.0, 20.0),
    heading=st.floats(-math.pi, math.pi),
    length=st.floats(0.01, 10.0),
)
def test_collinear_points_get_the_capped_radius(
    fit: Fit, n: int, x0: float, y0: float, heading: float, length: float
) -> None:
    t = np.linspace(0.0, length, n)
    x, y = x0 + t * math.cos(heading), y0 + t * math.sin(heading)
    cx, cy, r, mse = fit(x, y)
    assert r == RADIUS_CAP_M
    assert mse == line_residual(x, y)
    assert mse == pytest.approx(0.0, abs=1e-20 + 1e-15 * length**2)
    # The centre lies one cap away from the centroid, across the line.
    assert math.hypot(cx - x.mean(), cy - y.mean()) == pytest.approx(RADIUS_CAP_M)
    normal = (cx - x.mean()) * math.cos(heading) + (cy - y.mean()) * math.sin(heading)
    assert normal == pytest.approx(0.0, abs=1e-6)


@pytest.mark.parametrize("fit", FITS)
@settings(max_examples=50, deadline=None)
@given(radius=st.floats(20.0, 1e5), span_m=st.floats(0.2, 3.0), n=st.integers(3, 40))
def test_radius_beyond_the_cap_is_capped(fit: Fit, radius: float, span_m: float, n: int) -> None:
    x, y = _arc(
        1.0, 2.0 - radius, radius, math.pi / 2.0 - 0.5 * span_m / radius, span_m / radius, n
    )
    _, _, r, mse = fit(x, y)
    assert r == RADIUS_CAP_M
    assert mse == line_residual(x, y)
    assert math.isfinite(mse)


@pytest.mark.parametrize("fit", FITS)
@settings(max_examples=100, deadline=None)
@given(n=st.integers(1, 30), x0=st.floats(-50.0, 50.0), y0=st.floats(-50.0, 50.0))
@example(n=3, x0=0.1, y0=0.0)
def test_identical_points_are_one_point(fit: Fit, n: int, x0: float, y0: float) -> None:
    x, y = np.full(n, x0), np.full(n, y0)
    cx, cy, r, mse = fit(x, y)
    assert (r, mse) == (0.0, 0.0)
    assert (cx, cy) == pytest.approx((x0, y0), abs=1e-12)


def test_line_residual_of_known_points() -> None:
    x, y = np.array([0.0, 1.0, 2.0, 3.0]), np.array([0.1, -0.1, 0.1, -0.1])
    # The best line is nearly y = const; the exact value is the smaller covariance eigenvalue.
    cov = np.cov(np.vstack([x, y]), bias=True)
    assert line_residual(x, y) == pytest.approx(float(np.linalg.eigvalsh(cov)[0]))
    assert line_residual(np.array([5.0]), np.array([1.0])) == 0.0


# --- inscribed angles -------------------------------------------------------------------------


def test_semicircle_bulging_towards_the_sensor_has_right_inscribed_angles() -> None:
    x, y = _arc(2.0, 0.0, 0.5, math.pi * 1.5, math.pi, 9, clockwise=True)
    mean, std = inscribed_angles(x, y)
    assert mean == pytest.approx(math.pi / 2.0, abs=1e-12)
    assert std == pytest.approx(0.0, abs=1e-7)


def test_straight_line_has_inscribed_angle_pi() -> None:
    x, y = np.linspace(1.0, 2.0, 7), np.linspace(-1.0, 3.0, 7)
    mean, std = inscribed_angles(x, y)
    assert mean == pytest.approx(math.pi, abs=1e-12)
    assert std == pytest.approx(0.0, abs=1e-7)


def test_concave_arc_has_inscribed_angles_above_pi() -> None:
    # Counter-clockwise about its centre: a hollow seen from inside.
    x, y = _arc(0.0, 0.0, 3.0, -0.5, 1.0, 11)
    mean, _ = inscribed_angles(x, y)
    assert mean == pytest.approx(math.pi + 0.5, abs=1e-9)
    assert mean > math.pi


@settings(max_examples=100, deadline=None)
@given(arcs())
def test_inscribed_angle_on_an_arc_is_constant(
    arc: tuple[Points, float, float, float, float],
) -> None:
    (x, y), _, _, _, span = arc
    mean, std = inscribed_angles(x, y)
    # Inscribed angle theorem: pi - span / 2 for a clockwise arc, pi + span / 2 counter-clockwise.
    cross = (x[1] - x[0]) * (y[2] - y[1]) - (y[1] - y[0]) * (x[2] - x[1])
    expected = math.pi + span / 2.0 if cross > 0 else math.pi - span / 2.0
    assert mean == pytest.approx(expected, abs=1e-7)
    assert std == pytest.approx(0.0, abs=1e-6)


@pytest.mark.parametrize("n", [1, 2])
def test_inscribed_angles_without_interior_points(n: int) -> None:
    assert inscribed_angles(np.arange(float(n)), np.zeros(n)) == (math.pi, 0.0)


def test_inscribed_angle_std_with_one_interior_point_is_zero() -> None:
    mean, std = inscribed_angles(np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0]))
    assert mean == pytest.approx(math.pi / 2.0)
    assert std == 0.0
