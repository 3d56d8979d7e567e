"""Several lasers joined in one frame: legs kept, a person seen twice reported once."""

from __future__ import annotations

import numpy as np
import pytest

from legdet.config import DetectConfig
from legdet.detect.lasers import LaserMerger, merge_detections
from legdet.errors import LegdetError
from legdet.results.detections import Detections, Legs, People


def _seen(
    people_xy: list[tuple[float, float]], p: float, stamp: float, frame: str = "base"
) -> Detections:
    """Each person on two legs 0.1 m to either side."""
    xy = np.array(people_xy, np.float64).reshape(-1, 2)
    n = xy.shape[0]
    legs = Legs(
        np.repeat(xy[:, 0], 2),
        np.repeat(xy[:, 1], 2) + np.tile([0.1, -0.1], n),
        np.full(2 * n, p),
        np.arange(2 * n),
    )
    people = People(
        xy[:, 0], xy[:, 1], np.full(n, p), np.arange(0, 2 * n, 2), np.arange(1, 2 * n, 2)
    )
    return Detections(stamp, frame, 0, 2 * n + 3, legs, people)


def test_a_person_seen_by_two_lasers_is_reported_once() -> None:
    a = _seen([(1.0, 0.0), (3.0, 3.0)], 0.6, 1.0)
    b = _seen([(1.1, 0.05), (-2.0, 0.0)], 0.9, 1.02)
    merged, duplicates = merge_detections([a, b], "base", 0.35)
    assert duplicates == 1
    assert merged.legs.n == 8  # every leg stays
    assert merged.n_segments == a.n_segments + b.n_segments
    assert (merged.stamp, merged.frame_id) == (1.0, "base")
    kept = sorted(zip(merged.people.x.tolist(), merged.people.y.tolist(), strict=True))
    assert kept == [(-2.0, 0.0), (1.1, 0.05), (3.0, 3.0)]  # the more probable of the pair
    # leg indices point into the joined legs
    for x, left, right in zip(
        merged.people.x, merged.people.left_leg, merged.people.right_leg, strict=True
    ):
        assert merged.legs.x[left] == pytest.approx(x)
        assert merged.legs.x[right] == pytest.approx(x)


def test_people_of_one_laser_never_merge() -> None:
    a = _seen([(1.0, 0.0), (1.1, 0.0)], 0.6, 1.0)
    merged, duplicates = merge_detections([a], "base", 0.35)
    assert (merged.people.n, duplicates) == (2, 0)


def test_merge_errors() -> None:
    with pytest.raises(LegdetError, match="no detections"):
        merge_detections([], "base", 0.3)
    with pytest.raises(LegdetError, match="frame 'laser'; expected 'base'"):
        merge_detections([_seen([], 0.5, 0.0, "laser")], "base", 0.3)


def test_merger_joins_the_nearest_scan_of_each_laser_once() -> None:
    config = DetectConfig(merge_window_s=0.05)
    merger: LaserMerger[str] = LaserMerger(["/a", "/b"], "base", config)
    assert merger.add("/a", _seen([(1.0, 0.0)], 0.5, 1.00), "a0") is None
    assert merger.add("/b", _seen([(1.0, 0.0)], 0.9, 1.01), "b0") is None  # after, in the window
    out = merger.add("/a", _seen([(5.0, 0.0)], 0.5, 1.10), "a1")
    assert out is not None
    item, joined = out
    assert item == "a0"
    assert (joined.people.n, joined.legs.n) == (1, 4)
    assert merger.n_duplicates == 1
    # b0 joined a0: it is not used again; a1 has no b scan within 0.05 s
    last = merger.finish()
    assert last is not None
    assert last[0] == "a1"
    assert last[1].legs.n == 2
    assert merger.finish() is None
    assert merger.n_joined == {"/a": 2, "/b": 1}
    with pytest.raises(LegdetError, match="laser '/c'"):
        merger.add("/c", _seen([], 0.5, 0.0), "c")
