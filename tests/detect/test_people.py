"""Legs become people by the documented rule: gated optimal pairs, then confident single legs."""

from __future__ import annotations

import itertools
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.typing import ArrayLike

from legdet.config import DetectConfig
from legdet.detect.people import pair_legs
from legdet.results.detections import Legs

CONFIG = DetectConfig(single_leg_min_probability=0.8)  # gate 0.8 m, factor 0.7 (defaults)


def _legs(xy: ArrayLike, p: ArrayLike) -> Legs:
    xy = np.asarray(xy, np.float64).reshape(-1, 2)
    return Legs(xy[:, 0], xy[:, 1], np.asarray(p, np.float32), np.arange(len(xy)))


def _pairs(people: object) -> set[tuple[int, int]]:
    left, right = people.left_leg, people.right_leg  # type: ignore[attr-defined]
    return {(int(a), int(b)) for a, b in zip(left, right, strict=True) if b >= 0}


def test_two_close_legs_are_one_person_at_their_midpoint() -> None:
    people = pair_legs(_legs([[2.0, 0.0], [2.0, 0.3]], [0.9, 0.6]), CONFIG)
    assert people.n == 1
    assert (people.x[0], people.y[0]) == (2.0, 0.15)
    np.testing.assert_allclose(people.probability, [math.sqrt(0.9 * 0.6)], rtol=1e-6)
    assert (people.left_leg[0], people.right_leg[0]) == (0, 1)


def test_far_apart_legs_are_single_leg_people_only_when_confident() -> None:
    people = pair_legs(_legs([[2.0, 0.0], [2.0, 1.0], [4.0, 0.0]], [0.9, 0.79, 0.8]), CONFIG)
    assert people.n == 2
    np.testing.assert_array_equal(people.left_leg, [0, 2])
    np.testing.assert_array_equal(people.right_leg, [-1, -1])
    np.testing.assert_allclose(people.probability, [0.9 * 0.7, 0.8 * 0.7], rtol=1e-6)
    np.testing.assert_array_equal(people.x, [2.0, 4.0])


def test_by_default_only_pairs_are_people_even_for_a_certain_single_leg() -> None:
    legs = _legs([[2.0, 0.0], [4.0, 0.0], [4.2, 0.0]], [1.0, 0.9, 0.9])
    people = pair_legs(legs, DetectConfig())
    assert people.n == 1  # the pair; the lone leg of probability 1.0 is not a person
    np.testing.assert_allclose(people.x, [4.1])


def test_with_a_floor_of_0_every_unpaired_leg_is_a_person() -> None:
    config = DetectConfig(single_leg_min_probability=0.0)
    people = pair_legs(_legs([[2.0, 0.0], [4.0, 0.0]], [0.35, 0.9]), config)
    np.testing.assert_array_equal(people.left_leg, [0, 1])
    np.testing.assert_allclose(people.probability, [0.35 * 0.7, 0.9 * 0.7], rtol=1e-6)


def test_the_gate_is_inclusive_and_configurable() -> None:
    legs = _legs([[0.0, 0.0], [0.0, 0.5]], [0.9, 0.9])
    assert pair_legs(legs, DetectConfig(max_leg_pair_distance_m=0.5)).right_leg.tolist() == [1]
    apart = DetectConfig(max_leg_pair_distance_m=0.49, single_leg_min_probability=0.0)
    assert pair_legs(legs, apart).right_leg.tolist() == [-1, -1]


def test_two_people_side_by_side_pair_their_own_legs() -> None:
    # Legs of A at y 0 and 0.3, of B at 0.7 and 1.0: pairing A's right with B's left is worse.
    people = pair_legs(_legs([[3, 0.0], [3, 0.3], [3, 0.7], [3, 1.0]], [0.9] * 4), CONFIG)
    assert _pairs(people) == {(0, 1), (2, 3)}
    np.testing.assert_allclose(people.y, [0.15, 0.85])


def test_three_legs_in_a_triangle_make_a_pair_and_a_single_leg() -> None:
    # The assignment closes a 3-cycle here (3 x 0.3 < 2 x 0.3 + gate); it is cut into the
    # closest pair and a leg left alone.
    h = 0.3 * math.sqrt(3) / 2
    people = pair_legs(_legs([[2, 0.0], [2, 0.3], [2 + h, 0.15]], [0.9, 0.9, 0.5]), CONFIG)
    assert len(_pairs(people)) == 1
    assert people.n == 1 or (people.n == 2 and people.right_leg[1] == -1)
    legs = _legs([[2, 0.0], [2, 0.3], [2 + 0.29, 0.15]], [0.9, 0.9, 0.9])
    assert _pairs(pair_legs(legs, CONFIG)) == {(0, 1)}  # the closest pair wins


def test_no_legs_and_one_leg() -> None:
    assert pair_legs(Legs.empty(), CONFIG).n == 0
    one = pair_legs(_legs([[1.0, 1.0]], [0.95]), CONFIG)
    assert one.n == 1
    assert one.right_leg[0] == -1


def _cost(legs: Legs, pairs: set[tuple[int, int]], gate: float) -> float:
    paired = {i for pair in pairs for i in pair}
    d = sum(math.hypot(legs.x[a] - legs.x[b], legs.y[a] - legs.y[b]) for a, b in pairs)
    return d + gate * (legs.n - len(paired)) / 2.0


def _best_cost(legs: Legs, gate: float) -> float:
    """Brute force: the cheapest set of gated pairs (pair: its distance; a leg alone: gate / 2)."""
    n = legs.n
    best = gate * n / 2.0
    edges = [
        (a, b)
        for a, b in itertools.combinations(range(n), 2)
        if math.hypot(legs.x[a] - legs.x[b], legs.y[a] - legs.y[b]) <= gate
    ]
    for k in range(1, n // 2 + 1):
        for chosen in itertools.combinations(edges, k):
            if len({i for e in chosen for i in e}) == 2 * k:
                best = min(best, _cost(legs, set(chosen), gate))
    return best


points = st.lists(
    st.tuples(st.floats(-2.0, 2.0), st.floats(-2.0, 2.0), st.floats(0.5, 1.0)),
    min_size=0,
    max_size=7,
)


@settings(max_examples=150, deadline=None)
@given(points)
def test_people_are_consistent_and_the_pairing_is_near_optimal(
    rows: list[tuple[float, float, float]],
) -> None:
    legs = _legs([r[:2] for r in rows], [r[2] for r in rows])
    people = pair_legs(legs, CONFIG)
    assert np.all((people.probability >= 0.0) & (people.probability <= 1.0))
    used = np.concatenate([people.left_leg, people.right_leg[people.right_leg >= 0]])
    assert np.unique(used).size == used.size  # a leg is in one person at most
    pairs = _pairs(people)
    for a, b in pairs:
        assert a < b
        assert (
            math.hypot(legs.x[a] - legs.x[b], legs.y[a] - legs.y[b])
            <= CONFIG.max_leg_pair_distance_m
        )
    alone = set(range(legs.n)) - {i for pair in pairs for i in pair}
    singles = {int(i) for i in people.left_leg[people.right_leg < 0]}
    assert singles == {i for i in alone if legs.probability[i] >= CONFIG.single_leg_min_probability}
    # Optimal where the assignment gives pairs; cutting its rare odd cycles costs at most one
    # gate more than the best pairing.
    gate = CONFIG.max_leg_pair_distance_m
    assert _cost(legs, pairs, gate) <= _best_cost(legs, gate) + gate + 1e-9
