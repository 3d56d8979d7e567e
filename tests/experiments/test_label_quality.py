"""Auto-label quality against the simulator's truth."""

from __future__ import annotations

import numpy as np
import pytest

from legdet.config import Config
from legdet.errors import FeatureError
from legdet.experiments.label_quality import (
    LabelQuality,
    autolabel_with_quality,
    compare_labels,
    label_quality,
    legs_in_view,
    quality_markdown,
    quality_recordings,
    recording_pairs,
)
from legdet.pipeline import extract_features
from legdet.sim.camera import IMAGE_DELAY_S, perturb_calibration, sim_calibration
from legdet.sim.recording import Recording
from legdet.sim.scenarios import make_scenario
from legdet.sim.simulate import simulate

IDEAL = Config().with_overrides(
    "autolabel",
    keypoint_noise_px=0.0,
    keypoint_miss_prob=0.0,
    person_miss_prob=0.0,
    false_people_per_frame=0.0,
)


@pytest.fixture(scope="module")
def recordings() -> list[Recording]:
    return quality_recordings(45, seed=3)


def test_pairs_carry_the_truth_at_the_image_time(recordings: list[Recording]) -> None:
    recording = recordings[1]  # the group: 25 people
    calibration = sim_calibration()
    pairs = list(recording_pairs(recording, calibration))
    assert len(pairs) == recording.n_scans
    scan, frame = pairs[2]
    assert scan.stamp == pytest.approx(recording.stamp[2])
    assert frame.stamp == pytest.approx(recording.stamp[2] + IMAGE_DELAY_S)
    assert frame.truth is not None
    assert frame.truth.shape == (25, 4, 3)
    assert frame.image.shape == (480, 640, 3)
    assert not frame.image.any()  # blank unless rendered
    _, drawn = next(iter(recording_pairs(recording, calibration, render=True)))
    assert drawn.image.std() > 10.0


def test_legs_in_view_are_true_legs_in_the_image(recordings: list[Recording]) -> None:
    recording = recordings[1]
    config = Config()
    segments, _ = extract_features(recording.scans(), config, source="sim", recording="group")
    calibration = sim_calibration()
    seen = legs_in_view(recording, segments, calibration)
    assert seen.shape == (segments.n_segments,)
    assert 0 < seen.sum() < segments.n_segments
    # Every leg in view projects into the image.
    cx, cy = segments.centroids()
    _, inside = calibration.project_scan_points(cx[seen], cy[seen])
    assert inside.all()
    # A camera turned round sees none of them.
    behind = sim_calibration(yaw_deg=180.0)
    assert not legs_in_view(recording, segments, behind).any()


def test_counts_follow_the_labels() -> None:
    auto = np.array([1, 1, 1, 0, 0, -1, 1], np.int8)
    truth = np.array([1, 0, -1, 1, 0, 1, 1], np.int8)
    view = np.array([True, False, False, True, False, True, False])
    q = compare_labels(auto, truth, view, scans=2)
    assert (q.auto_legs, q.true_legs, q.false_legs, q.ambiguous_legs) == (4, 2, 1, 1)
    assert (q.legs_in_view, q.legs_found) == (3, 1)
    assert (q.negatives, q.wrong_negatives, q.unknown) == (2, 1, 1)
    assert q.precision == pytest.approx(2 / 3)
    assert q.recall == pytest.approx(1 / 3)
    assert q.negative_error == pytest.approx(0.5)
    doubled = q + q
    assert doubled.auto_legs == 8
    assert doubled.precision == q.precision
    assert doubled.as_dict()["recall"] == pytest.approx(1 / 3)
    empty = compare_labels(np.zeros(0, np.int8), np.zeros(0, np.int8), np.zeros(0, bool), 0)
    assert (empty.precision, empty.recall, empty.negative_error) == (1.0, 0.0, 0.0)
    table = quality_markdown([("tiny", q), ("none", empty)])
    assert "| tiny | 2 | 0.6667 | 0.3333 | 0.5000 (1) |" in table
    assert "| none | 0 | n/a | n/a | n/a (0) |" in table
    with pytest.raises(FeatureError, match="one row per segment"):
        compare_labels(auto, truth[:3], view, 2)


def test_an_ideal_pose_model_gives_precise_labels(recordings: list[Recording]) -> None:
    q = label_quality(recordings, IDEAL)
    assert q.scans == sum(r.n_scans for r in recordings)
    assert q.legs_in_view > 50
    assert q.precision >= 0.98
    assert q.recall >= 0.85
    assert q.negative_error <= 0.02
    assert q.negatives > 20


def test_a_bad_calibration_loses_the_legs(recordings: list[Recording]) -> None:
    true = sim_calibration()
    good = label_quality(recordings, IDEAL, calibration=true)
    # The labeller believes the camera 6 deg turned and 25 cm away from where it is.
    bad = label_quality(
        recordings,
        IDEAL,
        calibration=true,
        labeller_calibration=perturb_calibration(true, 6.0, 0.25, seed=1),
    )
    assert bad.legs_in_view == good.legs_in_view  # the truth does not depend on the labeller
    assert bad.recall < good.recall - 0.3
    assert bad.true_legs < good.true_legs
    assert bad.precision < good.precision  # and some of what it calls legs are not
    assert bad.negative_error > good.negative_error


def test_tables_line_up_with_the_truth(recordings: list[Recording]) -> None:
    recording = simulate(make_scenario("random", 5, 6), Config().sim)
    auto, truth, quality = autolabel_with_quality(recording, Config(), seed=2)
    assert auto.n_rows == truth.n_rows == quality.segments
    np.testing.assert_array_equal(auto.x, truth.x)
    assert set(np.unique(truth.label)) <= {-1, 0, 1}
    assert quality.auto_legs == int(np.sum(auto.label == 1))
    again, _, _ = autolabel_with_quality(recording, Config(), seed=2)
    np.testing.assert_array_equal(again.label, auto.label)  # seeded
    assert isinstance(quality, LabelQuality)
