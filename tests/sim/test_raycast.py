from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.typing import NDArray

from legdet.sensors.laser import SENSORS, sensor
from legdet.sim.raycast import cast_rays, cast_scan
from legdet.sim.world import ObjectClass, World

NO_LINES = np.zeros((0, 4))
NO_CIRCLES = np.zeros((0, 3))


def _brute_force(
    ox: float,
    oy: float,
    angles: NDArray[np.float64],
    circles: NDArray[np.float64],
    lines: NDArray[np.float64],
    max_range: float,
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Every ray against every primitive, in plain numpy; the nearest hit wins."""
    dx, dy = np.cos(angles)[:, None], np.sin(angles)[:, None]
    fx, fy = ox - circles[:, 0], oy - circles[:, 1]
    b = fx * dx + fy * dy
    c = fx**2 + fy**2 - circles[:, 2] ** 2
    disc = b * b - c
    with np.errstate(invalid="ignore"):
        t_circle = -b - np.sqrt(disc)
    t_circle = np.where((disc >= 0.0) & (c > 0.0) & (t_circle > 0.0), t_circle, np.inf)
    ex, ey = lines[:, 2] - lines[:, 0], lines[:, 3] - lines[:, 1]
    wx, wy = lines[:, 0] - ox, lines[:, 1] - oy
    denom = dx * ey - dy * ex
    with np.errstate(divide="ignore", invalid="ignore"):
        t_line = (wx * ey - wy * ex) / denom
        u = (wx * dy - wy * dx) / denom
    t_line = np.where((denom != 0.0) & (t_line > 0.0) & (u >= 0.0) & (u <= 1.0), t_line, np.inf)
    t = np.hstack([t_circle, t_line])
    best = np.argmin(t, axis=1) if t.shape[1] else np.zeros(angles.size, np.int64)
    dist = t[np.arange(angles.size), best] if t.shape[1] else np.full(angles.size, np.inf)
    hit = np.where(dist < max_range, best, -1)
    return np.where(dist < max_range, dist, np.inf), hit


def _angles(name: str, yaw: float = 0.0) -> NDArray[np.float64]:
    spec = sensor(name)
    return yaw + spec.angle_min + spec.angle_increment * np.arange(spec.n_beams, dtype=np.float64)


# --- analytic answers -------------------------------------------------------------------------


def test_ray_against_a_circle() -> None:
    d, r = 3.0, 0.5
    angles = np.linspace(-0.2, 0.2, 41)
    dist, hit = cast_rays(0.0, 0.0, angles, np.array([[d, 0.0, r]]), NO_LINES, 30.0)
    inside = np.abs(np.sin(angles)) * d < r
    expected = d * np.cos(angles) - np.sqrt(np.maximum(r * r - (d * np.sin(angles)) ** 2, 0.0))
    np.testing.assert_allclose(dist[inside], expected[inside], rtol=1e-12)
    assert dist[20] == pytest.approx(d - r)
    assert (hit[inside] == 0).all()
    assert np.isinf(dist[~inside]).all()
    assert (hit[~inside] == -1).all()


def test_ray_against_a_wall_at_a_known_angle() -> None:
    angles = np.radians(np.arange(-60.0, 61.0, 5.0))
    wall = np.array([[4.0, -10.0, 4.0, 10.0]])
    dist, hit = cast_rays(0.0, 0.0, angles, NO_CIRCLES, wall, 30.0)
    np.testing.assert_allclose(dist, 4.0 / np.cos(angles), rtol=1e-12)
    assert (hit == 0).all()


def test_ray_against_a_slanted_wall() -> None:
    # The wall y = x - 2 (through (2, 0) at 45 degrees); the beam at angle a meets it at
    # t = 2 sin(45) / sin(45 - a).
    angles = np.radians([-30.0, -10.0, 10.0, 30.0])
    wall = np.array([[-8.0, -10.0, 12.0, 10.0]])
    dist, _ = cast_rays(0.0, 0.0, angles, NO_CIRCLES, wall, 100.0)
    expected = 2.0 * math.sin(math.pi / 4.0) / np.sin(math.pi / 4.0 - angles)
    np.testing.assert_allclose(dist, expected, rtol=1e-12)


def test_nearest_hit_wins() -> None:
    circles = np.array([[5.0, 0.0, 0.3], [2.0, 0.0, 0.2]])
    wall = np.array([[8.0, -5.0, 8.0, 5.0]])
    dist, hit = cast_rays(0.0, 0.0, np.array([0.0, 0.5]), circles, wall, 30.0)
    assert dist[0] == pytest.approx(1.8)
    assert hit[0] == 1
    assert dist[1] == pytest.approx(8.0 / math.cos(0.5))
    assert hit[1] == 2  # lines come after the circles


def test_wall_in_front_of_a_circle_wins() -> None:
    circles = np.array([[5.0, 0.0, 0.3]])
    wall = np.array([[3.0, -5.0, 3.0, 5.0]])
    dist, hit = cast_rays(0.0, 0.0, np.array([0.0]), circles, wall, 30.0)
    assert (dist[0], hit[0]) == (pytest.approx(3.0), 1)


def test_hits_beyond_max_range_are_no_hits() -> None:
    dist, hit = cast_rays(
        0.0, 0.0, np.array([0.0, 0.1]), np.array([[10.0, 0.0, 1.0]]), NO_LINES, 8.0
    )
    assert np.isinf(dist).all()
    assert (hit == -1).all()


def test_a_sensor_inside_a_circle_does_not_see_it() -> None:
    dist, hit = cast_rays(
        0.0, 0.0, np.array([0.0, 1.0]), np.array([[0.1, 0.0, 0.5]]), NO_LINES, 8.0
    )
    assert np.isinf(dist).all()
    assert (hit == -1).all()


def test_a_circle_behind_the_sensor_is_not_hit() -> None:
    dist, _ = cast_rays(0.0, 0.0, np.array([0.0]), np.array([[-3.0, 0.0, 0.5]]), NO_LINES, 8.0)
    assert np.isinf(dist[0])


def test_cast_scan_applies_the_pose_and_names_what_was_hit() -> None:
    world = World.merge(
        [
            World.circle(1.0, 3.0, 0.25, object_id=7, kind=ObjectClass.LEG),
            World.polyline([[-5.0, 6.0], [5.0, 6.0]], object_id=2, kind=ObjectClass.WALL),
        ]
    )
    # The sensor at (1, 1) looks along +y: beam 0 hits the leg, beam 1 (30 degrees left) the
    # wall, beam 6 (backwards) nothing.
    angles = np.radians(np.arange(0.0, 360.0, 30.0))
    dist, ids, classes = cast_scan(world, (1.0, 1.0, math.pi / 2.0), angles, 20.0)
    assert dist[0] == pytest.approx(1.75)
    assert dist[1] == pytest.approx(5.0 / math.cos(math.radians(30.0)))
    assert np.isinf(dist[6])
    assert [ids[0], ids[1], ids[6]] == [7, 2, -1]
    assert [classes[0], classes[1], classes[6]] == [ObjectClass.LEG, ObjectClass.WALL, 0]


# --- against brute force ----------------------------------------------------------------------


def _random_world(rng: np.random.Generator) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    n_c, n_l = rng.integers(0, 12), rng.integers(0, 8)
    centres = rng.uniform(-6.0, 6.0, (n_c, 2))
    circles = np.column_stack([centres, rng.uniform(0.02, 1.5, n_c)])
    starts = rng.uniform(-8.0, 8.0, (n_l, 2))
    ends = starts + rng.normal(0.0, 3.0, (n_l, 2))
    return circles, np.hstack([starts, ends])


@pytest.mark.parametrize("name", sorted(SENSORS))
def test_cast_rays_equals_brute_force(name: str) -> None:
    rng = np.random.default_rng(sum(map(ord, name)))
    max_range = sensor(name).range_max
    for trial in range(40):
        circles, lines = _random_world(rng)
        ox, oy = rng.uniform(-1.0, 1.0, 2)
        angles = _angles(name, yaw=rng.uniform(-math.pi, math.pi))
        if trial % 2:
            angles = angles[::-1].copy()  # a sensor turning clockwise
        dist, hit = cast_rays(ox, oy, angles, circles, lines, max_range)
        expected_dist, expected_hit = _brute_force(ox, oy, angles, circles, lines, max_range)
        np.testing.assert_array_equal(hit, expected_hit, err_msg=f"{name} trial {trial}")
        np.testing.assert_allclose(dist, expected_dist, rtol=1e-9, err_msg=f"{name} trial {trial}")


def test_big_circle_across_the_blind_zone_of_a_270_degree_scan() -> None:
    # A circle of radius 0.9 m centred 1 m behind a UTM-30LX spans bearings 116..244 degrees, so
    # both ends of the 270-degree scan (-135..-116 and 116..135 degrees) see it.
    angles = _angles("hokuyo_utm30lx")
    circles = np.array([[-1.0, 0.0, 0.9]])
    dist, hit = cast_rays(0.0, 0.0, angles, circles, NO_LINES, 30.0)
    expected_dist, expected_hit = _brute_force(0.0, 0.0, angles, circles, NO_LINES, 30.0)
    assert (expected_hit[:10] == 0).all()
    assert (expected_hit[-10:] == 0).all()
    np.testing.assert_array_equal(hit, expected_hit)
    np.testing.assert_allclose(dist, expected_dist, rtol=1e-9)
