from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray

from legdet.errors import ScanError
from legdet.sim.people import (
    ANKLE_HEIGHT_M,
    HIP_HEIGHT_RATIO,
    KNEE_HEIGHT_RATIO,
    SEAT_HEIGHT_M,
    Clothing,
    Crowd,
    Legs,
    Pose,
    concat,
    sample_sitting,
    sample_standing,
    sample_walking,
    stride_length_m,
)

FAST = settings(max_examples=25, deadline=None)
angles = st.floats(-math.pi, math.pi)
coords = st.floats(-20.0, 20.0)


def _walker(speed: float, phase0: float = 0.0, width: float = 0.1, length: float = 1e4) -> Crowd:
    """One walker in tight trousers along the x axis from the origin."""
    return Crowd(
        person_id=np.array([3], np.int32),
        pose=np.array([Pose.WALKING], np.int8),
        clothing=np.array([Clothing.TIGHT], np.int8),
        leg_axes=np.array([[0.06, 0.05]]),
        height_m=np.array([1.75]),
        position=np.zeros((1, 2)),
        yaw=np.zeros(1),
        stance_width_m=np.array([width]),
        speed=np.array([speed]),
        path=np.array([[[0.0, 0.0], [length, 0.0]]]),
        phase0=np.array([phase0]),
        sit_offset=np.zeros(1),
    )


def _mixed(seed: int = 0) -> Crowd:
    rng = np.random.default_rng(seed)
    square = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 3.0], [0.0, 3.0]])
    return concat(
        [
            sample_standing(rng, 6, (0.0, 0.0, 5.0, 5.0), first_id=0),
            sample_walking(rng, [square, np.array([[1.0, 1.0], [6.0, 2.0]])], [1.2, 0.7], 10),
            sample_sitting(
                rng, 3, np.array([[0.0, 0.0, 0.0], [2.0, 1.0, 1.5], [1.0, 4.0, -2.0]]), 20
            ),
        ]
    )


def _with_clothing(crowd: Crowd, clothing: Clothing) -> Crowd:
    return dataclasses.replace(crowd, clothing=np.full(crowd.n_people, clothing, np.int8))


