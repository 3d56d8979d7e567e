"""Person detection scored as in the DROW and DR-SPAAM benchmarks: AP at a radius, peak F1, EER.

Predictions (positions with scores) and ground-truth people of the same scans
(:class:`~legdet.results.positions.ScanPositions`, paired by
:func:`legdet.evaluate.truth.align`) are compared at an association radius, 0.3 m and 0.5 m in
DR-SPAAM (:data:`AP_RADII_M`):

1. **Per scan, matching.** With the detections of a scan whose score is at least a threshold,
   the true positives are the largest number of (detection, person) pairs at most ``radius_m``
   apart, each detection and each person used once: the Hungarian algorithm
   (:func:`legdet.assignment.linear_sum_assignment`, scipy's algorithm) on a cost of 0 within
   the radius and 1 beyond,
   exactly as DR-SPAAM's ``prec_rec_2d`` (so the count, not the distances, is what is optimised).
   The other detections of the scan are false positives, the other people false negatives.
2. **Precision-recall curve.** The threshold goes down through every distinct score; at each,
   the counts of all scans are summed: precision ``TP / (TP + FP)``, recall
   ``TP / (number of people)``. Tied scores enter together (DR-SPAAM adds tied detections one at
   a time, in sort order; grouping them makes the curve independent of that order).
3. **AP** is the area under the curve by the trapezoidal rule over recall, as DR-SPAAM's
   ``sklearn.metrics.auc(recall, precision)``, with one point added: ``(recall 0, precision of
   the first point)``, so that a perfect detector scores 1 (DR-SPAAM starts the area at the first
   point's recall, which lowers every AP by that point's ``recall * precision``, at most
   ``1 / number of people``). No precision envelope (interpolation) is applied.
4. **Peak F1** is the largest ``2 P R / (P + R)`` over the curve's points, **EER** (equal error
   rate) the mean of precision and recall at the point where they are closest, among the points
   with at least one true positive, as DR-SPAAM's ``peakf1`` and ``eer``.

Scans with detections but nobody in the ground truth count their detections as false
positives. Ground truth with nobody in it has no recall and is an error; predictions with no
detection at all give AP, peak F1 and EER of 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from legdet.assignment import linear_sum_assignment
from legdet.errors import DataFileError
from legdet.results.positions import ScanPositions

__all__ = ["AP_RADII_M", "PrecisionRecall", "precision_recall"]

AP_RADII_M = (0.3, 0.5)
"""The association radii of DROW / DR-SPAAM's AP (m)."""


@dataclass(frozen=True)
class PrecisionRecall:
    """The precision-recall curve of person detections at one association radius.

    Attributes:
        radius_m: Association radius (m).
        threshold: Each distinct score, highest first, shape (k,).
        precision: Precision with the detections at or above each threshold, shape (k,).
        recall: Recall at each threshold, shape (k,).
        n_truth: Ground-truth people in all scans.
        n_predictions: Detections in all scans.
        n_scans: Scans compared.
        ap: Area under the curve (see the module docstring).
        peak_f1: Largest F1 over the curve.
        peak_f1_threshold: Threshold of the peak F1 (1 when there are no detections).
        eer: Equal error rate: precision = recall.
    """

    radius_m: float
    threshold: NDArray[np.float64]
    precision: NDArray[np.float64]
    recall: NDArray[np.float64]
    n_truth: int
    n_predictions: int
    n_scans: int
    ap: float
    peak_f1: float
    peak_f1_threshold: float
    eer: float

    def as_dict(self) -> dict[str, float | int]:
        """Return the scalar figures, for JSON."""
        return {
            "radius_m": self.radius_m,
            "ap": self.ap,
            "peak_f1": self.peak_f1,
            "peak_f1_threshold": self.peak_f1_threshold,
            "eer": self.eer,
            "n_truth": self.n_truth,
            "n_predictions": self.n_predictions,
            "n_scans": self.n_scans,
        }


