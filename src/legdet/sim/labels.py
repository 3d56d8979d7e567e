"""Segment labels from per-beam ground truth: what each segment's points hit.

A segment is a leg (label 1) when at least ``purity`` of its points hit one and the same leg, and
not a leg (label 0) when at most ``1 - purity`` of its points hit any leg. Anything between (two
legs merged into one segment, a leg merged with a table leg or a wall) is ambiguous (label -1) and
is left out of training.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from legdet.jit import compiled
from legdet.segment.segments import Segments
from legdet.sim.world import ObjectClass

__all__ = ["label_segments", "majority_objects"]


@compiled
def _majority(
    point_ids: NDArray[np.int64], offsets: NDArray[np.int64]
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    n_seg = offsets.size - 1
    best_id = np.full(n_seg, -1, np.int64)
    share = np.zeros(n_seg, np.float64)
    for s in range(n_seg):
        ids = np.sort(point_ids[offsets[s] : offsets[s + 1]])
        run = 1
        best = 0
        for i in range(ids.size):
            if i > 0 and ids[i] == ids[i - 1]:
                run += 1
            else:
                run = 1
            if run > best:
                best = run
                best_id[s] = ids[i]
        share[s] = best / ids.size
    return best_id, share


def majority_objects(
    segments: Segments, beam_ids: NDArray[np.int32]
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Find, for each segment, the object most of its points hit and the share of those points.

    Args:
        segments: Segments of a batch of scans.
        beam_ids: Object id hit by each beam of each scan, shape (n_scans, n_beams).

    Returns:
        Majority object id (n_segments,) and the fraction of the segment's points that hit it.
    """
    scan_of_point = np.repeat(segments.scan_index, segments.sizes)
    point_ids = beam_ids[scan_of_point, segments.beam].astype(np.int64)
    return _majority(point_ids, segments.offsets)


def label_segments(
    segments: Segments,
    beam_ids: NDArray[np.int32],
    beam_classes: NDArray[np.int8],
    purity: float = 0.8,
) -> NDArray[np.int8]:
    """Label segments 1 (leg), 0 (not a leg) or -1 (ambiguous) from what their beams hit.

    Args:
        segments: Segments of a batch of scans.
        beam_ids: Object id hit by each beam, shape (n_scans, n_beams).
        beam_classes: ObjectClass hit by each beam, shape (n_scans, n_beams).
        purity: Share of points that must hit one leg (or no leg) for a clear label.

    Returns:
        Label per segment, shape (n_segments,).
    """
    if segments.n_segments == 0:
        return np.zeros(0, np.int8)
    scan_of_point = np.repeat(segments.scan_index, segments.sizes)
    is_leg = beam_classes[scan_of_point, segments.beam] == ObjectClass.LEG
    leg_share = np.add.reduceat(is_leg.astype(np.float64), segments.offsets[:-1]) / segments.sizes
    best_id, share = majority_objects(segments, beam_ids)
    is_majority_leg = np.isin(best_id, beam_ids[beam_classes == ObjectClass.LEG])
    labels = np.full(segments.n_segments, -1, np.int8)
    labels[leg_share <= 1.0 - purity] = 0
    labels[is_majority_leg & (share >= purity)] = 1
    return labels
