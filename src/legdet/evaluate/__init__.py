"""Evaluation of people detection and tracking: DROW-style AP, CLEAR-MOT, ground-truth readers."""

from legdet.evaluate.mot import MOT_THRESHOLD_M, ClearMot, clear_mot
from legdet.evaluate.people import AP_RADII_M, PrecisionRecall, precision_recall

__all__ = [
    "AP_RADII_M",
    "MOT_THRESHOLD_M",
    "ClearMot",
    "PrecisionRecall",
    "clear_mot",
    "precision_recall",
]
