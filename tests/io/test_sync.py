"""Pairing scans and images by stamp: nearest first, one to one, the rest counted."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from legdet.errors import DataFileError
from legdet.io.sync import pair_by_stamp


def test_each_scan_gets_its_nearest_image_within_the_tolerance() -> None:
    scans = [0.0, 0.1, 0.2, 0.3]
    images = [0.01, 0.115, 0.26, 0.5]
    result = pair_by_stamp(scans, images, 0.05)
    np.testing.assert_array_equal(result.scan, [0, 1, 3])
    np.testing.assert_array_equal(result.image, [0, 1, 2])
    np.testing.assert_allclose(result.offset_s, [0.01, 0.015, -0.04])
    np.testing.assert_array_equal(result.unmatched_scans, [2])
    np.testing.assert_array_equal(result.unmatched_images, [3])
    assert result.n_pairs == 3


def test_an_image_is_used_for_one_scan_only() -> None:
    # two scans race for one image: the nearer wins, the other stays unmatched
    result = pair_by_stamp([1.00, 1.02], [1.015], 0.05)
    np.testing.assert_array_equal(result.scan, [1])
    np.testing.assert_array_equal(result.unmatched_scans, [0])
    assert result.unmatched_images.size == 0


def test_a_scan_losing_its_nearest_image_takes_the_next_one() -> None:
    result = pair_by_stamp([1.00, 1.02], [0.97, 1.015], 0.05)
    np.testing.assert_array_equal(result.scan, [0, 1])
    np.testing.assert_array_equal(result.image, [0, 1])


def test_stamps_in_any_order_and_ties_go_to_the_earlier_scan() -> None:
    result = pair_by_stamp([2.0, 1.0, 1.5], [1.25, 1.875], 0.25)
    np.testing.assert_array_equal(result.scan, [0, 1])
    np.testing.assert_array_equal(result.image, [1, 0])
    np.testing.assert_array_equal(result.unmatched_scans, [2])


def test_the_tolerance_is_inclusive_and_nothing_beyond_it_pairs() -> None:
    assert pair_by_stamp([0.0], [0.25], 0.25).n_pairs == 1
    result = pair_by_stamp([0.0, 1.0], [0.5], 0.25)
    assert result.n_pairs == 0
    np.testing.assert_array_equal(result.unmatched_scans, [0, 1])
    np.testing.assert_array_equal(result.unmatched_images, [0])


def test_empty_lists() -> None:
    result = pair_by_stamp([], [0.0, 1.0], 0.1)
    assert result.n_pairs == 0
    np.testing.assert_array_equal(result.unmatched_images, [0, 1])
    assert pair_by_stamp([0.0], [], 0.1).unmatched_scans.tolist() == [0]


def test_non_finite_stamps_are_refused() -> None:
    with pytest.raises(DataFileError, match=r"image stamp 1 is nan"):
        pair_by_stamp([0.0], [0.0, float("nan")], 0.1)


@given(
    st.lists(st.floats(0, 10, allow_nan=False), max_size=30),
    st.lists(st.floats(0, 10, allow_nan=False), max_size=30),
    st.floats(0.001, 1.0),
)
def test_every_scan_and_image_is_paired_once_or_counted(
    scans: list[float], images: list[float], tolerance: float
) -> None:
    result = pair_by_stamp(scans, images, tolerance)
    assert sorted([*result.scan.tolist(), *result.unmatched_scans.tolist()]) == list(
        range(len(scans))
    )
    assert sorted([*result.image.tolist(), *result.unmatched_images.tolist()]) == list(
        range(len(images))
    )
    assert (np.abs(result.offset_s) <= tolerance).all()
    # no unmatched scan and unmatched image could have been paired
    s = np.asarray(scans)[result.unmatched_scans]
    i = np.asarray(images)[result.unmatched_images]
    assert not (np.abs(s[:, None] - i[None, :]) <= tolerance).any()
