"""The surround feature set: the scan's depth profile across a window centred on each segment."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.typing import NDArray

from legdet.config import SegmentConfig
from legdet.features.context import CONTEXT
from legdet.features.kernels import CUTOUT_BINS, CUTOUT_DEPTH_M
from legdet.features.registry import feature_set
from legdet.features.surround import SURROUND
from legdet.segment import segment_scan
from legdet.segment.segmenter import segment_scans
from legdet.sensors.laser import Scan

SEGMENT = SegmentConfig(min_points=3)
HALF = CUTOUT_BINS // 2


def _scene_scan(
    circles: list[tuple[float, float, float]],
    wall_x: float | None = None,
    step_deg: float = 0.5,
    fov_deg: float = 180.0,
) -> Scan:
    """A scan of circles (x, y, radius) and a wall at x = ``wall_x`` by an ideal scanner."""
    step = math.radians(step_deg)
    n = round(fov_deg / step_deg) + 1
    angles = -math.radians(fov_deg) / 2 + step * np.arange(n)
    d = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    ranges = np.full(n, np.inf)
    if wall_x is not None:
        with np.errstate(divide="ignore"):
            ranges = np.where(d[:, 0] > 0.05, wall_x / d[:, 0], np.inf)
    for cx, cy, radius in circles:
        c = np.array([cx, cy])
        b = d @ c
        disc = b * b - (c @ c - radius * radius)
        hit = np.where(disc > 0, b - np.sqrt(np.maximum(disc, 0.0)), np.inf)
        ranges = np.minimum(ranges, hit)
    return Scan(
        ranges=np.where(ranges < 9.5, ranges, np.inf).astype(np.float32),
        angle_min=float(angles[0]),
        angle_increment=step,
        range_min=0.0,
        range_max=10.0,
    )


def _profiles(scan: Scan) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The profile of every segment of one scan and the segments' mean y, in scan order."""
    segments = segment_scan(scan, SEGMENT)
    values = SURROUND.compute(segments)
    return values[:, len(CONTEXT.columns) :], segments.centroids()[1]


def test_the_set_is_the_context_one_and_a_profile_of_thirty_bins() -> None:
    assert feature_set("surround") is SURROUND
    assert SURROUND.columns[: len(CONTEXT.columns)] == CONTEXT.columns
    assert len(SURROUND.columns) == len(CONTEXT.columns) + CUTOUT_BINS
    assert CUTOUT_BINS == 30  # 0.2 m each, 3 m to either side
    assert SURROUND.version == 2
    assert SURROUND.is_resolution_free


def test_a_lone_leg_has_itself_in_the_middle_and_nothing_around() -> None:
    profile, _ = _profiles(_scene_scan([(2.0, 0.0, 0.06)]))
    assert profile.shape == (1, CUTOUT_BINS)
    near, far = profile[0, :HALF], profile[0, HALF:]
    assert np.all(np.abs(near[0]) < 0.06)  # its own front, near its mean range
    assert np.all(far[0] < 0.1)
    assert np.all(near[1:] == CUTOUT_DEPTH_M)  # nothing else within 3 m
    assert np.all(far[1:] == CUTOUT_DEPTH_M)


def test_a_wall_behind_a_leg_and_its_partner_beside_it_show_in_the_profile() -> None:
    # A pair of legs 0.3 m apart at 2 m, with a wall at 2.5 m behind them.
    scan = _scene_scan([(2.0, -0.15, 0.06), (2.0, 0.15, 0.06)], wall_x=2.5)
    profile, y = _profiles(scan)
    leg = int(np.argmin(np.abs(y + 0.15)))
    near, far = profile[leg, :HALF], profile[leg, HALF:]
    # the partner 0.3 m along on one side (band 0.2 to 0.4 m), the wall on the other
    assert abs(near[1]) < 0.08
    assert 0.4 < far[1] < 0.7
    # the wall farther behind 0.8 to 1 m to either side, as its range grows with the bearing
    assert 0.6 < near[4] <= far[4] < 1.0
    # beyond about 75 degrees the wall is out of the scanner's range: nothing there
    assert near[-1] == far[-1] == CUTOUT_DEPTH_M
    # the other leg of the pair sees the same: the profile is symmetric in its sides
    partner = int(np.argmin(np.abs(y - 0.15)))
    # (up to the beams' spacing: 0.5 degrees a beam crosses the far, steep parts of the wall
    # 3 to 4 cm apart)
    np.testing.assert_allclose(profile[partner], profile[leg], atol=0.04)


