from __future__ import annotations

import numpy as np
import pytest

from legdet.config import SegmentConfig, SimConfig
from legdet.segment import Segments, segment_scan
from legdet.sensors.laser import sensor
from legdet.sim.labels import label_segments, majority_objects
from legdet.sim.simulate import snapshot
from legdet.sim.world import ObjectClass, World

LEG, WALL, POLE = int(ObjectClass.LEG), int(ObjectClass.WALL), int(ObjectClass.POLE)


def _segments(sizes: list[int], scan_index: list[int], beams: list[int]) -> Segments:
    n = len(sizes)
    return Segments(
        x=np.zeros(sum(sizes)),
        y=np.zeros(sum(sizes)),
        beam=np.array(beams, np.int32),
        offsets=np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64),
        scan_index=np.array(scan_index, np.int64),
        occluded_before=np.zeros(n, bool),
        occluded_after=np.zeros(n, bool),
    )


def test_labels_on_a_known_scene() -> None:
    world = World.merge(
        [
            World.polyline([[5.0, -6.0], [5.0, 6.0]], object_id=0, kind=ObjectClass.WALL),
            # One person with the legs 60 cm apart...
            World.circle(2.0, -0.9, 0.06, object_id=1, kind=ObjectClass.LEG),
            World.circle(2.0, -0.3, 0.06, object_id=2, kind=ObjectClass.LEG),
            # ...and one with the legs touching.
            World.circle(3.0, 0.70, 0.06, object_id=3, kind=ObjectClass.LEG),
            World.circle(3.0, 0.82, 0.06, object_id=4, kind=ObjectClass.LEG),
        ]
    )
    exact = SimConfig(mixed_pixel_prob=0.0, dropout_prob=0.0)
    scan, ids, classes = snapshot(world, sensor("sick_lms200"), exact, np.random.default_rng(1))
    seg = segment_scan(scan, SegmentConfig())
    labels = label_segments(seg, ids[None, :], classes[None, :])
    best, share = majority_objects(seg, ids[None, :])
    by_object = {
        int(b): (int(label), float(s)) for b, label, s in zip(best, labels, share, strict=True)
    }
    assert by_object[1] == (1, 1.0)
    assert by_object[2] == (1, 1.0)
    merged = [
        i
        for i in range(seg.n_segments)
        if set(ids[seg.beam[seg.offsets[i] : seg.offsets[i + 1]]]) == {3, 4}
    ]
    assert len(merged) == 1
    assert labels[merged[0]] == -1
    walls = best == 0
    assert walls.sum() >= 2  # the legs' shadows cut the wall
    assert (labels[walls] == 0).all()
    assert sorted(labels.tolist()).count(1) == 2


@pytest.mark.parametrize(
    ("kinds", "label"),
    [
        ([LEG] * 10, 1),
        ([LEG] * 8 + [WALL] * 2, 1),  # 80 % of one leg: pure enough
        ([LEG] * 7 + [WALL] * 3, -1),
        ([WALL] * 8 + [LEG] * 2, 0),  # 20 % leg: not a leg
        ([WALL] * 7 + [LEG] * 3, -1),
        ([WALL] * 5 + [POLE] * 5, 0),
    ],
    ids=["leg", "leg-80", "leg-70", "wall-80", "wall-70", "wall-pole"],
)
def test_purity_rule(kinds: list[int], label: int) -> None:
    ids = np.array([[7 if k == LEG else 20 + k for k in kinds]], np.int32)
    classes = np.array([kinds], np.int8)
    seg = _segments([10], [0], list(range(10)))
    assert label_segments(seg, ids, classes).tolist() == [label]


def test_two_legs_in_one_segment_are_ambiguous() -> None:
    ids = np.array([[1] * 5 + [2] * 5], np.int32)
    classes = np.full((1, 10), LEG, np.int8)
    seg = _segments([10], [0], list(range(10)))
    assert label_segments(seg, ids, classes).tolist() == [-1]
    best, share = majority_objects(seg, ids)
    assert share.tolist() == [0.5]
    assert best[0] in (1, 2)


def test_labels_follow_scan_index_and_beams() -> None:
    # Scan 0 sees a leg at beams 2..4; scan 1 sees a wall there and the leg at beams 6..8.
    ids = np.full((2, 10), -1, np.int32)
    classes = np.zeros((2, 10), np.int8)
    ids[0, 2:5], classes[0, 2:5] = 5, LEG
    ids[1, 2:5], classes[1, 2:5] = 0, WALL
    ids[1, 6:9], classes[1, 6:9] = 5, LEG
    seg = _segments([3, 3, 3], [0, 1, 1], [2, 3, 4, 2, 3, 4, 6, 7, 8])
    assert label_segments(seg, ids, classes).tolist() == [1, 0, 1]
    best, share = majority_objects(seg, ids)
    assert best.tolist() == [5, 0, 5]
    assert share.tolist() == [1.0, 1.0, 1.0]


def test_no_segments_give_no_labels() -> None:
    labels = label_segments(Segments.empty(), np.zeros((1, 5), np.int32), np.zeros((1, 5), np.int8))
    assert labels.shape == (0,)
    assert labels.dtype == np.int8


def test_merged_legs_of_one_person_are_a_leg_with_person_ids() -> None:
    # Two leg objects (ids 1, 2) in one segment: one person (label 1) or two people (label -1).
    ids = np.array([[1] * 5 + [2] * 5], np.int32)
    classes = np.full((1, 10), LEG, np.int8)
    seg = _segments([10], [0], list(range(10)))
    same = np.zeros((1, 10), np.int32)
    two = np.array([[0] * 5 + [1] * 5], np.int32)
    assert label_segments(seg, ids, classes, beam_person=same).tolist() == [1]
    assert label_segments(seg, ids, classes, beam_person=two).tolist() == [-1]


def test_a_skirt_blob_is_a_leg() -> None:
    ids = np.full((1, 10), 9, np.int32)
    classes = np.full((1, 10), int(ObjectClass.LEGS_MERGED), np.int8)
    seg = _segments([10], [0], list(range(10)))
    assert label_segments(seg, ids, classes).tolist() == [1]
