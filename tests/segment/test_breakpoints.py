from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import pairwise

import numpy as np
import pytest
from numpy.typing import ArrayLike, NDArray

from legdet.segment.breakpoints import (
    METHOD_ADAPTIVE,
    METHOD_JUMP,
    BeamTable,
    CutSettings,
    cut_scan,
)

DEG = math.radians(1.0)


@dataclass(frozen=True)
class Cut:
    """What cut_scan returned, split per segment."""

    beams: list[list[int]]
    x: NDArray[np.float64]
    y: NDArray[np.float64]
    occluded_before: list[bool]
    occluded_after: list[bool]


def _cut(
    ranges: ArrayLike,
    *,
    angle_min: float = 0.0,
    increment: float = DEG,
    full_circle: bool = False,
    range_min: float = 0.05,
    range_max: float = 20.0,
    adaptive: bool = False,
    jump_m: float = 0.13,
    lambda_deg: float = 10.0,
    noise_m: float = 0.01,
    floor_m: float = 0.05,
    max_gap: int = 2,
    min_points: int = 1,
    max_points: int = 10_000,
    range_max_m: float = 100.0,
) -> Cut:
    r = np.asarray(ranges, np.float32)
    angles = angle_min + increment * np.arange(r.size, dtype=np.float64)
    settings = CutSettings(
        method=METHOD_ADAPTIVE if adaptive else METHOD_JUMP,
        jump_m=jump_m,
        lam=math.radians(lambda_deg),
        noise3=3.0 * noise_m,
        floor_m=floor_m,
        max_gap=max_gap,
        min_points=min_points,
        max_points=max_points,
        range_max_m=range_max_m,
    )
    table = BeamTable(np.cos(angles), np.sin(angles), full_circle)
    beam, xy, offsets, occluded = cut_scan(r, range_min, range_max, increment, table, settings)
    assert offsets[0] == 0
    assert offsets[-1] == beam.size == xy.shape[1]
    assert occluded.shape == (2, offsets.size - 1)
    beams = [beam[a:b].tolist() for a, b in pairwise(offsets)]
    return Cut(beams, xy[0], xy[1], occluded[0].tolist(), occluded[1].tolist())


def _ranges(n: int, fill: float = math.inf, **spans: tuple[int, int, float]) -> NDArray[np.float32]:
    """n beams of ``fill``; each keyword gives (first beam, last beam inclusive, range)."""
    r = np.full(n, fill, np.float32)
    for first, last, value in spans.values():
        r[first : last + 1] = value
    return r


# --- jump rule --------------------------------------------------------------------------------


def test_two_objects_split_where_the_jump_exceeds_the_threshold() -> None:
    ranges = _ranges(60, a=(10, 19, 2.0), b=(20, 29, 2.5))
    assert _cut(ranges).beams == [list(range(10, 20)), list(range(20, 30))]


def test_two_objects_join_where_the_jump_is_below_the_threshold() -> None:
    ranges = _ranges(60, a=(10, 19, 2.0), b=(20, 29, 2.05))
    assert _cut(ranges).beams == [list(range(10, 30))]


@pytest.mark.parametrize(("jump", "n_segments"), [(0.125, 1), (0.135, 2)])
def test_threshold_is_the_euclidean_distance(jump: float, n_segments: int) -> None:
    # Beam 1 is chosen so that its point lies `jump` metres from the point of beam 0.
    r0 = 1.0
    c = math.cos(DEG)
    r1 = r0 * c + math.sqrt(jump**2 - r0**2 * (1.0 - c * c))
    cut = _cut([r0, r1])
    assert math.hypot(cut.x[-1] - cut.x[0], cut.y[-1] - cut.y[0]) == pytest.approx(jump, abs=1e-6)
    assert len(cut.beams) == n_segments


def test_points_are_the_beams_in_cartesian_coordinates() -> None:
    ranges = _ranges(30, a=(5, 9, 1.5))
    cut = _cut(ranges, angle_min=-0.3)
    angles = -0.3 + DEG * np.arange(5, 10)
    np.testing.assert_allclose(cut.x, 1.5 * np.cos(angles))
    np.testing.assert_allclose(cut.y, 1.5 * np.sin(angles))


def test_no_return_at_all_gives_no_segment() -> None:
    cut = _cut(np.full(20, math.nan))
    assert cut.beams == []
    assert cut.x.size == 0