def _moved(crowd: Crowd, angle: float, shift: tuple[float, float]) -> Crowd:
    c, s = math.cos(angle), math.sin(angle)
    rot = np.array([[c, -s], [s, c]])

    def move(xy: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray(xy @ rot.T + np.array(shift), np.float64)

    return dataclasses.replace(
        crowd, position=move(crowd.position), path=move(crowd.path), yaw=crowd.yaw + angle
    )


def _inside(
    points: NDArray[np.float64],
    centre: NDArray[np.float64],
    axes: NDArray[np.float64],
    yaw: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Normalised radius (<= 1 inside) of points (..., P, 2) in ellipses centre, axes, yaw."""
    rel = points - centre[..., None, :]
    c, s = np.cos(yaw)[..., None], np.sin(yaw)[..., None]
    along = rel[..., 0] * c + rel[..., 1] * s
    across = -rel[..., 0] * s + rel[..., 1] * c
    return np.asarray((along / axes[..., 0:1]) ** 2 + (across / axes[..., 1:2]) ** 2)


def _boundary(legs: Legs, leg: int, n: int = 101) -> NDArray[np.float64]:
    """Points on the boundary of one leg's ellipse, shape (..., n, 2)."""
    theta = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    a, b = legs.axes[..., leg, 0:1], legs.axes[..., leg, 1:2]
    yaw = legs.yaw[..., leg, None]
    x, y = a * np.cos(theta), b * np.sin(theta)
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([c * x - s * y, s * x + c * y], axis=-1) + legs.centre[..., leg, None, :]


# Shapes and vectorisation


def test_shapes_for_one_time_and_for_many() -> None:
    crowd = _mixed()
    n = crowd.n_people
    times = np.array([0.0, 0.37, 2.5, 11.0])
    one = crowd.legs_at(0.37)
    many = crowd.legs_at(times)
    assert one.centre.shape == one.axes.shape == (n, 2, 2)
    assert one.yaw.shape == one.visible.shape == (n, 2)
    assert many.centre.shape == (4, n, 2, 2)
    assert many.visible.shape == (4, n, 2)
    assert crowd.keypoints_at(1.0).shape == (n, 5, 3)
    assert crowd.keypoints_at(times).shape == (4, n, 5, 3)
    assert crowd.centre_at(1.0).shape == (n, 2)
    assert crowd.heading_at(times).shape == (4, n)
    for i, t in enumerate(times):
        single = crowd.legs_at(float(t))
        np.testing.assert_allclose(many.centre[i], single.centre, atol=1e-12)
        np.testing.assert_allclose(many.axes[i], single.axes, atol=1e-12)
        np.testing.assert_allclose(many.yaw[i], single.yaw, atol=1e-12)
        np.testing.assert_allclose(crowd.keypoints_at(times)[i], crowd.keypoints_at(float(t)))


def test_arrays_are_read_only() -> None:
    crowd = _mixed()
    legs = crowd.legs_at(0.0)
    for arr in (crowd.position, crowd.path, crowd.leg_axes, legs.centre, legs.visible):
        with pytest.raises(ValueError, match="read-only"):
            arr.flat[0] = 1


def test_empty_crowd() -> None:
    empty = concat([])
    assert empty.n_people == 0
    assert empty.legs_at(np.arange(3.0)).centre.shape == (3, 0, 2, 2)
    assert empty.keypoints_at(0.0).shape == (0, 5, 3)
    assert sample_standing(np.random.default_rng(0), 0, (0, 0, 1, 1), 0).n_people == 0


# Walking


@FAST
@given(st.floats(0.3, 2.0), st.floats(0.0, 0.999))
def test_mean_leg_speed_is_walking_speed(speed: float, phase0: float) -> None:
    crowd = _walker(speed, phase0)
    cycle = float(stride_length_m(speed)) / speed
    t = np.linspace(0.0, 60.0 * cycle, 3001)
    legs = crowd.legs_at(t)
    ankles = crowd.keypoints_at(t)[:, 0, 3:5, :2]
    for track in (legs.centre[:, 0], ankles):
        travelled = np.linalg.norm(np.diff(track, axis=0), axis=-1).sum(axis=0)
        np.testing.assert_allclose(travelled / t[-1], speed, rtol=0.02)


@FAST
@given(st.floats(0.3, 2.0), st.floats(0.0, 0.999))
def test_stance_foot_stays_put_and_legs_are_in_antiphase(speed: float, phase0: float) -> None:
    crowd = _walker(speed, phase0)
    stride = float(stride_length_m(speed))
    cycle = stride / speed
    t = np.linspace(0.0, 6.0 * cycle, 6001)
    ankle = crowd.keypoints_at(t)[:, 0, 3:5, :2]
    moving = np.linalg.norm(np.diff(ankle, axis=0), axis=-1) > 1e-12
    # Each foot stands 60 % of the time and at least one is always on the ground.
    np.testing.assert_allclose(1.0 - moving.mean(axis=0), 0.6, atol=0.01)
    assert not np.any(moving.all(axis=1))
    # The right leg does what the left one does half a cycle later, half a stride further on.
    later = crowd.keypoints_at(t + 0.5 * cycle)[:, 0, 3, :2]
    np.testing.assert_allclose(ankle[:, 1, 0], later[:, 0] - 0.5 * stride, atol=1e-9)
    np.testing.assert_allclose(ankle[:, 1, 1], -later[:, 1], atol=1e-12)


@FAST
@given(st.floats(0.3, 2.0), st.floats(0.0, 0.999), st.floats(0.08, 0.15))
def test_footholds_are_one_stride_apart_beside_the_path(
    speed: float, phase0: float, width: float
) -> None:
    crowd = _walker(speed, phase0, width)
    cycle = float(stride_length_m(speed)) / speed
    t = np.linspace(0.0, 8.0 * cycle, 8001)
    ankle = crowd.keypoints_at(t)[:, 0, 3:5, :2]
    still = np.linalg.norm(np.diff(ankle, axis=0), axis=-1) < 1e-12
    for leg, side in ((0, 1.0), (1, -1.0)):
        holds = np.unique(np.round(ankle[:-1, leg][still[:, leg]], 9), axis=0)
        assert holds.shape[0] >= 7
        np.testing.assert_allclose(np.diff(holds[:, 0]), stride_length_m(speed), atol=1e-6)
        np.testing.assert_allclose(holds[:, 1], side * width / 2, atol=1e-9)
    assert float(stride_length_m(1.3)) == pytest.approx(1.4)


@FAST
@given(st.floats(0.3, 2.0))
def test_swing_foot_eases_from_foothold_to_foothold(speed: float) -> None:
    crowd = _walker(speed, phase0=0.0)
    stride = float(stride_length_m(speed))
    cycle = stride / speed
    swing = np.linspace(0.0, 1.0, 21)
    ankle = crowd.keypoints_at((0.6 + 0.4 * swing) * cycle)[:, 0, 3, 0]
    expected = 0.3 * stride + stride * (1.0 - np.cos(np.pi * swing)) / 2.0
    np.testing.assert_allclose(ankle, expected, atol=1e-9)


@FAST
@given(st.floats(0.3, 2.0), st.floats(0.0, 0.999), st.floats(0.0, 30.0))
def test_walking_leg_is_straight_from_ankle_to_hip(speed: float, phase0: float, t: float) -> None:
    crowd = _walker(speed, phase0, width=0.12)
    kp = crowd.keypoints_at(t)[0]
    hip, knees, ankles = kp[0], kp[1:3], kp[3:5]
    joints = np.array([[hip[0], 0.06, hip[2]], [hip[0], -0.06, hip[2]]])
    frac = (knees[:, 2] - ANKLE_HEIGHT_M) / (joints[:, 2] - ANKLE_HEIGHT_M)
    np.testing.assert_allclose(knees, ankles + frac[:, None] * (joints - ankles), atol=1e-12)


@FAST
@given(st.tuples(coords, coords), st.tuples(coords, coords), st.floats(0.5, 2.0))
def test_to_and_fro_walker_turns_left_at_both_ends(
    a: tuple[float, float], b: tuple[float, float], speed: float
) -> None:
    length = math.dist(a, b)
    if length < 0.1:
        return
    crowd = sample_walking(np.random.default_rng(0), [np.array([a, b])], speed, 0)
    lap = 2.0 * length / speed
    heading = crowd.heading_at(np.array([0.25, 0.75, 1.25]) * lap)[:, 0]
    np.testing.assert_allclose(np.diff(heading), np.pi, atol=1e-9)


polygons = st.lists(
    st.tuples(st.floats(-5.0, 5.0), st.floats(-5.0, 5.0)), min_size=2, max_size=6
).filter(
    lambda pts: min(math.dist(p, q) for p, q in zip(pts, pts[1:] + pts[:1], strict=True)) > 0.5
)


@FAST
@given(polygons, st.floats(0.3, 2.0), st.integers(0, 2**32 - 1))
def test_walking_legs_move_continuously(
    vertices: list[tuple[float, float]], speed: float, seed: int
) -> None:
    crowd = sample_walking(np.random.default_rng(seed), [np.array(vertices)], speed, 0)
    crowd = _with_clothing(crowd, Clothing.WIDE)
    dt = 1e-3
    t = np.arange(-1.0, 25.0, dt)
    legs = crowd.legs_at(t)
    jump = np.linalg.norm(np.diff(legs.centre, axis=0), axis=-1).max()
    assert jump <= 8.0 * speed * dt
    assert np.abs(np.diff(legs.yaw, axis=0)).max() <= 0.1
    assert np.abs(np.diff(legs.axes, axis=0)).max() <= 1e-3
    keypoints = crowd.keypoints_at(t)
    assert np.linalg.norm(np.diff(keypoints, axis=0), axis=-1).max() <= 8.0 * speed * dt
    np.testing.assert_allclose(crowd.centre_at(0.0), [vertices[0]], atol=1e-12)


def test_walker_goes_round_its_loop() -> None:
    square = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]])
    crowd = sample_walking(np.random.default_rng(1), [square], 1.0, 0)
    t = np.array([0.0, 1.0, 3.0, 5.0, 7.0, 8.0, 9.0])
    np.testing.assert_allclose(
        crowd.centre_at(t)[:, 0],
        [[0, 0], [1, 0], [2, 1], [1, 2], [0, 1], [0, 0], [1, 0]],
        atol=1e-12,
    )
    heading = crowd.heading_at(t)[:, 0]
    np.testing.assert_allclose(heading[:5], [0, 0, np.pi / 2, np.pi, 1.5 * np.pi])
    # Headings keep counting turns: one lap later the heading is one turn on.
    assert heading[6] == pytest.approx(2 * np.pi)


