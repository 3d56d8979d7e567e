from __future__ import annotations

import math
from itertools import pairwise

import numpy as np
import pytest
from numpy.typing import NDArray

from legdet.config import SegmentConfig, SimConfig
from legdet.experiments.bench.reference import reference_segments
from legdet.segment import Segments, segment_scan, segment_scans
from legdet.sensors.laser import Scan, sensor
from legdet.sim.scenarios import simulated_scans
from legdet.sim.simulate import snapshot
from legdet.sim.world import ObjectClass, World

DEG = math.radians(1.0)


def _scan(ranges: NDArray[np.float32] | list[float], angle_min: float = 0.0) -> Scan:
    return Scan(
        ranges=np.asarray(ranges, np.float32),
        angle_min=angle_min,
        angle_increment=DEG,
        range_min=0.05,
        range_max=20.0,
    )


_EXACT = SimConfig(mixed_pixel_prob=0.0, dropout_prob=0.0)


def _beams(seg: Segments) -> list[list[int]]:
    return [seg.beam[a:b].tolist() for a, b in pairwise(seg.offsets)]


def _simulated(n_scans: int, sensor_name: str, seed: int = 7) -> list[Scan]:
    return simulated_scans("random", n_scans, seed=seed, sensor_name=sensor_name, per_seed=10)


# --- one scan ---------------------------------------------------------------------------------


def test_segment_scan_splits_and_joins_by_jump_distance() -> None:
    ranges = np.full(60, math.inf, np.float32)
    ranges[10:20] = 2.0
    ranges[20:30] = 2.5
    ranges[40:45] = 3.0
    ranges[45:50] = 3.05
    seg = segment_scan(_scan(ranges), SegmentConfig(min_points=1))
    assert _beams(seg) == [list(range(10, 20)), list(range(20, 30)), list(range(40, 50))]
    assert seg.scan_index.tolist() == [0, 0, 0]
    x, y = _scan(ranges).points()
    np.testing.assert_allclose(seg.x, x)
    np.testing.assert_allclose(seg.y, y)


def test_jump_distance_comes_from_the_config() -> None:
    ranges = np.full(60, math.inf, np.float32)
    ranges[10:20] = 2.0
    ranges[20:30] = 2.5
    assert len(_beams(segment_scan(_scan(ranges), SegmentConfig(jump_distance_m=0.6)))) == 1


@pytest.mark.parametrize("dropout", [math.nan, 0.0])
def test_max_gap_beams_comes_from_the_config(dropout: float) -> None:
    ranges = np.full(60, math.inf, np.float32)
    ranges[10:30] = 1.0
    ranges[20] = dropout
    assert len(_beams(segment_scan(_scan(ranges), SegmentConfig(max_gap_beams=2)))) == 1
    assert len(_beams(segment_scan(_scan(ranges), SegmentConfig(max_gap_beams=0)))) == 2
    ranges[21:23] = dropout
    assert len(_beams(segment_scan(_scan(ranges), SegmentConfig(max_gap_beams=2)))) == 2
    assert len(_beams(segment_scan(_scan(ranges), SegmentConfig(max_gap_beams=3)))) == 1


def test_inf_dropout_splits_whatever_the_gap_setting() -> None:
    ranges = np.full(60, math.inf, np.float32)
    ranges[10:30] = 1.0
    ranges[20] = math.inf
    assert len(_beams(segment_scan(_scan(ranges), SegmentConfig(max_gap_beams=5)))) == 2


def test_size_and_range_filters_come_from_the_config() -> None:
    ranges = np.full(120, math.inf, np.float32)
    ranges[0:2] = 2.0  # 2 points
    ranges[10:15] = 3.0  # 5 points
    ranges[20:50] = 4.0  # 30 points
    ranges[60:65] = 6.0  # 5 points, far
    scan = _scan(ranges)
    sizes = [len(b) for b in _beams(segment_scan(scan, SegmentConfig(min_points=1)))]
    assert sizes == [2, 5, 30, 5]
    kept = _beams(segment_scan(scan, SegmentConfig(min_points=3, max_points=10, range_max_m=5.0)))
    assert kept == [list(range(10, 15))]