def test_one_point_is_one_segment() -> None:
    assert _cut(_ranges(10, a=(4, 4, 1.0))).beams == [[4]]


# --- dropouts ---------------------------------------------------------------------------------

OBJECT = (10, 29, 1.0)  # 20 beams at 1 m: 1.7 cm between points


@pytest.mark.parametrize("dropout", [math.nan, 0.0, -math.inf, 0.01])
def test_a_single_unknown_dropout_does_not_split(dropout: float) -> None:
    ranges = _ranges(60, a=OBJECT)
    ranges[20] = dropout
    expected = [b for b in range(10, 30) if b != 20]
    assert _cut(ranges, max_gap=2).beams == [expected]


def test_two_unknown_dropouts_do_not_split() -> None:
    ranges = _ranges(60, a=OBJECT)
    ranges[20:22] = math.nan
    assert _cut(ranges, max_gap=2).beams == [[*range(10, 20), *range(22, 30)]]


def test_three_unknown_dropouts_split() -> None:
    ranges = _ranges(60, a=OBJECT)
    ranges[20:23] = math.nan
    # The points on both sides are 7 cm apart (within 0.13 m): the split is the gap rule's.
    cut = _cut(ranges, max_gap=2)
    assert math.hypot(cut.x[10] - cut.x[9], cut.y[10] - cut.y[9]) < 0.13
    assert cut.beams == [list(range(10, 20)), list(range(23, 30))]


@pytest.mark.parametrize("dropout", [math.inf, 25.0])
def test_a_single_free_beam_splits(dropout: float) -> None:
    # +inf or beyond range_max: the beam saw free space, so it always ends a segment.
    ranges = _ranges(60, a=OBJECT)
    ranges[20] = dropout
    assert _cut(ranges, max_gap=2).beams == [list(range(10, 20)), list(range(21, 30))]


def test_a_free_beam_among_unknown_beams_splits() -> None:
    ranges = _ranges(60, a=OBJECT)
    ranges[20] = math.nan
    ranges[21] = math.inf
    assert _cut(ranges, max_gap=5).beams == [list(range(10, 20)), list(range(22, 30))]


def test_max_gap_zero_splits_at_any_dropout() -> None:
    ranges = _ranges(60, a=OBJECT)
    ranges[20] = math.nan
    assert _cut(ranges, max_gap=0).beams == [list(range(10, 20)), list(range(21, 30))]


def test_a_bridged_gap_still_needs_the_points_within_the_threshold() -> None:
    ranges = _ranges(60, a=(10, 19, 1.0), b=(21, 29, 1.5))
    ranges[20] = math.nan
    assert _cut(ranges, max_gap=2).beams == [list(range(10, 20)), list(range(21, 30))]


# --- filters ----------------------------------------------------------------------------------


def test_min_and_max_points_drop_segments() -> None:
    ranges = _ranges(100, a=(0, 1, 2.0), b=(10, 14, 3.0), c=(20, 49, 4.0))
    assert [len(b) for b in _cut(ranges).beams] == [2, 5, 30]
    assert _cut(ranges, min_points=3, max_points=10).beams == [list(range(10, 15))]
    assert [len(b) for b in _cut(ranges, min_points=2, max_points=30).beams] == [2, 5, 30]
    assert _cut(ranges, min_points=6, max_points=29).beams == []


def test_range_max_drops_far_segments_by_centroid() -> None:
    ranges = _ranges(100, a=(10, 14, 3.0), b=(20, 24, 7.0))
    assert _cut(ranges, range_max_m=6.0).beams == [list(range(10, 15))]
    assert len(_cut(ranges, range_max_m=7.0).beams) == 2
    assert _cut(ranges, range_max_m=2.9).beams == []


# --- 360-degree seam --------------------------------------------------------------------------

N_TURN = 360


def _turn(fill: float = math.inf, **spans: tuple[int, int, float]) -> NDArray[np.float32]:
    return _ranges(N_TURN, fill, **spans)