# Standing and sitting


@FAST
@given(coords, coords, angles, st.floats(0.0, 0.5))
def test_standing_legs_are_stance_width_apart_around_the_position(
    x: float, y: float, yaw: float, width: float
) -> None:
    crowd = dataclasses.replace(
        _with_clothing(
            sample_standing(np.random.default_rng(2), 1, (0, 0, 1, 1), 0), Clothing.WIDE
        ),
        position=np.array([[x, y]]),
        yaw=np.array([yaw]),
        stance_width_m=np.array([width]),
    )
    legs = crowd.legs_at(3.0)
    left, right = legs.centre[0]
    assert np.linalg.norm(left - right) == pytest.approx(width, abs=1e-9)
    np.testing.assert_allclose((left + right) / 2, [x, y], atol=1e-9)
    # Left is on the left of the facing direction: positive cross product.
    side = left - right
    assert math.cos(yaw) * side[1] - math.sin(yaw) * side[0] == pytest.approx(width, abs=1e-9)
    np.testing.assert_allclose(legs.axes[0], np.repeat(crowd.leg_axes, 2, axis=0))
    np.testing.assert_allclose(legs.yaw[0], yaw)
    np.testing.assert_allclose(crowd.centre_at(0.0), [[x, y]], atol=1e-12)