def _true_positive_steps(
    det_xy: NDArray[np.float64], truth_xy: NDArray[np.float64], radius_m: float
) -> NDArray[np.int64]:
    """Return, for detections in descending score order, how many true positives each adds.

    Entry j is ``TP(first j + 1 detections) - TP(first j)``, TP the largest matching within
    the radius; it is 0 or 1.
    """
    n_det = det_xy.shape[0]
    steps = np.zeros(n_det, np.int64)
    if n_det == 0 or truth_xy.shape[0] == 0:
        return steps
    distance = np.linalg.norm(truth_xy[:, None, :] - det_xy[None, :, :], axis=2)
    too_far = (distance > radius_m).astype(np.float64)  # cost 1 beyond the radius, 0 within
    matched = 0
    for j in range(n_det):
        if matched == truth_xy.shape[0] or too_far[:, j].all():
            continue  # every person taken, or this detection reaches nobody: no gain
        rows, cols, _ = linear_sum_assignment(
            np.ascontiguousarray(too_far[:, : j + 1], dtype=np.float64)
        )
        now = int(np.count_nonzero(too_far[rows, cols] == 0.0))
        steps[j] = now - matched
        matched = now
    return steps


def precision_recall(
    predictions: ScanPositions, truth: ScanPositions, radius_m: float
) -> PrecisionRecall:
    """Compute the precision-recall curve, AP, peak F1 and EER at one association radius.

    Args:
        predictions: Detected positions with scores, scan ``k`` paired with scan ``k`` of
            ``truth`` (see :func:`legdet.evaluate.truth.align`).
        truth: Ground-truth positions (laser frame, m).
        radius_m: Largest distance between a detection and the person it finds (m).

    Returns:
        The curve and its figures.

    Raises:
        DataFileError: If the two do not have the same number of scans, the ground truth has
            nobody in it, or the radius is not positive.
    """
    if not radius_m > 0.0:
        msg = f"precision-recall: radius_m {radius_m}; expected > 0"
        raise DataFileError(msg)
    if predictions.n_scans != truth.n_scans:
        msg = (
            f"precision-recall: {predictions.n_scans} prediction scans but {truth.n_scans} "
            "ground-truth scans; pair them first (legdet.evaluate.truth.align)"
        )
        raise DataFileError(msg)
    if truth.n == 0:
        msg = f"precision-recall: the ground truth of {truth.n_scans} scans has nobody in it"
        raise DataFileError(msg)
    steps = np.zeros(predictions.n, np.int64)
    for k in range(predictions.n_scans):
        rows = np.arange(predictions.of(k).start, predictions.of(k).stop)
        rows = rows[np.argsort(-predictions.score[rows], kind="stable")]
        steps[rows] = _true_positive_steps(predictions.xy[rows], truth.xy[truth.of(k)], radius_m)
    order = np.argsort(-predictions.score, kind="stable")
    score = predictions.score[order]
    tp = np.cumsum(steps[order])
    accepted = np.arange(1, order.size + 1)
    last_of_group = np.flatnonzero(np.r_[score[1:] != score[:-1], True]) if order.size else order
    tp, accepted, threshold = tp[last_of_group], accepted[last_of_group], score[last_of_group]
    precision = tp / accepted
    recall = tp / truth.n
    ap = peak_f1 = eer = 0.0
    peak_threshold = 1.0
    if tp.size:
        ap = float(np.trapezoid(np.r_[precision[0], precision], np.r_[0.0, recall]))
        f1 = 2.0 * precision * recall / np.maximum(precision + recall, 1e-16)
        best = int(np.argmax(f1))
        peak_f1, peak_threshold = float(f1[best]), float(threshold[best])
        found = np.flatnonzero(tp > 0)
        if found.size:
            closest = found[np.argmin(np.abs(precision[found] - recall[found]))]
            eer = float((precision[closest] + recall[closest]) / 2.0)
    return PrecisionRecall(
        radius_m=float(radius_m),
        threshold=threshold,
        precision=precision,
        recall=recall,
        n_truth=truth.n,
        n_predictions=predictions.n,
        n_scans=truth.n_scans,
        ap=ap,
        peak_f1=peak_f1,
        peak_f1_threshold=peak_threshold,
        eer=eer,
    )
