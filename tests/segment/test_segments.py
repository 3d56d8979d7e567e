from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from legdet.errors import ScanError
from legdet.segment import Segments


def _fields(**overrides: Any) -> dict[str, Any]:
    fields: dict[str, Any] = {
        "x": [0.0, 1.0, 2.0, 3.0, 4.0],
        "y": [0.0, 0.0, 1.0, 1.0, 1.0],
        "beam": [3, 4, 7, 8, 9],
        "offsets": [0, 2, 5],
        "scan_index": [0, 0],
        "occluded_before": [True, False],
        "occluded_after": [False, True],
    }
    fields.update(overrides)
    return fields


def test_valid_segments() -> None:
    seg = Segments(**_fields())
    assert seg.n_segments == 2
    np.testing.assert_array_equal(seg.sizes, [2, 3])
    x, y = seg.points_of(1)
    np.testing.assert_array_equal(x, [2.0, 3.0, 4.0])
    np.testing.assert_array_equal(y, [1.0, 1.0, 1.0])
    cx, cy = seg.centroids()
    np.testing.assert_allclose(cx, [0.5, 3.0])
    np.testing.assert_allclose(cy, [0.0, 1.0])
    assert seg.beam.dtype == np.int32
    assert seg.offsets.dtype == np.int64
    assert seg.occluded_before.dtype == np.bool_


def test_arrays_are_read_only_copies() -> None:
    x = np.arange(5.0)
    seg = Segments(**_fields(x=x))
    x[0] = 9.0
    assert seg.x[0] == 0.0
    for name in ("x", "y", "beam", "offsets", "scan_index", "occluded_before", "occluded_after"):
        assert not getattr(seg, name).flags.writeable, name


@pytest.mark.parametrize(
    ("field", "value"),
    [("x", [0.0, 1.0]), ("y", [0.0] * 6), ("beam", [1, 2, 3, 4])],
)
def test_point_arrays_of_different_lengths_are_rejected(field: str, value: list[float]) -> None:
    with pytest.raises(ScanError, match="x, y, beam differ in length"):
        Segments(**_fields(**{field: value}))


@pytest.mark.parametrize(
    "offsets",
    [
        [1, 2, 5],  # does not start at 0
        [0, 2, 4],  # does not end at the point count
        [0, 2, 6],  # runs past the points
        [0, 2, 2, 5],  # an empty segment
        [0, 3, 2, 5],  # falls
        [],  # nothing at all
    ],
)
def test_bad_offsets_are_rejected(offsets: list[int]) -> None:
    n = max(len(offsets) - 1, 0)
    with pytest.raises(ScanError, match="offsets must rise strictly from 0 to 5"):
        Segments(
            **_fields(
                offsets=offsets,
                scan_index=[0] * n,
                occluded_before=[False] * n,
                occluded_after=[False] * n,
            )
        )


@pytest.mark.parametrize("field", ["scan_index", "occluded_before", "occluded_after"])
def test_per_segment_arrays_of_wrong_length_are_rejected(field: str) -> None:
    with pytest.raises(ScanError, match=f"{field} has 3 values for 2 segments"):
        Segments(**_fields(**{field: [0, 0, 0]}))


def test_empty() -> None:
    seg = Segments.empty()
    assert seg.n_segments == 0
    assert seg.x.size == 0
    cx, cy = seg.centroids()
    assert cx.size == cy.size == 0


def test_concatenate_offsets_and_scan_index() -> None:
    a = Segments(**_fields(scan_index=[0, 0]))
    b = Segments(
        **_fields(
            x=[7.0, 8.0, 9.0],
            y=[1.0, 2.0, 3.0],
            beam=[0, 1, 2],
            offsets=[0, 3],
            scan_index=[0],
            occluded_before=[False],
            occluded_after=[False],
        )
    )
    joined = Segments.concatenate([a, b, a], [0, 4, 5])
    np.testing.assert_array_equal(joined.offsets, [0, 2, 5, 8, 10, 13])
    np.testing.assert_array_equal(joined.scan_index, [0, 0, 4, 5, 5])
    np.testing.assert_array_equal(joined.x, [*a.x, *b.x, *a.x])
    np.testing.assert_array_equal(joined.beam, [*a.beam, *b.beam, *a.beam])
    np.testing.assert_array_equal(joined.occluded_before, [True, False, False, True, False])
    np.testing.assert_array_equal(joined.occluded_after, [False, True, False, False, True])
    x, _ = joined.points_of(2)
    np.testing.assert_array_equal(x, [7.0, 8.0, 9.0])


def test_concatenate_nothing_is_empty() -> None:
    assert Segments.concatenate([], []).n_segments == 0


def test_from_kernel_wraps_read_only() -> None:
    seg = Segments.from_kernel(
        np.array([5, 6], np.int32),
        np.array([[1.0, 2.0], [3.0, 4.0]]),
        np.array([0, 2], np.int64),
        np.array([[True], [False]]),
    )
    np.testing.assert_array_equal(seg.x, [1.0, 2.0])
    np.testing.assert_array_equal(seg.y, [3.0, 4.0])
    np.testing.assert_array_equal(seg.scan_index, [0])
    assert seg.occluded_before.tolist() == [True]
    assert seg.occluded_after.tolist() == [False]
    assert not seg.x.flags.writeable
    assert not seg.beam.flags.writeable
