from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from legdet.errors import ScanError
from legdet.sensors.laser import SENSORS, Scan, has_return, sensor


def _scan(**overrides: Any) -> Scan:
    fields: dict[str, Any] = {
        "ranges": np.ones(5, np.float32),
        "angle_min": 0.0,
        "angle_increment": 0.1,
        "range_min": 0.1,
        "range_max": 10.0,
    }
    fields.update(overrides)
    return Scan(**fields)


def _ros(ranges: Any, **overrides: Any) -> Scan:
    fields: dict[str, Any] = {
        "angle_min": -math.pi / 2.0,
        "angle_max": math.pi / 2.0,
        "angle_increment": math.radians(0.5),
        "range_min": 0.0,
        "range_max": 8.0,
    }
    fields.update(overrides)
    return Scan.from_ros(ranges, **fields)


# --- validation -------------------------------------------------------------------------------


def test_valid_scan_keeps_its_fields() -> None:
    scan = _scan(ranges=[1.0, 2.0, 3.0], stamp=4.5, frame_id="front")
    assert scan.ranges.dtype == np.float32
    np.testing.assert_array_equal(scan.ranges, [1.0, 2.0, 3.0])
    assert scan.n_beams == 3
    assert scan.stamp == 4.5
    assert scan.frame_id == "front"
    assert scan.intensities.size == 0
    assert scan.angle_max == pytest.approx(0.2)
    np.testing.assert_allclose(scan.angles, [0.0, 0.1, 0.2])


def test_two_dimensional_ranges_are_rejected() -> None:
    with pytest.raises(ScanError, match=r"1-D, got shape \(2, 3\)"):
        _scan(ranges=np.ones((2, 3)))


def test_empty_ranges_are_rejected() -> None:
    with pytest.raises(ScanError, match="no beams"):
        _scan(ranges=np.zeros(0))


def test_zero_angle_increment_is_rejected() -> None:
    with pytest.raises(ScanError, match="angle_increment is 0"):
        _scan(angle_increment=0.0)


@pytest.mark.parametrize("name", ["angle_min", "angle_increment", "range_min", "range_max"])
def test_non_finite_field_is_rejected(name: str) -> None:
    with pytest.raises(ScanError, match=rf"{name} must be finite, got nan"):
        _scan(**{name: math.nan})


def test_nan_time_increment_is_rejected() -> None:
    with pytest.raises(ScanError, match="time_increment must be finite"):
        _scan(time_increment=math.nan)


def test_more_than_one_turn_is_rejected() -> None:
    with pytest.raises(ScanError, match="more than one turn: 362 beams"):
        _scan(ranges=np.ones(362), angle_increment=math.radians(1.0))


def test_exactly_one_turn_is_accepted() -> None:
    scan = _scan(ranges=np.ones(360), angle_increment=math.radians(1.0))
    assert scan.is_full_circle
    assert scan.fov == pytest.approx(2.0 * math.pi)


@pytest.mark.parametrize(("range_min", "range_max"), [(5.0, 5.0), (5.0, 1.0), (-0.1, 1.0)])
def test_bad_range_limits_are_rejected(range_min: float, range_max: float) -> None:
    with pytest.raises(ScanError, match=r"0 <= range_min < range_max, got range_min="):
        _scan(range_min=range_min, range_max=range_max)


def test_intensities_of_wrong_length_are_rejected() -> None:
    with pytest.raises(ScanError, match="intensities has 3 values but ranges has 5"):
        _scan(intensities=np.ones(3))


def test_intensities_of_right_length_are_kept() -> None:
    scan = _scan(intensities=np.arange(5))
    np.testing.assert_array_equal(scan.intensities, np.arange(5, dtype=np.float32))


def test_arrays_are_read_only_copies() -> None:
    ranges = np.ones(5, np.float32)
    scan = _scan(ranges=ranges, intensities=np.ones(5))
    ranges[0] = 7.0
    assert scan.ranges[0] == 1.0
    with pytest.raises(ValueError, match="read-only"):
        scan.ranges[0] = 2.0
    with pytest.raises(ValueError, match="read-only"):
        scan.intensities[0] = 2.0