def test_sitting_knees_on_the_seat_edge_and_shins_by_the_offset() -> None:
    rng = np.random.default_rng(5)
    chairs = np.column_stack(
        [rng.uniform(-3, 3, 200), rng.uniform(-3, 3, 200), rng.uniform(-3, 3, 200)]
    )
    sampled = sample_sitting(rng, 200, chairs, 0)
    crowd = _with_clothing(sampled, Clothing.TIGHT)
    kp = crowd.keypoints_at(0.0)
    facing = np.column_stack([np.cos(chairs[:, 2]), np.sin(chairs[:, 2])])
    knee_mid = kp[:, 1:3, :2].mean(axis=1)
    forward = np.sum((knee_mid - chairs[:, :2]) * facing, axis=1)
    assert forward.min() >= 0.23 - 1e-12
    assert forward.max() <= 0.27 + 1e-12
    knee_gap = np.linalg.norm(kp[:, 1, :2] - kp[:, 2, :2], axis=1)
    np.testing.assert_allclose(knee_gap, crowd.stance_width_m)
    width = sampled.stance_width_m[sampled.clothing != Clothing.SKIRT]
    assert width.min() >= 0.15
    assert width.max() <= 0.40
    np.testing.assert_allclose(kp[:, 1:3, 2], SEAT_HEIGHT_M)
    ahead = np.sum((kp[:, 3:5, :2] - kp[:, 1:3, :2]) * facing[:, None], axis=2)
    np.testing.assert_allclose(ahead, np.repeat(crowd.sit_offset[:, None], 2, axis=1))
    # Vertical, tucked and stretched shins all occur.
    assert crowd.sit_offset.min() < -0.08 < 0.10 < crowd.sit_offset.max()
    assert np.any(np.abs(crowd.sit_offset) < 0.03)
    # The hips are behind the knees, by the thigh length.
    thigh = np.sum((knee_mid - kp[:, 0, :2]) * facing, axis=1)
    np.testing.assert_allclose(thigh, (HIP_HEIGHT_RATIO - KNEE_HEIGHT_RATIO) * crowd.height_m)
    np.testing.assert_allclose(crowd.centre_at(0.0), crowd.position)


# Skirts


