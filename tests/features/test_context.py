"""The context feature set: what lies around a segment in its own scan."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.typing import NDArray

from legdet.config import SegmentConfig
from legdet.features.context import CONTEXT
from legdet.features.kernels import CONTEXT_RADIUS_M
from legdet.features.portable import PORTABLE
from legdet.features.registry import feature_set
from legdet.segment import segment_scan
from legdet.segment.segmenter import segment_scans
from legdet.sensors.laser import Scan

SEGMENT = SegmentConfig(min_points=3)
CONTEXT_NAMES = ("neighbour_distance", "neighbour_width", "side_gap_near", "side_gap_far")


def _circles_scan(
    circles: list[tuple[float, float, float]], step_deg: float = 0.5, fov_deg: float = 180.0
) -> Scan:
    """A scan of circles (x, y, radius) by an ideal scanner; beams that miss return nothing."""
    step = math.radians(step_deg)
    n = round(fov_deg / step_deg) + 1
    angles = -math.radians(fov_deg) / 2 + step * np.arange(n)
    d = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    ranges = np.full(n, np.inf)
    for cx, cy, radius in circles:
        c = np.array([cx, cy])
        b = d @ c
        disc = b * b - (c @ c - radius * radius)
        hit = np.where(disc > 0, b - np.sqrt(np.maximum(disc, 0.0)), np.inf)
        ranges = np.minimum(ranges, hit)
    return Scan(
        ranges=ranges.astype(np.float32),
        angle_min=float(angles[0]),
        angle_increment=step,
        range_min=0.0,
        range_max=10.0,
    )


def _context(scan: Scan) -> NDArray[np.float64]:
    """The context columns of every segment of one scan, in scan order."""
    values = CONTEXT.compute(segment_scan(scan, SEGMENT))
    return values[:, [CONTEXT.columns.index(c) for c in CONTEXT_NAMES]]


def test_the_set_is_the_portable_one_and_four_measures_of_the_surroundings() -> None:
    assert feature_set("context") is CONTEXT
    assert CONTEXT.columns == (*PORTABLE.columns, *CONTEXT_NAMES)
    assert CONTEXT.is_resolution_free


def test_a_pair_of_legs_sees_each_other_and_a_lone_post_sees_nothing() -> None:
    # Two legs 0.3 m apart at 2 m, and a post 7 m away from both.
    scan = _circles_scan([(2.0, -0.15, 0.06), (2.0, 0.15, 0.06), (1.0, 7.0, 0.15)])
    rows = _context(scan)
    assert rows.shape == (3, 4)
    segments = segment_scan(scan, SEGMENT)
    cx, cy = segments.centroids()
    legs = [i for i in range(3) if cy[i] < 5.0]
    post = next(i for i in range(3) if cy[i] > 5.0)
    gap = math.hypot(cx[legs[0]] - cx[legs[1]], cy[legs[0]] - cy[legs[1]])
    assert gap == pytest.approx(0.3, abs=0.03)
    for i in legs:
        assert rows[i, 0] == pytest.approx(gap)
        assert 0.05 < rows[i, 1] < 0.12  # the partner's width: a leg's, not the post's
    # nothing within the radius: the radius, and no width
    assert rows[post, 0] == CONTEXT_RADIUS_M
    assert rows[post, 1] == 0.0
    assert rows[post, 2] == CONTEXT_RADIUS_M


def test_side_gaps_are_the_nearer_and_farther_neighbours_in_scan_order() -> None:
    scan = _circles_scan([(2.0, -0.6, 0.05), (2.0, 0.0, 0.05), (2.0, 0.2, 0.05)])
    rows = _context(scan)
    segments = segment_scan(scan, SEGMENT)
    cx, cy = segments.centroids()
    d01 = math.hypot(cx[1] - cx[0], cy[1] - cy[0])
    d12 = math.hypot(cx[2] - cx[1], cy[2] - cy[1])
    assert rows[1, 2] == pytest.approx(min(d01, d12))
    assert rows[1, 3] == pytest.approx(max(d01, d12))
    # the first and last segments have nothing on one side
    assert rows[0, 2] == pytest.approx(d01)
    assert rows[0, 3] == CONTEXT_RADIUS_M
    assert rows[2, 3] == CONTEXT_RADIUS_M


def test_a_mirrored_scan_gives_the_same_values() -> None:
    # A scanner mounted upside down sees the scene mirrored and runs the other way round it.
    circles = [(2.0, -0.6, 0.05), (2.0, 0.0, 0.07), (2.5, 0.4, 0.06), (3.0, 1.5, 0.2)]
    mirrored = [(x, -y, r) for x, y, r in circles]
    a = _context(_circles_scan(circles))
    b = _context(_circles_scan(mirrored))[::-1]  # the same segments, in reverse scan order
    np.testing.assert_allclose(a, b, atol=1e-4)


@pytest.mark.parametrize("steps", [(0.25, 0.3516, 0.5, 1.0)])
def test_the_values_do_not_depend_on_the_resolution(steps: tuple[float, ...]) -> None:
    circles = [(2.0, -0.15, 0.06), (2.0, 0.15, 0.06), (3.5, 1.0, 0.25)]
    rows = [_context(_circles_scan(circles, step)) for step in steps]
    for r in rows[1:]:
        assert r.shape == rows[0].shape
        # centroids of the same object move by a fraction of a beam's spacing
        np.testing.assert_allclose(r[:, [0, 2, 3]], rows[0][:, [0, 2, 3]], atol=0.03)


def test_neighbours_come_from_the_same_scan_only() -> None:
    pair = _circles_scan([(2.0, -0.15, 0.06), (2.0, 0.15, 0.06)])
    lone = _circles_scan([(2.0, 0.45, 0.06)])
    segments = segment_scans([pair, lone], SEGMENT)
    values = CONTEXT.compute(segments)
    distance = values[:, CONTEXT.columns.index("neighbour_distance")]
    assert segments.scan_index.tolist() == [0, 0, 1]
    assert distance[0] == pytest.approx(distance[1])
    assert distance[0] < 0.4
    assert distance[2] == CONTEXT_RADIUS_M  # the pair is in the other scan
    assert np.isfinite(values).all()
