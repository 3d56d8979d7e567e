"""Legs and People: the checked constructors and the kernels' fast ones give the same objects."""

from __future__ import annotations

from dataclasses import fields

import numpy as np
import pytest

from legdet.errors import LegdetError
from legdet.results.detections import Legs, People


def _same(a: object, b: object) -> None:
    assert type(a) is type(b)
    for f in fields(a):  # type: ignore[arg-type]
        x, y = getattr(a, f.name), getattr(b, f.name)
        assert x.dtype == y.dtype
        assert x.shape == y.shape
        np.testing.assert_array_equal(x, y)
        assert not x.flags.writeable
        assert not y.flags.writeable


@pytest.mark.parametrize("n", [0, 1, 4])
def test_legs_from_kernel_equals_the_checked_constructor(n: int) -> None:
    rng = np.random.default_rng(n)
    xy = rng.normal(size=(2, n))
    p = rng.uniform(0, 1, n).astype(np.float32)
    segment = np.arange(n, dtype=np.int64) * 2
    _same(Legs.from_kernel(xy, p, segment), Legs(xy[0], xy[1], p, segment))


@pytest.mark.parametrize("n", [0, 1, 4])
def test_people_from_kernel_equals_the_checked_constructor(n: int) -> None:
    rng = np.random.default_rng(n)
    xy = rng.normal(size=(2, n))
    p = rng.uniform(0, 1, n).astype(np.float32)
    legs = np.stack([np.arange(n), np.full(n, -1)]).astype(np.int64)
    fast = People.from_kernel(xy, p, legs)
    _same(fast, People(xy[0], xy[1], p, legs[0], legs[1]))
    if n:
        with pytest.raises(ValueError, match="read-only"):
            fast.left_leg[0] = 3


def test_the_checked_constructors_still_check() -> None:
    with pytest.raises(LegdetError, match=r"\[0, 1\]"):
        Legs(np.zeros(1), np.zeros(1), np.array([1.5], np.float32), np.zeros(1, np.int64))
    legs = np.array([0, -1], np.int64)
    with pytest.raises(LegdetError, match="finite"):
        People(np.array([np.nan]), np.zeros(1), np.ones(1, np.float32), legs[:1], legs[1:])