@pytest.mark.parametrize("part", [0, 1, 2])
def test_skirt_is_one_blob_covering_both_legs(part: int) -> None:
    crowd = _mixed(4)
    pose = np.array([Pose.STANDING, Pose.WALKING, Pose.SITTING])[part]
    keep = np.flatnonzero(crowd.pose == pose)
    crowd = dataclasses.replace(
        crowd, **{f.name: getattr(crowd, f.name)[keep] for f in dataclasses.fields(Crowd)}
    )
    skirt = dataclasses.replace(
        _with_clothing(crowd, Clothing.SKIRT), skirt_flare_m=np.full(crowd.n_people, 0.1)
    )
    tight = _with_clothing(crowd, Clothing.TIGHT)
    t = np.linspace(0.0, 6.0, 61)
    blob, legs = skirt.legs_at(t), tight.legs_at(t)
    assert blob.visible[..., 0].all()
    assert not blob.visible[..., 1].any()
    np.testing.assert_allclose(blob.centre[..., 1, :], legs.centre[..., 1, :])
    np.testing.assert_allclose(blob.centre[..., 0, :], legs.centre.mean(axis=-2), atol=1e-12)
    for leg in (0, 1):
        radius = _inside(
            _boundary(legs, leg), blob.centre[..., 0, :], blob.axes[..., 0, :], blob.yaw[..., 0]
        )
        assert radius.max() <= 1.0
    # The flare is on top: a blob without it still covers the legs, only just.
    bare = dataclasses.replace(skirt, skirt_flare_m=np.zeros(skirt.n_people)).legs_at(t)
    np.testing.assert_allclose(
        blob.axes[..., 0, :] - bare.axes[..., 0, :],
        np.broadcast_to(skirt.skirt_flare_m[:, None], bare.axes[..., 0, :].shape),
    )
    for leg in (0, 1):
        radius = _inside(
            _boundary(legs, leg), bare.centre[..., 0, :], bare.axes[..., 0, :], bare.yaw[..., 0]
        )
        assert 0.9 < radius.max() <= 1.0


# Keypoints and the cut at the laser height


@FAST
@given(st.floats(0.1, 0.43), st.floats(0.0, 30.0))
def test_keypoints_follow_the_height_model_and_sections_lie_on_the_shank(
    laser: float, t: float
) -> None:
    crowd = _with_clothing(_mixed(3), Clothing.TIGHT)
    kp = crowd.keypoints_at(t)
    sitting = crowd.pose == Pose.SITTING
    np.testing.assert_allclose(kp[:, 3:5, 2], ANKLE_HEIGHT_M)
    knee_z = np.where(sitting, SEAT_HEIGHT_M, KNEE_HEIGHT_RATIO * crowd.height_m)
    hip_z = np.where(sitting, SEAT_HEIGHT_M, HIP_HEIGHT_RATIO * crowd.height_m)
    np.testing.assert_allclose(kp[:, 1:3, 2], np.repeat(knee_z[:, None], 2, axis=1))
    np.testing.assert_allclose(kp[:, 0, 2], hip_z)
    legs = crowd.legs_at(t, laser_height_m=laser)
    ankle, knee = kp[:, 3:5], kp[:, 1:3]
    section = np.concatenate([legs.centre, np.full((crowd.n_people, 2, 1), laser)], axis=-1)
    shank = knee - ankle
    frac = (laser - ANKLE_HEIGHT_M) / shank[..., 2]
    assert np.all((frac > 0) & (frac < 1))
    np.testing.assert_allclose(section, ankle + frac[..., None] * shank, atol=1e-12)
    # A tilted shank cuts a section longer by 1 / cos(tilt) along the heading; the width stays.
    facing = np.stack([np.cos(legs.yaw), np.sin(legs.yaw)], axis=-1)
    tilt = np.sum(shank[..., :2] * facing, axis=-1) / shank[..., 2]
    np.testing.assert_allclose(legs.axes[..., 0], crowd.leg_axes[:, None, 0] * np.hypot(1, tilt))
    np.testing.assert_allclose(legs.axes[..., 1], np.repeat(crowd.leg_axes[:, 1:], 2, axis=1))


def test_standing_legs_are_vertical() -> None:
    crowd = sample_standing(np.random.default_rng(8), 20, (0, 0, 3, 3), 0)
    kp = crowd.keypoints_at(0.0)
    np.testing.assert_allclose(kp[:, 1:3, :2], kp[:, 3:5, :2])
    np.testing.assert_allclose(kp[:, 0, :2], crowd.position)


# Invariance


@FAST
@given(angles, coords, coords, st.floats(0.0, 20.0))
def test_legs_move_with_the_crowd(angle: float, dx: float, dy: float, t: float) -> None:
    crowd = _mixed(6)
    moved = _moved(crowd, angle, (dx, dy))
    a, b = crowd.legs_at(t), moved.legs_at(t)
    c, s = math.cos(angle), math.sin(angle)
    expected = a.centre @ np.array([[c, -s], [s, c]]).T + np.array([dx, dy])
    np.testing.assert_allclose(b.centre, expected, atol=1e-8)
    np.testing.assert_allclose(b.axes, a.axes, atol=1e-9)
    turned = np.angle(np.exp(1j * (b.yaw - a.yaw - angle)))
    np.testing.assert_allclose(turned, 0.0, atol=1e-9)
    np.testing.assert_array_equal(b.visible, a.visible)