def test_object_across_the_seam_is_one_segment_in_scan_order() -> None:
    ranges = _turn(a=(357, 359, 2.0), b=(0, 2, 2.0), other=(100, 110, 3.0))
    cut = _cut(ranges, angle_min=-math.pi, full_circle=True)
    assert sorted(cut.beams) == [list(range(100, 111)), [357, 358, 359, 0, 1, 2]]
    seam = cut.beams.index([357, 358, 359, 0, 1, 2])
    a, b = sum(len(s) for s in cut.beams[:seam]), sum(len(s) for s in cut.beams[: seam + 1])
    # Consecutive points of the seam segment are neighbours on the circle (3.5 cm apart).
    steps = np.hypot(np.diff(cut.x[a:b]), np.diff(cut.y[a:b]))
    np.testing.assert_allclose(steps, 2.0 * 2.0 * math.sin(DEG / 2.0), rtol=1e-6)


def test_object_across_the_seam_of_a_partial_scan_is_two_segments() -> None:
    ranges = _turn(a=(357, 359, 2.0), b=(0, 2, 2.0))
    assert _cut(ranges, full_circle=False).beams == [[0, 1, 2], [357, 358, 359]]


def test_dropout_at_the_seam_is_bridged() -> None:
    ranges = _turn(a=(357, 359, 2.0), b=(0, 2, 2.0), other=(100, 110, 3.0))
    ranges[359] = math.nan
    ranges[0] = 0.0
    cut = _cut(ranges, full_circle=True, max_gap=2)
    assert [357, 358, 1, 2] in cut.beams


def test_free_beam_at_the_seam_splits() -> None:
    ranges = _turn(a=(357, 358, 2.0), b=(0, 2, 2.0), other=(100, 110, 3.0))
    # Beam 359 is +inf: free space between the two sides of the seam.
    cut = _cut(ranges, full_circle=True, max_gap=2)
    assert sorted(cut.beams) == [[0, 1, 2], list(range(100, 111)), [357, 358]]


def test_full_circle_without_a_break_is_one_segment() -> None:
    cut = _cut(np.full(N_TURN, 3.0), full_circle=True)
    assert cut.beams == [list(range(N_TURN))]


def test_full_circle_with_breaks_joins_the_run_across_the_seam() -> None:
    ranges = _turn(fill=3.0, near=(100, 199, 5.0))
    cut = _cut(ranges, full_circle=True)
    assert sorted(map(tuple, cut.beams)) == sorted(
        [tuple(range(100, 200)), (*range(200, 360), *range(100))]
    )


def test_full_circle_with_a_dropout_only_is_one_segment() -> None:
    ranges = np.full(N_TURN, 3.0, np.float32)
    ranges[50] = math.nan
    cut = _cut(ranges, full_circle=True)
    assert cut.beams == [[b for b in range(N_TURN) if b != 50]]


def test_full_circle_with_negative_increment() -> None:
    ranges = _turn(a=(357, 359, 2.0), b=(0, 2, 2.0), other=(100, 110, 3.0))
    cut = _cut(ranges, angle_min=math.pi, increment=-DEG, full_circle=True)
    assert sorted(cut.beams) == [list(range(100, 111)), [357, 358, 359, 0, 1, 2]]


# --- adaptive breakpoints ---------------------------------------------------------------------


def test_adaptive_keeps_far_sparse_points_that_a_fixed_jump_splits() -> None:
    # At 9 m, 1-degree beams are 15.7 cm apart: more than the 0.13 m jump distance.
    ranges = _ranges(90, far=(10, 39, 9.0))
    spacing = 2.0 * 9.0 * math.sin(DEG / 2.0)
    assert spacing > 0.13
    assert len(_cut(ranges, adaptive=False).beams) == 30
    assert _cut(ranges, adaptive=True).beams == [list(range(10, 40))]


def test_adaptive_splits_a_real_jump_at_long_range() -> None:
    ranges = _ranges(90, far=(10, 39, 9.0), near=(40, 59, 7.0))
    assert _cut(ranges, adaptive=True).beams == [list(range(10, 40)), list(range(40, 60))]


def test_adaptive_threshold_follows_borges_and_aldon() -> None:
    # D = r sin(dphi) / sin(lambda - dphi) + 3 sigma, with r the nearer range.
    r0, lam, noise = 4.0, math.radians(10.0), 0.01
    limit = r0 * math.sin(DEG) / math.sin(lam - DEG) + 3.0 * noise
    for jump, n_segments in ((limit - 0.01, 1), (limit + 0.01, 2)):
        c = math.cos(DEG)
        r1 = r0 * c + math.sqrt(jump**2 - r0**2 * (1.0 - c * c))
        assert len(_cut([r0, r1], adaptive=True, noise_m=noise).beams) == n_segments


