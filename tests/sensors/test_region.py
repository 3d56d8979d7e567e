"""A region of the laser's view, and scans cut to it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from legdet.config import SegmentConfig
from legdet.errors import ConfigError
from legdet.segment import segment_scan
from legdet.sensors.laser import Scan
from legdet.sensors.region import Region, crop_scan


def _scan(ranges: list[float], angle_min: float = -math.pi / 2, step: float = math.pi / 4) -> Scan:
    return Scan(np.array(ranges, np.float32), angle_min, step, 0.05, 20.0, 1.5, 0.0, "laser")


def test_beams_outside_the_bearings_become_free() -> None:
    scan = _scan([1.0, 2.0, 3.0, 4.0, 5.0])  # -90, -45, 0, 45, 90 deg
    cut = crop_scan(scan, Region(bearing_rad=(math.radians(-50), math.radians(10))))
    assert cut.ranges.tolist()[1:3] == [2.0, 3.0]
    assert np.isposinf(cut.ranges[[0, 3, 4]]).all()
    assert (cut.n_beams, cut.angle_min, cut.stamp, cut.frame_id) == (
        5,
        scan.angle_min,
        1.5,
        "laser",
    )


def test_beams_outside_the_band_become_free_and_no_returns_stay() -> None:
    scan = _scan([0.5, math.nan, 3.0, 9.0, 0.0])
    cut = crop_scan(scan, Region(range_m=(1.0, 8.0)))
    assert np.isposinf(cut.ranges[[0, 3]]).all()
    assert math.isnan(cut.ranges[1])
    assert cut.ranges[2] == 3.0
    assert cut.ranges[4] == 0.0


def test_a_full_circle_is_cut_by_wrapped_bearings() -> None:
    n = 8
    scan = _scan([2.0] * n, angle_min=0.0, step=2 * math.pi / n)  # 0, 45, ..., 315 deg
    cut = crop_scan(scan, Region(bearing_rad=(-math.pi / 2, 0.0)))
    assert np.isfinite(cut.ranges).tolist() == [True, False, False, False, False, False, True, True]


def test_the_whole_view_is_the_scan_itself() -> None:
    scan = _scan([1.0, 2.0, 3.0, 4.0, 5.0])
    assert crop_scan(scan, Region()) is scan
    assert crop_scan(scan, Region(range_m=(0.0, 100.0))) is scan


def test_an_object_on_the_edge_keeps_its_part_inside() -> None:
    scan = Scan(np.full(41, 2.0, np.float32), -0.2, 0.01, 0.05, 20.0)
    cut = crop_scan(scan, Region(bearing_rad=(0.0, 0.5)))
    segments = segment_scan(cut, SegmentConfig())
    assert segments.n_segments == 1
    assert segments.x.size == 21  # the beams from 0 to 0.2 rad


def test_bad_regions() -> None:
    with pytest.raises(ConfigError, match=r"bearings 10\.\.-10 deg"):
        Region(bearing_rad=(math.radians(10), math.radians(-10)))
    with pytest.raises(ConfigError, match=r"ranges 3\.\.1 m"):
        Region(range_m=(3.0, 1.0))