# Samplers


def test_samplers_are_deterministic_under_a_seed() -> None:
    def fields(crowd: Crowd) -> list[Any]:
        return [getattr(crowd, f.name) for f in dataclasses.fields(Crowd)]

    for a, b in zip(fields(_mixed(11)), fields(_mixed(11)), strict=True):
        np.testing.assert_array_equal(a, b)
    assert not all(
        np.array_equal(a, b) for a, b in zip(fields(_mixed(11)), fields(_mixed(12)), strict=True)
    )


def test_sampled_bodies_and_clothing() -> None:
    rng = np.random.default_rng(9)
    crowd = sample_standing(rng, 4000, (-2.0, 1.0, 2.0, 3.0), first_id=100)
    np.testing.assert_array_equal(crowd.person_id, np.arange(100, 4100))
    share = np.bincount(crowd.clothing, minlength=3) / crowd.n_people
    np.testing.assert_allclose(share, [0.45, 0.40, 0.15], atol=0.03)
    assert crowd.height_m.min() >= 1.55
    assert crowd.height_m.max() <= 1.95
    assert np.all((crowd.position >= [-2.0, 1.0]) & (crowd.position <= [2.0, 3.0]))
    lo = {Clothing.TIGHT: 0.01, Clothing.WIDE: 0.03, Clothing.SKIRT: 0.0}
    hi = {Clothing.TIGHT: 0.02, Clothing.WIDE: 0.06, Clothing.SKIRT: 0.005}
    for kind in Clothing:
        axes = crowd.leg_axes[crowd.clothing == kind]
        assert np.all(axes >= np.array([0.055, 0.045]) + lo[kind])
        assert np.all(axes <= np.array([0.070, 0.060]) + hi[kind])
    skirt = crowd.clothing == Clothing.SKIRT
    assert np.all((crowd.skirt_flare_m[skirt] >= 0.05) & (crowd.skirt_flare_m[skirt] <= 0.15))
    assert np.all(crowd.skirt_flare_m[~skirt] == 0.0)
    width = crowd.stance_width_m[~skirt]
    assert width.min() >= 0.12
    assert width.max() <= 0.45
    assert np.mean(width < 0.2) == pytest.approx(0.5, abs=0.05)
    assert crowd.stance_width_m[skirt].max() <= 0.25


def test_sample_walking_pads_paths_and_takes_speeds() -> None:
    paths = [np.array([[0.0, 0.0], [1.0, 0.0]]), np.array([[0.0, 0.0], [0.0, 1.0], [1.0, 1.0]])]
    crowd = sample_walking(np.random.default_rng(0), paths, [0.5, 1.5], first_id=7)
    assert crowd.path.shape == (2, 3, 2)
    np.testing.assert_array_equal(crowd.path[0, 2], [1.0, 0.0])
    np.testing.assert_array_equal(crowd.speed, [0.5, 1.5])
    np.testing.assert_allclose(crowd.yaw, [0.0, np.pi / 2])
    assert np.all((crowd.stance_width_m >= 0.08) & (crowd.stance_width_m <= 0.15))


def test_concat_keeps_every_person() -> None:
    rng = np.random.default_rng(4)
    parts = [
        sample_standing(rng, 2, (0, 0, 1, 1), 0),
        sample_walking(rng, [np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])], 1.0, 5),
    ]
    whole = concat(parts)
    assert whole.n_people == 3
    t = np.array([0.0, 1.7])
    for got, want in zip(
        np.split(whole.legs_at(t).centre, [2], axis=1),
        [p.legs_at(t).centre for p in parts],
        strict=True,
    ):
        np.testing.assert_allclose(got, want)
    with pytest.raises(ScanError, match="unique"):
        concat([parts[0], parts[0]])


# Errors


