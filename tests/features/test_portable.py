"""The portable feature set: counts and spacings relative to the scanner's resolution."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.typing import NDArray

from legdet.config import SegmentConfig
from legdet.features.portable import PORTABLE
from legdet.features.registry import feature_set
from legdet.segment import segment_scan
from legdet.sensors.laser import Scan


def _circle_scan(
    step_deg: float, fov_deg: float, centre: tuple[float, float], radius: float
) -> Scan:
    """A scan of one circle (a leg) by an ideal scanner of the given resolution."""
    step = math.radians(step_deg)
    n = round(fov_deg / step_deg) + 1
    angles = -math.radians(fov_deg) / 2 + step * np.arange(n)
    d = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    c = np.asarray(centre)
    b = d @ c
    disc = b * b - (c @ c - radius * radius)
    ranges = np.where(disc > 0, b - np.sqrt(np.maximum(disc, 0.0)), np.inf)
    return Scan(
        ranges=ranges.astype(np.float32),
        angle_min=float(angles[0]),
        angle_increment=step,
        range_min=0.0,
        range_max=10.0,
    )


def _features(scan: Scan) -> dict[str, float]:
    segments = segment_scan(scan, SegmentConfig(min_points=3))
    assert segments.n_segments == 1
    values: NDArray[np.float64] = PORTABLE.compute(segments)[0]
    return dict(zip(PORTABLE.columns, values.tolist(), strict=True))


def test_the_set_is_registered_and_holds_no_raw_count() -> None:
    assert feature_set("portable") is PORTABLE
    assert "n_points" not in PORTABLE.columns
    assert "num_points" not in PORTABLE.columns
    assert "distance_per_point" not in PORTABLE.columns
    assert {"arc_points", "relative_boundary_regularity"} <= set(PORTABLE.columns)


@pytest.mark.parametrize(("centre", "radius"), [((2.0, 0.3), 0.06), ((4.0, -1.0), 0.08)])
def test_count_and_spacing_do_not_depend_on_the_resolution(
    centre: tuple[float, float], radius: float
) -> None:
    # The same leg seen at 0.25, 0.35 and 0.5 degrees a beam: raw counts differ 2x.
    rows = [_features(_circle_scan(step, 180.0, centre, radius)) for step in (0.25, 0.3516, 0.5)]
    arcs = [r["arc_points"] for r in rows]
    # n r dtheta is the arc the points span: the same within a beam's share (n / (n - 1))
    assert max(arcs) / min(arcs) < 1.25
    chord = 2 * radius  # the points of a circle span at most its diameter, seen from afar
    assert all(0.5 * chord < a < 1.5 * chord for a in arcs)
    # a circle's points are evenly spaced along the beams: regular relative to the beam spacing
    assert all(r["relative_boundary_regularity"] < 1.0 for r in rows)


def test_a_scan_across_the_seam_of_a_full_turn_is_measured_like_any_other() -> None:
    full = _circle_scan(0.5, 359.5, (-2.0, 0.0), 0.06)  # the leg straddles +-180 degrees
    shifted = _circle_scan(0.5, 359.5, (2.0, 0.0), 0.06)
    a, b = _features(full), _features(shifted)
    assert a["arc_points"] == pytest.approx(b["arc_points"], rel=0.05)


def test_a_single_point_has_finite_zero_density_measures() -> None:
    ranges = np.full(361, np.inf, np.float32)
    ranges[100] = 2.0
    scan = Scan(
        ranges=ranges,
        angle_min=-math.pi / 2,
        angle_increment=math.radians(0.5),
        range_min=0.0,
        range_max=8.0,
    )
    segments = segment_scan(scan, SegmentConfig(min_points=1))
    values = PORTABLE.compute(segments)
    assert np.isfinite(values).all()
    row = dict(zip(PORTABLE.columns, values[0].tolist(), strict=True))
    assert row["arc_points"] == 0.0
    assert row["relative_boundary_regularity"] == 0.0