# --- from_ros ---------------------------------------------------------------------------------


def test_from_ros_builds_an_lms200_scan() -> None:
    scan = _ros(np.full(361, 2.0), stamp=1.5, frame_id="laser_front", intensities=np.ones(361))
    assert scan.n_beams == 361
    assert scan.angle_min == pytest.approx(-math.pi / 2.0)
    assert scan.angle_max == pytest.approx(math.pi / 2.0)
    assert scan.stamp == 1.5
    assert scan.frame_id == "laser_front"
    assert scan.intensities.size == 361


@pytest.mark.parametrize("n_beams", [360, 362])
def test_from_ros_accepts_one_beam_of_driver_slack(n_beams: int) -> None:
    assert _ros(np.ones(n_beams)).n_beams == n_beams


@pytest.mark.parametrize("n_beams", [300, 359, 363])
def test_from_ros_rejects_a_wrong_beam_count(n_beams: int) -> None:
    with pytest.raises(ScanError, match=rf"run1\.bag /scan: ranges has {n_beams} beams .* 361"):
        _ros(np.ones(n_beams), where="run1.bag /scan")


def test_from_ros_rejects_an_increment_of_the_wrong_sign() -> None:
    with pytest.raises(ScanError, match="wrong sign"):
        _ros(np.ones(361), angle_increment=-math.radians(0.5))


def test_from_ros_accepts_a_negative_increment_from_max_to_min() -> None:
    scan = _ros(
        np.ones(361),
        angle_min=math.pi / 2.0,
        angle_max=-math.pi / 2.0,
        angle_increment=-math.radians(0.5),
    )
    assert scan.angle_increment < 0.0
    assert scan.angle_max == pytest.approx(-math.pi / 2.0)
    assert np.all(np.diff(scan.angles) < 0.0)
    _, y = scan.points()
    assert y[0] == pytest.approx(1.0)
    assert y[-1] == pytest.approx(-1.0)


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("angle_min", math.nan, "expected finite angles"),
        ("angle_max", math.inf, "expected finite angles"),
        ("angle_increment", 0.0, "expected a non-zero finite angle"),
        ("angle_increment", math.nan, "expected a non-zero finite angle"),
    ],
)
def test_from_ros_rejects_bad_angles(field: str, value: float, match: str) -> None:
    with pytest.raises(ScanError, match=match):
        _ros(np.ones(361), **{field: value})


def test_from_ros_prefixes_scan_errors_with_where() -> None:
    with pytest.raises(ScanError, match=r"^run1\.bag /scan: scan range limits"):
        _ros(np.ones(361), range_min=9.0, where="run1.bag /scan")


# --- REP 117 ----------------------------------------------------------------------------------


def test_rep117_no_returns_are_not_points() -> None:
    ranges = [1.0, math.nan, math.inf, -math.inf, 0.0, 0.05, 10.5, 2.0, 0.1, 10.0]
    scan = _scan(ranges=ranges, angle_increment=0.01)
    expected = np.array([1, 0, 0, 0, 0, 0, 0, 1, 1, 1], bool)
    np.testing.assert_array_equal(scan.is_return, expected)
    x, y = scan.points()
    assert x.size == y.size == 4
    assert np.isfinite(x).all()
    assert np.isfinite(y).all()
    np.testing.assert_allclose(np.hypot(x, y), [1.0, 2.0, 0.1, 10.0], rtol=1e-6)
    np.testing.assert_allclose(np.arctan2(y, x), scan.angles[expected])


def test_zero_range_is_no_return_even_when_range_min_is_zero() -> None:
    ranges = np.array([0.0, 1.0, -1.0], np.float32)
    np.testing.assert_array_equal(has_return(ranges, 0.0, 5.0), [False, True, False])


def test_has_return_keeps_the_shape() -> None:
    ranges = np.array([[1.0, math.nan], [0.0, 3.0]], np.float32)
    np.testing.assert_array_equal(has_return(ranges, 0.1, 5.0), [[True, False], [False, True]])