def _bad(**changes: Any) -> dict[str, Any]:
    return changes


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        (_bad(person_id=np.zeros((2, 2), np.int32)), "person_id must be 1-D"),
        (_bad(pose=np.array([0, 1, 2, 5] * 3, np.int8)[:11]), "pose must be"),
        (_bad(clothing=np.full(11, 7, np.int8)), "clothing"),
        (_bad(pose=np.full(11, 0.5)), "pose must be int8 integers"),
        (_bad(pose=np.full(11, 257)), "pose must be int8 integers"),
        (_bad(leg_axes=np.zeros((11, 2))), "leg_axes must be positive"),
        (_bad(leg_axes=np.ones((11, 3))), r"leg_axes must have shape \(11, 2\)"),
        (_bad(height_m=np.full(11, 0.2)), "height_m must exceed"),
        (_bad(position=np.full((11, 2), np.nan)), "position must be finite"),
        (_bad(stance_width_m=np.full(11, -0.1)), "stance_width_m"),
        (_bad(speed=np.zeros(11)), "walker's speed must be positive"),
        (_bad(speed=np.ones(11)), "speed must be 0 unless walking"),
        (_bad(phase0=np.ones(11)), r"phase0 must be in \[0, 1\)"),
        (_bad(skirt_flare_m=np.full(11, -1.0)), "skirt_flare_m"),
        (_bad(path=np.zeros((11, 1, 2))), "path must have shape"),
        (_bad(person_id=np.zeros(11, np.int32)), "unique"),
    ],
)
def test_crowd_rejects_bad_fields(changes: dict[str, Any], match: str) -> None:
    crowd = _mixed()
    assert crowd.n_people == 11
    with pytest.raises(ScanError, match=match):
        dataclasses.replace(crowd, **changes)


def test_walker_paths_are_checked() -> None:
    walker = _walker(1.0)
    with pytest.raises(ScanError, match="length > 0"):
        dataclasses.replace(walker, path=np.zeros((1, 3, 2)))
    with pytest.raises(ScanError, match="first waypoint"):
        dataclasses.replace(walker, position=np.ones((1, 2)))


def test_bad_times_and_laser_heights() -> None:
    crowd = _mixed()
    with pytest.raises(ScanError, match="times must be"):
        crowd.legs_at(np.zeros((2, 2)))
    with pytest.raises(ScanError, match="times must be"):
        crowd.keypoints_at(np.array([0.0, np.inf]))
    for height in (0.05, 0.6):
        with pytest.raises(ScanError, match="laser_height_m"):
            crowd.legs_at(0.0, laser_height_m=height)


def test_bad_sampler_input() -> None:
    rng = np.random.default_rng(0)
    with pytest.raises(ScanError, match="region"):
        sample_standing(rng, 3, (1.0, 0.0, 0.0, 1.0), 0)
    with pytest.raises(ScanError, match=">= 0"):
        sample_standing(rng, -1, (0.0, 0.0, 1.0, 1.0), 0)
    with pytest.raises(ScanError, match="chairs_xy_yaw"):
        sample_sitting(rng, 2, np.zeros((3, 3)), 0)
    with pytest.raises(ScanError, match="path 0"):
        sample_walking(rng, [np.zeros((1, 2))], 1.0, 0)
    with pytest.raises(ScanError, match="speeds"):
        sample_walking(rng, [np.array([[0.0, 0.0], [1.0, 0.0]])], [1.0, 2.0], 0)
    with pytest.raises(ScanError, match="positive"):
        sample_walking(rng, [np.array([[0.0, 0.0], [1.0, 0.0]])], 0.0, 0)


def test_legs_rejects_bad_shapes() -> None:
    good = _mixed().legs_at(0.0)
    with pytest.raises(ScanError, match="centre must have shape"):
        Legs(np.zeros((3, 2)), good.axes, good.yaw, good.visible)
    with pytest.raises(ScanError, match="yaw must have shape"):
        Legs(good.centre, good.axes, good.yaw[:1], good.visible)
    with pytest.raises(ScanError, match="positive"):
        Legs(good.centre, -good.axes, good.yaw, good.visible)


def test_concat_of_empty_crowds_is_empty() -> None:
    rng = np.random.default_rng(0)
    empty = concat(
        [sample_standing(rng, 0, (0.0, 0.0, 1.0, 1.0), 0), sample_walking(rng, [], 1.0, 0)]
    )
    assert empty.n_people == 0
    assert empty.legs_at(np.zeros(3)).centre.shape == (3, 0, 2, 2)
