"""The labelling rule on hand-built scenes: a camera 0.7 m above the laser, legs, walls, boxes."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pytest
from numpy.typing import NDArray

from legdet.autolabel.keypoints import Keypoints
from legdet.autolabel.rule import (
    label_scan,
    laser_height_warning,
    reference_fraction,
    segment_shape_ok,
    segment_view,
)
from legdet.config import AutolabelConfig
from legdet.segment import Segments
from legdet.sensors.camera import Calibration, Camera, Extrinsics, look_rotation

LASER_HEIGHT_M = 0.3
CAL = Calibration(
    Camera.from_fov(640, 480, 70.0),
    Extrinsics.from_mount((0.0, 0.0, 0.7), look_rotation(pitch=np.radians(12.0))),
    laser_height_m=LASER_HEIGHT_M,
)
CONFIG = AutolabelConfig()
Leg = tuple[float, float]


def arc(cx: float, cy: float, r: float = 0.06, n: int = 7) -> NDArray[np.float64]:
    """The laser's view of a leg: the near half of a circle around (cx, cy)."""
    a = np.arctan2(cy, cx) + np.pi + np.linspace(-1.0, 1.0, n)
    return np.column_stack([cx + r * np.cos(a), cy + r * np.sin(a)])


def line(x0: float, y0: float, x1: float, y1: float, n: int = 15) -> NDArray[np.float64]:
    return np.column_stack([np.linspace(x0, x1, n), np.linspace(y0, y1, n)])


def segments(parts: Sequence[NDArray[np.float64]]) -> Segments:
    points = np.concatenate(parts) if parts else np.zeros((0, 2))
    sizes = [len(p) for p in parts]
    n = len(parts)
    return Segments(
        x=points[:, 0],
        y=points[:, 1],
        beam=np.arange(points.shape[0], dtype=np.int32),
        offsets=np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64),
        scan_index=np.zeros(n, np.int64),
        occluded_before=np.zeros(n, bool),
        occluded_after=np.zeros(n, bool),
    )


def pixel(x: float, y: float, height_m: float) -> NDArray[np.float64]:
    """Pixel of the laser-frame point (x, y) at a height above the floor."""
    uv, _ = CAL.project(np.array([[x, y, height_m - LASER_HEIGHT_M]]))
    point: NDArray[np.float64] = uv[0]
    return point


def people(
    legs: Sequence[tuple[Leg, Leg]],
    confidence: Sequence[float] | None = None,
    score: Sequence[float] | None = None,
) -> Keypoints:
    """Keypoints of people standing with their legs at the given laser-frame positions."""
    n = len(legs)
    xy = np.zeros((n, 17, 2))
    conf = np.zeros((n, 17), np.float32)
    for p, pair in enumerate(legs):
        c = 0.9 if confidence is None else confidence[p]
        for side, (x, y) in enumerate(pair):
            xy[p, 13 + side] = pixel(x, y, 0.5)
            xy[p, 15 + side] = pixel(x, y, 0.08)
            xy[p, 11 + side] = pixel(x, y, 0.9)
        conf[p, 11:17] = c
    scores = np.asarray([0.9] * n if score is None else score, np.float32)
    return Keypoints(xy, conf, scores)


LEFT, RIGHT = (3.0, 0.12), (3.0, -0.12)


def test_two_legs_a_wall_and_a_segment_out_of_view() -> None:
    segs = segments(
        [arc(*LEFT), arc(*RIGHT), line(5.0, -1.2, 5.0, -0.6), arc(1.0, 3.0), line(2, 5, 6, 5)]
    )
    result = label_scan(segs, people([(LEFT, RIGHT)]), CAL, CONFIG)
    np.testing.assert_array_equal(result.label, [1, 1, 0, -1, -1])
    np.testing.assert_array_equal(result.in_view, [True, True, True, False, False])
    np.testing.assert_array_equal(result.leg_segment, [[0, 1]])
    assert (result.leg_distance_m < 0.05).all()
    assert (result.leg_distance_px > 0).all()
    assert not result.uncertain[0]
    counts = result.counts()
    assert (counts["legs"], counts["negatives"], counts["unknown"]) == (2, 1, 2)
    assert counts["legs_matched"] == 2


def test_nobody_in_the_image_makes_all_segments_in_view_negatives() -> None:
    segs = segments([arc(*LEFT), arc(*RIGHT), arc(0.5, 4.0)])
    result = label_scan(segs, Keypoints.empty(), CAL, CONFIG)
    np.testing.assert_array_equal(result.label, [0, 0, -1])
    assert result.leg_segment.shape == (0, 2)


