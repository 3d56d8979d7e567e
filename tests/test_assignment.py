"""The compiled assignment gives scipy's answer: the same pairs in the same order, ties too."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.optimize
from numpy.typing import NDArray

from legdet.assignment import linear_sum_assignment


def _same_as_scipy(cost: NDArray[np.float64]) -> None:
    rows, cols, ok = linear_sum_assignment(cost)
    assert ok
    want_rows, want_cols = scipy.optimize.linear_sum_assignment(cost)
    np.testing.assert_array_equal(rows, want_rows)
    np.testing.assert_array_equal(cols, want_cols)


@pytest.mark.parametrize("shape", [(1, 1), (3, 3), (2, 5), (5, 2), (6, 6), (4, 7), (7, 4)])
def test_random_costs(shape: tuple[int, int]) -> None:
    rng = np.random.default_rng(sum(shape))
    for _ in range(100):
        _same_as_scipy(rng.exponential(8.0, shape))


@pytest.mark.parametrize("shape", [(3, 3), (4, 6), (6, 4), (8, 8)])
def test_tied_costs_choose_as_scipy(shape: tuple[int, int]) -> None:
    rng = np.random.default_rng(len(shape) * shape[0] + shape[1])
    for _ in range(200):
        _same_as_scipy(rng.integers(0, 3, shape).astype(np.float64))
    _same_as_scipy(np.ones(shape))  # constant: the identity


def test_forbidden_pairs() -> None:
    rng = np.random.default_rng(5)
    for _ in range(200):
        cost = rng.exponential(1.0, (5, 5))
        cost[rng.random((5, 5)) < 0.3] = np.inf
        rows, cols, ok = linear_sum_assignment(cost)
        try:
            want_rows, want_cols = scipy.optimize.linear_sum_assignment(cost)
        except ValueError:
            assert not ok
            assert rows.size == cols.size == 0
            continue
        assert ok
        np.testing.assert_array_equal(rows, want_rows)
        np.testing.assert_array_equal(cols, want_cols)


def test_empty_and_invalid_matrices() -> None:
    for shape in ((0, 0), (0, 3), (3, 0)):
        rows, cols, ok = linear_sum_assignment(np.zeros(shape))
        assert ok
        assert rows.size == cols.size == 0
    for bad in (np.nan, -np.inf):
        cost = np.ones((2, 2))
        cost[0, 1] = bad
        assert not linear_sum_assignment(cost)[2]