def test_without_a_configured_range_the_scanners_range_max_limits_nothing() -> None:
    ranges = np.full(120, math.inf, np.float32)
    ranges[10:15] = 3.0
    ranges[60:65] = 16.0  # beyond the old 10 m default, inside the scanner's 20 m
    scan = _scan(ranges)
    wide = SegmentConfig(jump_distance_m=0.5)  # the far points are 0.28 m apart
    assert len(_beams(segment_scan(scan, wide))) == 2
    near = wide.model_copy(update={"range_max_m": 10.0})
    assert len(_beams(segment_scan(scan, near))) == 1


def test_adaptive_method_keeps_a_far_sparse_surface() -> None:
    # 15.7 cm between points at 9 m: split by a 0.13 m jump, kept by the adaptive rule; the
    # 2 m step to the nearer object is still a break.
    ranges = np.full(90, math.inf, np.float32)
    ranges[10:40] = 9.0
    ranges[40:60] = 7.0
    scan = _scan(ranges)
    jump = segment_scan(scan, SegmentConfig(range_max_m=20.0))
    assert _beams(jump) == [list(range(40, 60))]
    adaptive = segment_scan(scan, SegmentConfig(method="adaptive", range_max_m=20.0))
    assert _beams(adaptive) == [list(range(10, 40)), list(range(40, 60))]


def test_adaptive_lambda_is_in_degrees() -> None:
    # At 2 m with 1-degree beams and no noise: D(10 deg) = 0.22 m, D(30 deg) = 0.07 m.
    c = math.cos(DEG)
    r1 = 2.0 * c + math.sqrt(0.15**2 - 4.0 * (1.0 - c * c))  # 15 cm from the point at 2 m
    scan = _scan([2.0, r1])

    def count(lambda_deg: float) -> int:
        config = SegmentConfig(
            method="adaptive",
            adaptive_lambda_deg=lambda_deg,
            adaptive_noise_m=0.0,
            adaptive_min_m=0.0,
            min_points=1,
        )
        return segment_scan(scan, config).n_segments

    assert count(10.0) == 1
    assert count(30.0) == 2


def test_rplidar_object_across_the_seam_is_one_segment() -> None:
    spec = sensor("rplidar_a2")
    n = spec.n_beams
    ranges = np.full(n, math.inf, np.float32)
    ranges[[n - 3, n - 2, n - 1, 0, 1, 2]] = 2.0
    ranges[100:110] = 3.0
    seg = segment_scan(spec.make_scan(ranges), SegmentConfig())
    assert sorted(_beams(seg)) == [list(range(100, 110)), [n - 3, n - 2, n - 1, 0, 1, 2]]


def test_rplidar_full_circle_without_a_break_is_one_segment() -> None:
    spec = sensor("rplidar_a2")
    seg = segment_scan(spec.make_scan(np.full(spec.n_beams, 3.0)), SegmentConfig())
    assert _beams(seg) == [list(range(spec.n_beams))]


def test_leg_in_front_of_a_wall_in_the_simulator() -> None:
    world = World.merge(
        [
            World.polyline([[4.0, -6.0], [4.0, 6.0]], object_id=0, kind=ObjectClass.WALL),
            World.circle(2.0, 0.0, 0.06, object_id=1, kind=ObjectClass.LEG),
        ]
    )
    scan, ids, _ = snapshot(world, sensor("sick_lms200"), _EXACT, np.random.default_rng(3))
    seg = segment_scan(scan, SegmentConfig())
    leg = [i for i, beams in enumerate(_beams(seg)) if (ids[beams] == 1).all()]
    assert len(leg) == 1
    (i,) = leg
    assert sorted(_beams(seg)[i]) == np.flatnonzero(ids == 1).tolist()
    assert not seg.occluded_before[i]
    assert not seg.occluded_after[i]
    cx, cy = seg.centroids()
    assert math.hypot(cx[i] - 2.0, cy[i]) < 0.07


# --- batches ----------------------------------------------------------------------------------


