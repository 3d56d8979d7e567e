"""Person-level AP, peak F1 and EER: cases worked by hand, and a plain DROW evaluator."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pytest
from numpy.typing import ArrayLike, NDArray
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


def _drow_reference(
    det_frame: NDArray[np.int64],
    det_xy: NDArray[np.float64],
    det_score: NDArray[np.float64],
    gt_frame: NDArray[np.int64],
    gt_xy: NDArray[np.float64],
    radius: float,
) -> dict[str, float | NDArray[np.float64]]:
    """The DROW rule written plainly over flat per-detection arrays, as DR-SPAAM takes them.

    For every distinct score, highest first: per frame, the detections at or above it and the
    people are matched by the Hungarian algorithm (scipy) on a cost of 1 beyond the radius and
    0 within; matched pairs within the radius are true positives. Curve, area (trapezoids from
    recall 0 at the first precision), peak F1 and EER from those points.
    """
    frames = np.union1d(det_frame, gt_frame)
    precision, recall, thresholds = [], [], []
    for t in sorted(set(det_score.tolist()), reverse=True):
        tp = n_det = 0
        for f in frames.tolist():
            d = det_xy[(det_frame == f) & (det_score >= t)]
            g = gt_xy[gt_frame == f]
            n_det += len(d)
            if len(d) and len(g):
                dist = np.sqrt(((g[:, None, :] - d[None, :, :]) ** 2).sum(axis=2))
                rows, cols = linear_sum_assignment((dist > radius).astype(float))
                tp += int((dist[rows, cols] <= radius).sum())
        precision.append(tp / n_det)
        recall.append(tp / len(gt_xy))
        thresholds.append(t)
    p, r = np.array(precision), np.array(recall)
    if p.size == 0:
        return {"ap": 0.0, "peak_f1": 0.0, "peak_f1_threshold": 1.0, "eer": 0.0, "p": p, "r": r}
    r_from_0, p_from_0 = np.r_[0.0, r], np.r_[p[0], p]
    ap = float(np.sum((r_from_0[1:] - r_from_0[:-1]) * (p_from_0[1:] + p_from_0[:-1]) / 2))
    with np.errstate(invalid="ignore"):
        f1 = np.where(p + r > 0, 2 * p * r / (p + r), 0.0)
    found = np.flatnonzero(r > 0)
    eer = 0.0
    if found.size:
        k = found[np.argmin(np.abs(p[found] - r[found]))]
        eer = float((p[k] + r[k]) / 2)
    best = int(np.argmax(f1))
    return {
        "ap": ap,
        "peak_f1": float(f1[best]),
        "peak_f1_threshold": thresholds[best],
        "eer": eer,
        "p": p,
        "r": r,
    }


def _random_case(
    rng: np.random.Generator,
) -> tuple[list[NDArray[np.float64]], list[NDArray[np.float64]], list[NDArray[np.float64]]]:
    """People, and detections near some of them plus false alarms; some scans have nobody."""
    gt_xy, det_xy, det_score = [], [], []
    for _ in range(int(rng.integers(1, 15))):
        g = rng.uniform(0, 4, (int(rng.integers(0, 5)) * int(rng.random() < 0.7), 2))
        near = g[rng.random(len(g)) < 0.7]
        false = rng.uniform(0, 4, (int(rng.integers(0, 4)), 2))
        d = np.vstack([near + rng.normal(0, rng.choice([0.1, 0.3]), near.shape), false])
        gt_xy.append(g)
        det_xy.append(d)
        det_score.append(rng.uniform(size=len(d)).round(int(rng.choice([1, 2, 6]))))  # ties
    return gt_xy, det_xy, det_score


def test_ap_and_peak_f1_equal_a_plain_drow_evaluator_on_random_cases() -> None:
    rng = np.random.default_rng(15)
    n_cases = 0
    while n_cases < 200:
        gt_xy, det_xy, det_score = _random_case(rng)
        if sum(len(g) for g in gt_xy) == 0:
            continue
        n_cases += 1
        truth, pred = positions(gt_xy), positions(det_xy, det_score)
        flat = (pred.scan_of, pred.xy, pred.score, truth.scan_of, truth.xy)
        for radius in AP_RADII_M:
            ours, theirs = precision_recall(pred, truth, radius), _drow_reference(*flat, radius)
            np.testing.assert_allclose(ours.precision, theirs["p"], rtol=0, atol=1e-12)
            np.testing.assert_allclose(ours.recall, theirs["r"], rtol=0, atol=1e-12)
            for name in ("ap", "peak_f1", "peak_f1_threshold", "eer"):
                assert getattr(ours, name) == pytest.approx(theirs[name], rel=0, abs=1e-12)
            if ours.recall.size:  # DR-SPAAM's own area starts at the first point's recall
                area = np.trapezoid(ours.precision, ours.recall)
                assert ours.ap - area == pytest.approx(ours.recall[0] * ours.precision[0])


def test_unannotated_scans_lower_ap_as_an_evaluator_over_every_scan_says() -> None:
    # the case: truth rows only where somebody is. Evaluated over the listed scans
    # only, the false alarms of the other scans vanish; over every scan they count.
    rng = np.random.default_rng(7)
    gt_xy, det_xy, det_score = _random_case(rng)
    gt_xy = [g if len(g) else rng.uniform(0, 4, (1, 2)) for g in gt_xy]
    empty = [np.zeros((0, 2)) for _ in range(5)]
    false = [rng.uniform(0, 4, (2, 2)) for _ in range(5)]
    every = positions(gt_xy + empty), positions(det_xy + false, det_score + [np.full(2, 0.99)] * 5)
    listed = positions(gt_xy), positions(det_xy, det_score)
    all_scans = precision_recall(every[1], every[0], 0.5)
    some_scans = precision_recall(listed[1], listed[0], 0.5)
    assert all_scans.ap < some_scans.ap
    reference = _drow_reference(
        every[1].scan_of, every[1].xy, every[1].score, every[0].scan_of, every[0].xy, 0.5
    )
    assert all_scans.ap == pytest.approx(reference["ap"], rel=0, abs=1e-12)