def test_a_scan_without_segments() -> None:
    result = label_scan(segments([]), people([(LEFT, RIGHT)]), CAL, CONFIG)
    assert result.label.size == 0
    np.testing.assert_array_equal(result.leg_segment, [[-1, -1]])
    assert result.uncertain[0]


def test_segments_cut_by_the_image_border_or_with_the_foot_below_it_are_unknown() -> None:
    near = 1.0  # the floor below a segment at 1 m is below the image's bottom row
    segs = segments([arc(near, 0.0), line(3.0, 0.0, 3.0, 4.0, 30), arc(*LEFT)])
    view = segment_view(segs, CAL, CONFIG)
    np.testing.assert_array_equal(view.in_view, [False, False, True])
    result = label_scan(segs, Keypoints.empty(), CAL, CONFIG)
    np.testing.assert_array_equal(result.label, [-1, -1, 0])


def test_the_paper_rule_takes_the_nearest_segment_within_the_threshold() -> None:
    # keypoints 0.1 m to the side of the laser's legs: still matched; 0.5 m: not
    shifted = ((3.0, 0.22), (3.0, -0.02))
    assert (
        label_scan(segments([arc(*LEFT), arc(*RIGHT)]), people([shifted]), CAL, CONFIG).label[0]
        == 1
    )
    far = ((3.0, 0.62), (3.0, 0.42))
    config = CONFIG.model_copy(update={"ignore_zones": False})
    result = label_scan(segments([arc(*LEFT), arc(*RIGHT)]), people([far]), CAL, config)
    np.testing.assert_array_equal(result.label, [0, 0])


def test_a_wide_segment_near_the_reference_is_not_a_leg() -> None:
    # a wall segment at the legs' distance: its nearest point is close, the rest is not
    segs = segments([line(3.0, 0.15, 3.0, 1.0)])
    config = CONFIG.model_copy(update={"ignore_zones": False})
    result = label_scan(segs, people([((3.0, 0.16), (3.0, 0.4))]), CAL, config)
    np.testing.assert_array_equal(result.label, [0])


@pytest.mark.parametrize("match_point", ["nearest", "centroid"])
def test_both_distance_measures_label_the_legs(match_point: str) -> None:
    config = CONFIG.model_copy(update={"match_point": match_point})
    result = label_scan(segments([arc(*LEFT), arc(*RIGHT)]), people([(LEFT, RIGHT)]), CAL, config)
    np.testing.assert_array_equal(result.label, [1, 1])


def test_feet_together_in_one_segment_is_one_leg_segment_for_both_legs() -> None:
    together = np.concatenate([arc(3.0, 0.06), arc(3.0, -0.06)])
    result = label_scan(segments([together]), people([((3.0, 0.06), (3.0, -0.06))]), CAL, CONFIG)
    np.testing.assert_array_equal(result.label, [1])
    np.testing.assert_array_equal(result.leg_segment, [[0, 0]])
    assert not result.uncertain[0]


def test_one_to_one_matching_gives_each_leg_its_own_segment() -> None:
    # both references nearer the left leg; the optimal assignment still uses both segments
    legs = ((3.0, 0.12), (3.0, 0.02))
    result = label_scan(segments([arc(*LEFT), arc(*RIGHT)]), people([legs]), CAL, CONFIG)
    np.testing.assert_array_equal(result.label, [1, 1])
    assert set(result.leg_segment[0].tolist()) == {0, 1}


def test_a_leg_hidden_behind_another_person_is_not_matched() -> None:
    # person A at 2.5 m; person B 1 m behind, left leg hidden by A's right leg in the scan
    a = ((2.5, 0.12), (2.5, -0.12))
    b = ((3.5, -0.17), (3.5, -0.55))
    segs = segments([arc(*a[0]), arc(*a[1]), arc(*b[1]), line(6.0, -2.0, 6.0, 1.0, 40)])
    result = label_scan(segs, people([a, b]), CAL, CONFIG)
    np.testing.assert_array_equal(result.label[:3], [1, 1, 1])
    np.testing.assert_array_equal(result.leg_segment, [[0, 1], [-1, 2]])
    np.testing.assert_array_equal(result.uncertain, [False, True])


