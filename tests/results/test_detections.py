"""Legs and People: the checked constructors and the kernels' fast ones give the same objects."""

from __future__ import annotations

import json
from dataclasses import fields

import numpy as np
import pytest

from legdet.errors import LegdetError
from legdet.results.detections import LEG_DTYPE, PERSON_DTYPE, Detections, Legs, People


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


def _found() -> Detections:
    legs = Legs(
        x=np.array([1.0, 1.25, 3.0]),
        y=np.array([0.0, 0.1, -1.0]),
        probability=np.array([0.5, 0.75, 0.9], np.float32),
        segment=np.array([2, 3, 7]),
    )
    people = People(
        x=np.array([1.125, 3.0]),
        y=np.array([0.05, -1.0]),
        probability=np.array([0.5, 0.625], np.float32),
        left_leg=np.array([0, 2]),
        right_leg=np.array([1, -1]),
    )
    return Detections(
        stamp=12.5, frame_id="laser", scan_index=4, n_segments=9, legs=legs, people=people
    )


def test_legs_and_people_as_record_arrays() -> None:
    found = _found()
    legs, people = found.legs.as_records(), found.people.as_records()
    assert isinstance(legs, np.recarray)
    assert legs.dtype == LEG_DTYPE
    assert people.dtype == PERSON_DTYPE
    assert legs.shape == (3,)
    np.testing.assert_array_equal(legs.x, found.legs.x)
    np.testing.assert_array_equal(legs.probability, found.legs.probability)
    assert legs[1]["segment"] == 3
    assert people.right_leg.tolist() == [1, -1]
    legs.x[0] = 99.0  # a copy: the detections stay as they were
    assert found.legs.x[0] == 1.0
    assert Legs.empty().as_records().shape == (0,)
    assert People.empty().as_records().dtype == PERSON_DTYPE


def test_detections_as_dict_is_plain_python() -> None:
    found = _found()
    d = found.as_dict()
    assert d == {
        "stamp": 12.5,
        "frame_id": "laser",
        "scan_index": 4,
        "n_segments": 9,
        "legs": [
            {"x": 1.0, "y": 0.0, "probability": 0.5, "segment": 2},
            {"x": 1.25, "y": 0.1, "probability": 0.75, "segment": 3},
            {"x": 3.0, "y": -1.0, "probability": float(np.float32(0.9)), "segment": 7},
        ],
        "people": [
            {"x": 1.125, "y": 0.05, "probability": 0.5, "left_leg": 0, "right_leg": 1},
            {"x": 3.0, "y": -1.0, "probability": 0.625, "left_leg": 2, "right_leg": -1},
        ],
    }
    assert json.loads(json.dumps(d)) == d  # nothing numpy left in it
    assert {type(v) for leg in d["legs"] for v in leg.values()} == {float, int}
    empty = Detections(0.0, "l", 0, 0, Legs.empty(), People.empty()).as_dict()
    assert (empty["legs"], empty["people"]) == ([], [])