def test_points_follow_rep103() -> None:
    scan = _scan(ranges=[2.0, 2.0, 2.0], angle_min=0.0, angle_increment=math.pi / 2.0)
    x, y = scan.points()
    np.testing.assert_allclose(x, [2.0, 0.0, -2.0], atol=1e-12)
    np.testing.assert_allclose(y, [0.0, 2.0, 0.0], atol=1e-12)


# --- presets ----------------------------------------------------------------------------------


def test_sick_lms200_preset() -> None:
    spec = sensor("sick_lms200")
    scan = spec.make_scan(np.ones(361))
    assert spec.n_beams == scan.n_beams == 361
    assert scan.angle_min == pytest.approx(-math.pi / 2.0)
    assert scan.angle_max == pytest.approx(math.pi / 2.0)
    # Field of view is defined as beam count times increment: 361 x 0.5 deg.
    assert spec.fov_deg == pytest.approx(180.5)
    assert math.degrees(scan.fov) == pytest.approx(180.5)
    assert not scan.is_full_circle
    assert spec.range_max == 8.0


def test_hokuyo_utm30lx_preset() -> None:
    spec = sensor("hokuyo_utm30lx")
    scan = spec.make_scan(np.ones(spec.n_beams))
    assert math.degrees(spec.angle_increment) == pytest.approx(0.25)
    assert math.degrees(scan.angle_max - scan.angle_min) == pytest.approx(270.0)
    assert spec.n_beams == 1081
    assert spec.range_min == 0.1
    assert spec.range_max == 30.0
    assert not scan.is_full_circle


def test_rplidar_a2_preset_is_a_full_circle() -> None:
    spec = sensor("rplidar_a2")
    scan = spec.make_scan(np.ones(spec.n_beams))
    assert scan.is_full_circle
    assert spec.fov_deg == pytest.approx(360.0)


@pytest.mark.parametrize("name", sorted(SENSORS))
def test_presets_make_valid_scans(name: str) -> None:
    spec = SENSORS[name]
    scan = spec.make_scan(np.full(spec.n_beams, 1.0), stamp=2.0, frame_id="f")
    assert spec.name == name
    assert scan.range_min == spec.range_min
    assert scan.range_max == spec.range_max
    turns_per_beam = abs(spec.angle_increment) / (2.0 * math.pi)
    assert scan.time_increment == pytest.approx(spec.scan_time * turns_per_beam)
    assert scan.stamp == 2.0
    assert spec.range_noise_m > 0.0


def test_make_scan_rejects_a_wrong_beam_count() -> None:
    with pytest.raises(ScanError, match="sick_lms200 has 361 beams, got 360 ranges"):
        sensor("sick_lms200").make_scan(np.ones(360))


def test_unknown_sensor_lists_the_presets() -> None:
    presets = "hokuyo_utm30lx, leg_tracker, rplidar_a1, rplidar_a2, sick_lms200"
    with pytest.raises(ScanError, match=f"no sensor preset 'nope'; presets: {presets}"):
        sensor("nope")


def test_a_decimated_scan_keeps_every_kth_beam_as_measured() -> None:
    spec = sensor("leg_tracker")
    ranges = np.linspace(0.5, 9.0, spec.n_beams)
    scan = replace(
        spec.make_scan(ranges, stamp=3.0), intensities=np.arange(spec.n_beams, dtype=np.float32)
    )
    coarse = scan.decimated(3)
    assert coarse.n_beams == 256
    np.testing.assert_array_equal(coarse.ranges, scan.ranges[::3])
    np.testing.assert_array_equal(coarse.intensities, scan.intensities[::3])
    np.testing.assert_allclose(coarse.angles, scan.angles[::3])
    assert coarse.angle_increment == pytest.approx(3 * scan.angle_increment)
    assert coarse.time_increment == pytest.approx(3 * scan.time_increment)
    assert (coarse.stamp, coarse.range_min, coarse.range_max, coarse.frame_id) == (
        scan.stamp,
        scan.range_min,
        scan.range_max,
        scan.frame_id,
    )
    assert scan.decimated(1) is scan
    for bad in (0, -2, 1.5, True):
        with pytest.raises(ScanError, match="decimation factor must be a positive integer"):
            scan.decimated(bad)  # type: ignore[arg-type]