def test_segment_scans_equals_per_scan_results(lms_scans: list[Scan]) -> None:
    config = SegmentConfig()
    scans = lms_scans[:5]
    batch = segment_scans(scans, config)
    parts = [segment_scan(s, config) for s in scans]
    assert batch.n_segments == sum(p.n_segments for p in parts)
    expected_index = np.repeat(np.arange(5), [p.n_segments for p in parts])
    np.testing.assert_array_equal(batch.scan_index, expected_index)
    for k, part in enumerate(parts):
        rows = np.flatnonzero(batch.scan_index == k)
        for j, i in enumerate(rows):
            np.testing.assert_array_equal(batch.points_of(int(i))[0], part.points_of(j)[0])
            np.testing.assert_array_equal(batch.points_of(int(i))[1], part.points_of(j)[1])
            a, b = batch.offsets[i], batch.offsets[i + 1]
            np.testing.assert_array_equal(
                batch.beam[a:b], part.beam[part.offsets[j] : part.offsets[j + 1]]
            )
        np.testing.assert_array_equal(batch.occluded_before[rows], part.occluded_before)
        np.testing.assert_array_equal(batch.occluded_after[rows], part.occluded_after)
    assert batch.offsets[-1] == batch.x.size


def test_segment_scans_of_mixed_sensors() -> None:
    scans = [_simulated(1, "sick_lms200")[0], _simulated(1, "hokuyo_utm30lx")[0]]
    batch = segment_scans(scans, SegmentConfig())
    counts = [segment_scan(s, SegmentConfig()).n_segments for s in scans]
    assert np.bincount(batch.scan_index, minlength=2).tolist() == counts


def test_segment_scans_of_nothing_is_empty() -> None:
    assert segment_scans([], SegmentConfig()).n_segments == 0


# --- against the plain reference --------------------------------------------------------------


@pytest.mark.parametrize(
    "config",
    [
        SegmentConfig(),
        SegmentConfig(jump_distance_m=0.05, max_gap_beams=0, min_points=1),
        SegmentConfig(jump_distance_m=0.3, max_gap_beams=3, max_points=60, range_max_m=4.0),
    ],
    ids=["defaults", "tight", "loose"],
)
def test_cuts_match_the_reference_on_simulated_scans(
    lms_scans: list[Scan], config: SegmentConfig
) -> None:
    n_segments = 0
    for k, scan in enumerate(lms_scans):
        seg = segment_scan(scan, config)
        expected = reference_segments(scan, config)
        assert seg.n_segments == len(expected), f"scan {k}"
        for i, points in enumerate(expected):
            x, y = seg.points_of(i)
            np.testing.assert_array_equal(np.column_stack([x, y]), points, err_msg=f"scan {k}")
        n_segments += seg.n_segments
    assert n_segments > 300  # the comparison covers many segments


def test_cuts_with_dropouts_match_the_reference(lms_scans: list[Scan]) -> None:
    rng = np.random.default_rng(11)
    config = SegmentConfig(max_gap_beams=2)
    for k, scan in enumerate(lms_scans[:30]):
        ranges = scan.ranges.copy()
        drop = rng.random(ranges.size) < 0.05
        ranges[drop] = rng.choice([math.nan, 0.0, math.inf], size=int(drop.sum()))
        holed = Scan(ranges, scan.angle_min, scan.angle_increment, scan.range_min, scan.range_max)
        seg = segment_scan(holed, config)
        expected = reference_segments(holed, config)
        assert seg.n_segments == len(expected), f"scan {k}"
        for i, points in enumerate(expected):
            x, y = seg.points_of(i)
            np.testing.assert_array_equal(np.column_stack([x, y]), points, err_msg=f"scan {k}")


def test_occlusion_flags_match_a_plain_computation(lms_scans: list[Scan]) -> None:
    config = SegmentConfig()
    for scan in lms_scans[:20]:
        seg = segment_scan(scan, config)
        r = scan.ranges.astype(np.float64)
        valid = scan.is_return
        for i in range(seg.n_segments):
            first, last = int(seg.beam[seg.offsets[i]]), int(seg.beam[seg.offsets[i + 1] - 1])
            before, after = first - 1, last + 1
            # in view: the neighbour is farther, or returned nothing (only -inf is "too close")
            free_before = before >= 0 and (
                r[before] > r[first] if valid[before] else r[before] != -math.inf
            )
            free_after = after < r.size and (
                r[after] > r[last] if valid[after] else r[after] != -math.inf
            )
            assert seg.occluded_before[i] == (not free_before)
            assert seg.occluded_after[i] == (not free_after)
