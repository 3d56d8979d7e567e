"""Person-level AP, peak F1 and EER, against cases worked by hand and a brute-force definition."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pytest
from numpy.typing import ArrayLike
from scipy.optimize import linear_sum_assignment

from legdet.errors import DataFileError
from legdet.evaluate.people import AP_RADII_M, precision_recall
from legdet.results.positions import ScanPositions


def positions(xy: Sequence[ArrayLike], score: Sequence[ArrayLike] | None = None) -> ScanPositions:
    n = len(xy)
    return ScanPositions.from_scans(list(range(n)), [0.1 * k for k in range(n)], xy, score)


def test_the_radii_are_drow_s() -> None:
    assert AP_RADII_M == (0.3, 0.5)


def test_a_perfect_detector_scores_one() -> None:
    # 2 scans x 2 people, every person found; scores 0.9, 0.8 | 0.7, 0.6.
    # Curve: recall 1/4, 2/4, 3/4, 1 at precision 1; with (0, 1) in front the area is 1.
    truth = positions([[[0, 0], [2, 0]], [[0, 1], [2, 1]]])
    pred = positions(
        [[[0.0, 0.0], [2.0, 0.1]], [[0.05, 1.0], [2.0, 1.0]]], [[0.9, 0.8], [0.7, 0.6]]
    )
    pr = precision_recall(pred, truth, 0.3)
    np.testing.assert_allclose(pr.recall, [0.25, 0.5, 0.75, 1.0])
    np.testing.assert_allclose(pr.precision, 1.0)
    np.testing.assert_allclose(pr.threshold, [0.9, 0.8, 0.7, 0.6])
    assert pr.ap == pytest.approx(1.0)
    assert pr.peak_f1 == pytest.approx(1.0)
    assert pr.peak_f1_threshold == pytest.approx(0.6)
    assert pr.eer == pytest.approx(1.0)
    assert (pr.n_truth, pr.n_predictions, pr.n_scans) == (4, 4, 2)


def test_a_false_positive_ranked_first() -> None:
    # 1 scan, people at (0,0) and (2,0); a false positive at (5,0) scores 0.9, the two true
    # detections 0.8 and 0.7.
    #   threshold 0.9: TP 0, FP 1 -> P 0,   R 0
    #   threshold 0.8: TP 1, FP 1 -> P 1/2, R 1/2
    #   threshold 0.7: TP 2, FP 1 -> P 2/3, R 1
    # AP, trapezoids over recall from (0, 0): 0 + 1/2 (0 + 1/2) / 2 + 1/2 (1/2 + 2/3) / 2
    #   = 1/8 + 7/24 = 5/12.
    # F1: 0, 1/2, 2 (2/3) / (5/3) = 4/5 -> peak 0.8 at threshold 0.7.
    # EER: among points with TP > 0, P = R = 1/2 at 0.8 -> 0.5.
    truth = positions([[[0, 0], [2, 0]]])
    pred = positions([[[5, 0], [0, 0], [2, 0]]], [[0.9, 0.8, 0.7]])
    pr = precision_recall(pred, truth, 0.5)
    np.testing.assert_allclose(pr.precision, [0.0, 0.5, 2 / 3])
    np.testing.assert_allclose(pr.recall, [0.0, 0.5, 1.0])
    assert pr.ap == pytest.approx(5 / 12)
    assert pr.peak_f1 == pytest.approx(0.8)
    assert pr.peak_f1_threshold == pytest.approx(0.7)
    assert pr.eer == pytest.approx(0.5)


def test_the_radius_decides_a_hit() -> None:
    # one person, one detection 0.4 m away: a miss and a false positive at 0.3 m, a hit at 0.5 m
    truth = positions([[[1, 0]]])
    pred = positions([[[1.4, 0]]], [[0.9]])
    assert precision_recall(pred, truth, 0.3).ap == 0.0
    assert precision_recall(pred, truth, 0.5).ap == pytest.approx(1.0)


def test_the_matching_finds_the_most_pairs_not_the_nearest() -> None:
    # people at 0 and 0.5 on x; detection A at 0.28 (0.28 and 0.22 from them), B at 0.7 (0.2 from
    # the second only). Nearest-first would give A the second person and leave B a false
    # positive; the largest matching pairs A with the first and B with the second: TP 2.
    truth = positions([[[0.0, 0.0], [0.5, 0.0]]])
    pred = positions([[[0.28, 0.0], [0.7, 0.0]]], [[0.9, 0.8]])
    pr = precision_recall(pred, truth, 0.3)
    np.testing.assert_allclose(pr.recall, [0.5, 1.0])
    np.testing.assert_allclose(pr.precision, [1.0, 1.0])


def test_tied_scores_enter_together() -> None:
    # a hit and a false positive with the same score: one point, P 1/2, R 1; AP = 1 * 1/2.
    truth = positions([[[0, 0]]])
    pred = positions([[[0, 0], [3, 0]]], [[0.5, 0.5]])
    pr = precision_recall(pred, truth, 0.3)
    np.testing.assert_allclose(pr.threshold, [0.5])
    assert pr.ap == pytest.approx(0.5)


def test_detections_in_empty_scans_are_false_positives() -> None:
    # scan 0: one person found (0.9); scan 1: nobody, one detection (0.8).
    # Points: (R 1, P 1) then (R 1, P 1/2); AP = 1 (the last step adds no recall); F1 peak 1.
    truth = positions([[[0, 0]], np.zeros((0, 2))])
    pred = positions([[[0, 0]], [[1, 1]]], [[0.9], [0.8]])
    pr = precision_recall(pred, truth, 0.3)
    np.testing.assert_allclose(pr.precision, [1.0, 0.5])
    assert pr.ap == pytest.approx(1.0)
    assert pr.peak_f1_threshold == pytest.approx(0.9)


def test_no_detections_score_zero() -> None:
    truth = positions([[[0, 0]]])
    pr = precision_recall(positions([np.zeros((0, 2))]), truth, 0.3)
    assert (pr.ap, pr.peak_f1, pr.eer) == (0.0, 0.0, 0.0)
    assert pr.threshold.size == 0


def test_errors() -> None:
    truth = positions([[[0, 0]]])
    with pytest.raises(DataFileError, match="has nobody in it"):
        precision_recall(truth, positions([np.zeros((0, 2))]), 0.3)
    with pytest.raises(DataFileError, match="1 prediction scans but 2 ground-truth scans"):
        precision_recall(truth, positions([[[0, 0]], [[0, 0]]]), 0.3)
    with pytest.raises(DataFileError, match="radius_m 0"):
        precision_recall(truth, truth, 0.0)


def _brute_force(
    pred: ScanPositions, truth: ScanPositions, radius: float
) -> list[tuple[float, float]]:
    """(precision, recall) at each distinct score, recounting every scan from scratch."""
    points = []
    for t in sorted(set(pred.score.tolist()), reverse=True):
        tp = fp = 0
        for k in range(truth.n_scans):
            d = pred.xy[pred.of(k)][pred.score[pred.of(k)] >= t]
            g = truth.xy[truth.of(k)]
            matched = 0
            if len(d) and len(g):
                far = np.linalg.norm(g[:, None] - d[None], axis=2) > radius
                r, c = linear_sum_assignment(far)
                matched = int((~far[r, c]).sum())
            tp += matched
            fp += len(d) - matched
        points.append((tp / (tp + fp), tp / truth.n))
    return points


def test_the_curve_equals_the_definition_on_random_scenes() -> None:
    rng = np.random.default_rng(0)
    gt_xy, det_xy, det_score = [], [], []
    for _ in range(20):
        g = rng.uniform(0, 4, (int(rng.integers(0, 5)), 2))
        near = g[rng.random(len(g)) < 0.7]
        d = np.vstack(
            [near + rng.normal(0, 0.2, near.shape), rng.uniform(0, 4, (int(rng.integers(0, 3)), 2))]
        )
        gt_xy.append(g)
        det_xy.append(d)
        det_score.append(rng.uniform(size=len(d)).round(2))  # rounding makes ties
    truth, pred = positions(gt_xy), positions(det_xy, det_score)
    for radius in AP_RADII_M:
        pr = precision_recall(pred, truth, radius)
        expected = np.array(_brute_force(pred, truth, radius))
        np.testing.assert_allclose(pr.precision, expected[:, 0])
        np.testing.assert_allclose(pr.recall, expected[:, 1])
        r = np.r_[0.0, expected[:, 1]]
        p = np.r_[expected[0, 0], expected[:, 0]]
        assert pr.ap == pytest.approx(float(np.sum(np.diff(r) * (p[1:] + p[:-1]) / 2)))
