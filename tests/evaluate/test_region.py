"""The scored region: a sector of bearings and a band of ranges, applied to any positions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from legdet.errors import ConfigError
from legdet.evaluate.region import Region, keep_in_region
from legdet.results.positions import ScanPositions


def test_contains_bearings_and_ranges_bounds_included() -> None:
    # bearings: 0 (ahead), 90 (left), -45 (right ahead), 180 (behind); ranges 1, 2, sqrt(2) 3, 5
    xy = np.array([[1.0, 0.0], [0.0, 2.0], [3.0, -3.0], [-5.0, 0.0]])
    sector = Region(bearing_rad=(math.radians(-45.0), 0.0))
    assert sector.contains(xy).tolist() == [True, False, True, False]
    band = Region(range_m=(1.0, 2.0))
    assert band.contains(xy).tolist() == [True, True, False, False]
    both = Region(bearing_rad=(math.radians(-80.0), math.radians(12.0)), range_m=(0.0, 4.0))
    assert both.contains(xy).tolist() == [True, False, False, False]
    assert Region().is_everything
    assert Region().contains(xy).all()


def test_keep_in_region_keeps_every_scan() -> None:
    positions = ScanPositions.from_scans(
        [4, 7], [0.4, 0.7], [[[1.0, 0.0], [0.0, 1.0]], [[0.0, -1.0]]], [[0.9, 0.8], [0.7]]
    )
    kept = keep_in_region(positions, Region(bearing_rad=(-math.pi / 4, math.pi / 4)))
    assert kept.scan_index.tolist() == [4, 7]
    assert kept.counts.tolist() == [1, 0]
    assert kept.score.tolist() == [0.9]
    assert keep_in_region(positions, Region()) is positions


@pytest.mark.parametrize(
    ("region", "match"),
    [
        ({"bearing_rad": (0.5, 0.1)}, r"bearings 28.6479..5.72958 deg; expected -180 <= low"),
        ({"bearing_rad": (-4.0, 0.0)}, "expected -180 <= low < high <= 180"),
        ({"range_m": (-1.0, 3.0)}, r"ranges -1..3 m; expected 0 <= low < high"),
        ({"range_m": (3.0, 3.0)}, r"ranges 3..3 m"),
    ],
)
def test_bad_bounds_are_errors(region: dict[str, tuple[float, float]], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        Region(**region)