def test_adaptive_floor_keeps_close_points_together() -> None:
    # Near the sensor the Borges-Aldon threshold (3.4 cm here) is below the 5 cm floor.
    r0 = 0.3
    c = math.cos(DEG)
    r1 = r0 * c + math.sqrt(0.04**2 - r0**2 * (1.0 - c * c))
    assert len(_cut([r0, r1], adaptive=True, noise_m=0.0, floor_m=0.05).beams) == 1
    assert len(_cut([r0, r1], adaptive=True, noise_m=0.0, floor_m=0.0).beams) == 2


def test_adaptive_splits_when_the_gap_angle_reaches_lambda() -> None:
    ranges = np.array([1.0, math.nan, math.nan, 1.0], np.float32)
    # 3 x 4 degrees >= lambda = 10 degrees: no surface seen that obliquely is one object.
    assert len(_cut(ranges, increment=math.radians(4.0), adaptive=True, max_gap=2).beams) == 2
    assert len(_cut(ranges, increment=math.radians(3.0), adaptive=True, max_gap=2).beams) == 1


# --- occlusion --------------------------------------------------------------------------------


def test_object_in_front_of_a_wall_is_not_occluded() -> None:
    ranges = _ranges(60, fill=5.0, leg=(20, 29, 2.0))
    cut = _cut(ranges)
    assert cut.beams == [list(range(20)), list(range(20, 30)), list(range(30, 60))]
    assert cut.occluded_before == [True, False, True]
    assert cut.occluded_after == [True, False, True]


def test_object_next_to_a_closer_object_is_occluded_on_that_side() -> None:
    ranges = _ranges(60, fill=5.0, back=(20, 29, 3.0), front=(30, 39, 2.0))
    cut = _cut(ranges)
    back = cut.beams.index(list(range(20, 30)))
    front = cut.beams.index(list(range(30, 40)))
    assert not cut.occluded_before[back]
    assert cut.occluded_after[back]
    assert not cut.occluded_before[front]
    assert not cut.occluded_after[front]


def test_scan_edges_occlude() -> None:
    ranges = _ranges(30, fill=5.0, left=(0, 4, 1.0), right=(25, 29, 1.0))
    cut = _cut(ranges)
    assert cut.beams[0] == list(range(5))
    assert cut.beams[-1] == list(range(25, 30))
    assert cut.occluded_before[0]
    assert not cut.occluded_after[0]
    assert not cut.occluded_before[-1]
    assert cut.occluded_after[-1]


@pytest.mark.parametrize(
    "no_return",
    [math.nan, math.inf, 0.0, 0.006, 25.0],
    ids=["nan", "inf", "zero", "error-code-below-range-min", "beyond-range-max"],
)
def test_no_return_neighbours_do_not_occlude(no_return: float) -> None:
    # A person in front of a wall out of range, and one whose background a tool blanked (the
    # leg_tracker training bags set it to 0.006 m), look like one in front of a wall in range.
    ranges = _ranges(30, a=(10, 14, 1.0))
    ranges[9] = ranges[15] = no_return
    cut = _cut(ranges, max_gap=0)
    assert cut.occluded_before == [False]
    assert cut.occluded_after == [False]


def test_too_close_neighbour_occludes() -> None:
    ranges = _ranges(30, a=(10, 14, 1.0))
    ranges[9] = -math.inf  # REP 117: something nearer than range_min
    cut = _cut(ranges, max_gap=0)
    assert cut.occluded_before == [True]
    assert cut.occluded_after == [False]


def test_full_circle_edges_wrap_for_occlusion() -> None:
    ranges = _turn(fill=5.0, a=(0, 4, 1.0), b=(355, 359, 3.0))
    cut = _cut(ranges, full_circle=True)
    a = cut.beams.index(list(range(5)))
    b = cut.beams.index(list(range(355, 360)))
    assert not cut.occluded_before[a]  # beam 359 is farther than beam 0
    assert not cut.occluded_after[a]
    assert not cut.occluded_before[b]
    assert cut.occluded_after[b]  # beam 0 is nearer than beam 359