def test_the_depth_check_keeps_a_box_in_front_of_a_person_from_becoming_a_leg() -> None:
    # a bin (radius 0.12) at 3 m hides the legs of a person standing at 3.5 m from the laser;
    # the pose model still reports the person's knees and ankles
    box = arc(3.0, 0.0, r=0.12, n=11)
    person = ((3.5, 0.1), (3.5, -0.1))
    keypoints = people([person])
    no_zones = CONFIG.model_copy(update={"ignore_zones": False})
    unchecked = no_zones.model_copy(update={"depth_check": False})
    assert label_scan(segments([box]), keypoints, CAL, unchecked).label[0] == 1
    assert label_scan(segments([box]), keypoints, CAL, no_zones).label[0] == 0
    # with ignore zones the person, whose legs were not found in the scan, is uncertain
    result = label_scan(segments([box]), keypoints, CAL, CONFIG)
    assert result.label[0] == -1
    assert result.ignored[0]


def test_a_low_confidence_person_gets_an_ignore_zone_instead_of_forced_negatives() -> None:
    person = ((4.0, 0.6), (4.0, 0.35))
    segs = segments([arc(*person[0]), arc(*person[1]), arc(*LEFT), arc(*RIGHT)])
    keypoints = people([person, (LEFT, RIGHT)], confidence=[0.2, 0.9])
    result = label_scan(segs, keypoints, CAL, CONFIG)
    np.testing.assert_array_equal(result.label, [-1, -1, 1, 1])
    np.testing.assert_array_equal(result.ignored, [True, True, False, False])
    np.testing.assert_array_equal(result.leg_valid, [[False, False], [True, True]])
    np.testing.assert_array_equal(result.uncertain, [True, False])
    off = CONFIG.model_copy(update={"ignore_zones": False})
    np.testing.assert_array_equal(label_scan(segs, keypoints, CAL, off).label, [0, 0, 1, 1])


def test_a_person_with_a_low_score_is_uncertain() -> None:
    segs = segments([arc(*LEFT), arc(*RIGHT), line(5.0, -2.0, 5.0, -1.4)])
    result = label_scan(segs, people([(LEFT, RIGHT)], score=[0.1]), CAL, CONFIG)
    np.testing.assert_array_equal(result.label, [-1, -1, 0])
    assert result.uncertain[0]


def test_the_other_half_of_a_split_leg_is_unknown_not_negative() -> None:
    # the right leg is cut in two segments; the part not matched is within the ignore margin
    right = arc(*RIGHT, n=9)
    segs = segments([arc(*LEFT), right[:5], right[5:] + np.array([0.0, -0.05])])
    result = label_scan(segs, people([(LEFT, RIGHT)]), CAL, CONFIG)
    assert result.label[0] == 1
    assert sorted(result.label[1:].tolist()) == [-1, 1]


def test_reference_fraction_follows_the_laser_height() -> None:
    assert reference_fraction(CONFIG, 0.3) == pytest.approx((0.3 - 0.08) / (0.5 - 0.08))
    assert reference_fraction(CONFIG, 2.0) == 1.0
    assert reference_fraction(CONFIG, 0.0) == 0.0
    assert reference_fraction(CONFIG.model_copy(update={"reference_fraction": 0.5}), 0.1) == 0.5


def test_people_far_away_are_matched_with_the_same_metric_threshold() -> None:
    # pixel distances shrink with range; the metric threshold still matches a person at 7 m
    legs = ((7.0, 0.12), (7.0, -0.12))
    result = label_scan(segments([arc(*legs[0]), arc(*legs[1])]), people([legs]), CAL, CONFIG)
    np.testing.assert_array_equal(result.label, [1, 1])
    assert (result.leg_distance_px < 2.0).all()


def hide(keypoints: Keypoints, person: int, index: int) -> Keypoints:
    """The keypoints with one of them not found (confidence 0, a misleading position)."""
    conf = keypoints.confidence.copy()
    xy = keypoints.xy.copy()
    conf[person, index] = 0.0
    xy[person, index] = (5.0, 5.0)
    return Keypoints(xy, conf, keypoints.score)


def test_a_leg_with_a_hidden_knee_is_placed_by_its_ankle() -> None:
    keypoints = hide(people([(LEFT, RIGHT)]), 0, 13)  # left knee
    segs = segments([arc(*LEFT), arc(*RIGHT)])
    result = label_scan(segs, keypoints, CAL, CONFIG)
    np.testing.assert_array_equal(result.label, [1, 1])
    np.testing.assert_allclose(result.reference_uv[0, 0], keypoints.xy[0, 15])
    paper = CONFIG.model_copy(update={"min_leg_keypoints": 2})
    result = label_scan(segs, keypoints, CAL, paper)
    np.testing.assert_array_equal(result.leg_valid, [[False, True]])
    np.testing.assert_array_equal(result.label, [-1, 1])  # the person is uncertain: a zone