def test_a_mirrored_scan_gives_the_same_values() -> None:
    # A scanner mounted upside down sees the scene mirrored and runs the other way round it.
    circles = [(2.0, -0.6, 0.05), (2.0, 0.0, 0.07), (2.5, 0.4, 0.06), (3.0, 1.5, 0.2)]
    mirrored = [(x, -y, r) for x, y, r in circles]
    a = SURROUND.compute(segment_scan(_scene_scan(circles, wall_x=4.0), SEGMENT))
    b = SURROUND.compute(segment_scan(_scene_scan(mirrored, wall_x=4.0), SEGMENT))[::-1]
    assert a.shape == b.shape
    # the same segments in reverse scan order
    cut = len(CONTEXT.columns)
    # the beams fall differently: on the wall's far, steep parts a few centimetres apart
    np.testing.assert_allclose(a[:, cut:], b[:, cut:], atol=0.03)


@pytest.mark.parametrize("step", [0.25, 0.3516, 1.0])
def test_the_profile_does_not_depend_on_the_resolution(step: float) -> None:
    circles = [(2.0, -0.15, 0.06), (2.0, 0.15, 0.06), (3.0, 1.0, 0.25)]
    reference, y0 = _profiles(_scene_scan(circles, wall_x=3.5, step_deg=0.5))
    other, y1 = _profiles(_scene_scan(circles, wall_x=3.5, step_deg=step))
    for i in range(len(y0)):
        j = int(np.argmin(np.abs(y1 - y0[i])))
        if abs(y1[j] - y0[i]) > 0.05:
            continue  # a piece of wall split differently at this resolution
        # the points are joined, so the bins see the same surfaces between sparser points
        assert np.median(np.abs(other[j] - reference[i])) < 0.03


def test_the_profile_comes_from_the_same_scan_only() -> None:
    pair = _scene_scan([(2.0, -0.15, 0.06), (2.0, 0.15, 0.06)])
    lone = _scene_scan([(2.0, 0.45, 0.06)])
    segments = segment_scans([pair, lone], SEGMENT)
    values = SURROUND.compute(segments)[:, len(CONTEXT.columns) :]
    assert segments.scan_index.tolist() == [0, 0, 1]
    # the lone leg's window would hold the pair's upper leg 0.3 m away if scans mixed
    assert np.all(values[2, 1:HALF] == CUTOUT_DEPTH_M)
    assert np.isfinite(values).all()


def _full_circle_scan(circles: list[tuple[float, float, float]], angle_min: float) -> Scan:
    """A 360-degree scan of circles at 0.5 degrees a beam, its first beam at ``angle_min``."""
    step = math.radians(0.5)
    angles = angle_min + step * np.arange(720)
    d = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    ranges = np.full(720, np.inf)
    for cx, cy, radius in circles:
        c = np.array([cx, cy])
        b = d @ c
        disc = b * b - (c @ c - radius * radius)
        ranges = np.minimum(ranges, np.where(disc > 0, b - np.sqrt(np.maximum(disc, 0.0)), np.inf))
    return Scan(
        ranges=ranges.astype(np.float32),
        angle_min=angle_min,
        angle_increment=step,
        range_min=0.0,
        range_max=10.0,
    )


def test_a_pair_across_a_full_circle_s_seam_sees_the_same_profile() -> None:
    # A pair of legs right behind a 360-degree scanner, where its scan starts and ends, and a post
    # 0.6 m beside them; with the seam in front instead, nothing of the scene changes.
    circles = [(-2.0, -0.15, 0.06), (-2.0, 0.15, 0.06), (-2.0, 0.75, 0.05)]
    profiles = []
    for angle_min in (-math.pi, 0.0):
        segments = segment_scan(_full_circle_scan(circles, angle_min), SEGMENT)
        order = np.argsort(segments.centroids()[1])  # the same segments, by y
        profiles.append(SURROUND.compute(segments)[order, len(CONTEXT.columns) :])
    across, away = profiles
    assert across.shape == away.shape == (3, CUTOUT_BINS)
    np.testing.assert_allclose(across, away, atol=5e-3)
    # the upper leg sees its partner 0.3 m to one side and the post 0.6 m to the other
    near = across[1, :HALF]
    assert abs(near[1]) < 0.08  # the partner, 0.2 to 0.4 m along
    assert abs(near[2]) < 0.2 or abs(near[3]) < 0.2  # the post, farther from the sensor a little
