"""Segment labels from per-beam ground truth: what each segment's points hit.

With ``purity`` (default 0.8):

* **1, a leg**: at least ``purity`` of the segment's points hit the legs of one and the same
  person: one leg, both legs of that person merged into one segment (feet together), or the single
  blob of a long skirt or coat. These are what a leg detector must fire on; pairing legs into people
  comes later.
* **0, not a leg**: at most ``1 - purity`` of its points hit any person.
* **-1, ambiguous**: anything between (legs of two people in one segment, a leg merged with a chair
  leg or a wall, mixed pixels between a leg and the background). Left out of training.

Without per-beam person ids, each leg object counts as its own person (one leg per label).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from legdet.config import Config
from legdet.features.table import FeatureTable
from legdet.jit import compiled
from legdet.pipeline import extract_features
from legdet.segment.segments import Segments
from legdet.sim.recording import Recording
from legdet.sim.world import ObjectClass

__all__ = ["PERSON_CLASSES", "label_segments", "labelled_features", "majority_objects"]

PERSON_CLASSES = (ObjectClass.LEG, ObjectClass.LEGS_MERGED)
"""Object classes that are part of a person at laser height."""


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


def _per_point(segments: Segments, per_beam: NDArray[np.generic]) -> NDArray[np.generic]:
    scan_of_point = np.repeat(segments.scan_index, segments.sizes)
    return per_beam[scan_of_point, segments.beam]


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
    return _majority(_per_point(segments, beam_ids).astype(np.int64), segments.offsets)


def label_segments(
    segments: Segments,
    beam_ids: NDArray[np.int32],
    beam_classes: NDArray[np.int8],
    purity: float = 0.8,
    beam_person: NDArray[np.int32] | None = None,
) -> NDArray[np.int8]:
    """Label segments 1 (leg), 0 (not a leg) or -1 (ambiguous) from what their beams hit.

    Args:
        segments: Segments of a batch of scans.
        beam_ids: Object id hit by each beam, shape (n_scans, n_beams).
        beam_classes: ObjectClass hit by each beam, shape (n_scans, n_beams).
        purity: Share of points that must hit one person (or nobody) for a clear label.
        beam_person: Person hit by each beam (-1 none), shape (n_scans, n_beams); without it each
            leg object is its own person.

    Returns:
        Label per segment, shape (n_segments,).
    """
    if segments.n_segments == 0:
        return np.zeros(0, np.int8)
    is_person = np.isin(beam_classes, np.array(PERSON_CLASSES, np.int8))
    owner = beam_person if beam_person is not None else np.where(is_person, beam_ids, -1)
    owner = np.where(is_person, owner, -1)
    point_owner = _per_point(segments, owner).astype(np.int64)
    starts = segments.offsets[:-1]
    person_share = np.add.reduceat((point_owner >= 0).astype(np.float64), starts) / segments.sizes
    # The most common person among the points, and its share of all points.
    best, share = _majority(np.where(point_owner >= 0, point_owner, -1), segments.offsets)
    labels = np.full(segments.n_segments, -1, np.int8)
    labels[person_share <= 1.0 - purity + 1e-9] = 0  # "at most", despite rounding of 1 - purity
    labels[(best >= 0) & (share >= purity)] = 1
    return labels


def labelled_features(recording: Recording, config: Config) -> FeatureTable:
    """Segment a simulated recording and label its segments from the ground truth.

    Args:
        recording: The recording.
        config: Segmentation and feature settings.

    Returns:
        The feature table, labelled; its metadata names the scenario, seed and sensor.
    """
    segments, table = extract_features(
        recording.scans(), config, source="sim", recording=recording.scenario
    )
    labels = label_segments(
        segments, recording.hit_id, recording.hit_class, beam_person=recording.beam_person()
    )
    meta = {
        **table.metadata,
        "scenario": recording.scenario,
        "seed": str(recording.seed),
        "sensor": recording.sensor_name,
    }
    return replace(table.with_labels(labels), metadata=meta)
