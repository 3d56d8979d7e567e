"""Tracks: the checked constructor and the tracker's fast one give the same, read-only tracks."""

from __future__ import annotations

from dataclasses import fields

import numpy as np
import pytest

from legdet.errors import LegdetError
from legdet.results import Tracks


def _same(a: Tracks, b: Tracks) -> None:
    for f in fields(Tracks):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            assert x.dtype == y.dtype
            assert x.shape == y.shape
            np.testing.assert_array_equal(x, y)
            assert not x.flags.writeable
            assert not y.flags.writeable
        else:
            assert x == y


@pytest.mark.parametrize("n", [0, 1, 3])
def test_from_kernel_equals_the_checked_constructor(n: int) -> None:
    rng = np.random.default_rng(n)
    state = rng.normal(size=(4, n))
    probability = rng.uniform(0, 1, n).astype(np.float32)
    cov = rng.normal(size=(n, 2, 2))
    counts = np.stack([np.arange(n) + 5, np.arange(n), np.zeros(n, np.int64)]).astype(np.int64)
    checked = Tracks(
        1.5, "laser", 7, counts[0], state[0], state[1], state[2], state[3], probability, cov,
        counts[1], counts[2],
    )  # fmt: skip
    fast = Tracks.from_kernel(1.5, "laser", 7, state, probability, cov, counts)
    _same(fast, checked)
    assert fast.n == checked.n == n
    with pytest.raises(ValueError, match="read-only"):
        fast.x[...] = 0.0


def test_the_checked_constructor_still_checks() -> None:
    z2, i2 = np.zeros(2), np.zeros(2, np.int64)
    with pytest.raises(LegdetError, match="ids repeat"):
        Tracks(0.0, "l", 0, np.ones(2, np.int64), z2, z2, z2, z2, np.full(2, 0.5, np.float32),
               np.zeros((2, 2, 2)), i2, i2)  # fmt: skip
    z1, i1 = np.zeros(1), np.zeros(1, np.int64)
    with pytest.raises(LegdetError, match=r"\[0, 1\]"):
        Tracks(0.0, "l", 0, i1, z1, z1, z1, z1, np.full(1, 1.5, np.float32),
               np.zeros((1, 2, 2)), i1, i1)  # fmt: skip