def test_a_leg_with_a_hidden_ankle_borrows_the_other_legs_shin() -> None:
    keypoints = hide(people([(LEFT, RIGHT)]), 0, 15)  # left ankle
    segs = segments([arc(*LEFT), arc(*RIGHT)])
    result = label_scan(segs, keypoints, CAL, CONFIG)
    np.testing.assert_array_equal(result.label, [1, 1])
    # with both ankles hidden no leg is placed
    neither = hide(keypoints, 0, 16)
    result = label_scan(segs, neither, CAL, CONFIG)
    assert not result.leg_valid.any()
    np.testing.assert_array_equal(result.label, [-1, -1])


def test_keypoints_not_found_are_never_used_whatever_the_threshold() -> None:
    keypoints = hide(hide(people([(LEFT, RIGHT)]), 0, 13), 0, 15)
    config = CONFIG.model_copy(update={"min_keypoint_confidence": 0.0})
    result = label_scan(segments([arc(*LEFT), arc(*RIGHT)]), keypoints, CAL, config)
    np.testing.assert_array_equal(result.leg_valid, [[False, True]])


def jacket(cx: float, cy: float, width: float = 0.65, n: int = 25) -> NDArray[np.float64]:
    """A laser above the knees: a shallow arc across a person's coat, ``width`` wide."""
    t = np.linspace(-0.5, 0.5, n)
    return np.column_stack([cx - 0.1 * np.cos(np.pi * t), cy + width * t])


def test_the_shape_check_refuses_a_coat_and_counts_its_person() -> None:
    segs = segments([jacket(3.0, 0.0), line(5.0, -1.2, 5.0, -0.6)])
    person = people([((3.0, 0.0), (3.0, -0.01))])
    unchecked = label_scan(segs, person, CAL, CONFIG.model_copy(update={"shape_check": False}))
    assert unchecked.label[0] == 1  # what the rule did before: a 0.65 m slice is "a leg"
    result = label_scan(segs, person, CAL, CONFIG)
    np.testing.assert_array_equal(result.label, [-1, 0])
    np.testing.assert_array_equal(result.shape_refused, [True])
    assert result.counts()["shape_refused_people"] == 1
    legs = segments([arc(*LEFT), arc(*RIGHT)])
    matched = label_scan(legs, people([(LEFT, RIGHT)]), CAL, CONFIG)
    assert matched.counts()["shape_refused_people"] == 0
    np.testing.assert_array_equal(matched.label, [1, 1])


def test_segment_shapes_against_the_configured_range() -> None:
    segs = segments([arc(*LEFT), jacket(3.0, 0.0, 0.5), jacket(3.0, 0.0), line(3, 0, 3, 0.01, 3)])
    np.testing.assert_array_equal(segment_shape_ok(segs, CONFIG), [True, True, False, False])
    wide = CONFIG.model_copy(update={"leg_max_width_m": 0.7, "leg_max_extent_m": 0.62})
    np.testing.assert_array_equal(segment_shape_ok(segs, wide), [True, True, False, False])
    wide = wide.model_copy(update={"leg_max_extent_m": 0.8})
    np.testing.assert_array_equal(segment_shape_ok(segs, wide), [True, True, True, False])


def test_the_laser_above_the_knees_is_warned_about() -> None:
    assert laser_height_warning(CAL, CONFIG) is None
    high = Calibration(CAL.camera, CAL.extrinsics, laser_height_m=0.95)
    warning = laser_height_warning(high, CONFIG)
    assert warning is not None
    assert warning.startswith("the calibration puts the laser 0.95 m above the floor, above knee")


@pytest.mark.parametrize("match_point", ["nearest", "centroid"])
def test_the_match_point_is_where_the_distance_was_measured(match_point: str) -> None:
    segs = segments([arc(*LEFT), arc(*RIGHT), line(5.0, -1.2, 5.0, -0.6)])
    # compared at knee height, 0.2 m above the scan plane
    config = CONFIG.model_copy(update={"match_point": match_point, "reference_fraction": 1.0})
    result = label_scan(segs, people([(LEFT, RIGHT)]), CAL, config)
    assert result.leg_matched.all()
    measured = np.hypot(*(result.match_uv - result.reference_uv).transpose(2, 0, 1))
    np.testing.assert_allclose(measured, result.leg_distance_px, atol=1e-9)
    # at the reference height, not at the scan plane: the scan-plane points lie lower in the image
    scan_plane, _ = CAL.project_scan_points(segs.x, segs.y)
    assert (result.match_uv[0, :, 1] < scan_plane[:14, 1].min()).all()
