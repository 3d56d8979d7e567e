"""Gated global assignment: the shortcut for unique pairs and the Hungarian algorithm agree."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment

from legdet.track.association import associate, unique_pairs

GATE = 9.21


def hungarian(d2: NDArray[np.float64], gate: float) -> set[tuple[int, int]]:
    """The definition: most pairs inside the gate, then least total distance."""
    if d2.size == 0:
        return set()
    cost = np.where(d2 <= gate, d2, gate * (min(d2.shape) + 1) + 1.0)
    rows, cols = linear_sum_assignment(cost)
    return {(int(r), int(c)) for r, c in zip(rows, cols, strict=True) if d2[r, c] <= gate}


def test_unique_pairs_are_taken_as_they_are() -> None:
    d2 = np.array([[1.0, 50.0, 50.0], [50.0, 50.0, 2.0]])
    track_of, det_of, is_simple = unique_pairs(d2, GATE)
    assert is_simple
    assert list(zip(track_of.tolist(), det_of.tolist(), strict=True)) == [(0, 0), (1, 2)]
    assert set(zip(*associate(d2, GATE), strict=True)) == {(0, 0), (1, 2)}


def test_a_contested_detection_goes_to_the_global_optimum() -> None:
    # track 0 is near detections 0 (1.0) and 1 (2.0); track 1 only near detection 0 (1.5).
    # Greedy nearest would give detection 0 to track 0 and leave track 1 out; the assignment
    # matches both: (0, 1) and (1, 0), total 3.5.
    d2 = np.array([[1.0, 2.0], [1.5, 40.0]])
    assert not unique_pairs(d2, GATE)[2]
    assert set(zip(*associate(d2, GATE), strict=True)) == {(0, 1), (1, 0)}


def test_nothing_inside_the_gate_matches_nothing() -> None:
    track_of, det_of = associate(np.full((2, 3), 100.0), GATE)
    assert track_of.size == det_of.size == 0
    assert associate(np.zeros((0, 3)), GATE)[0].size == 0
    assert associate(np.zeros((2, 0)), GATE)[0].size == 0


def test_equals_the_definition_on_random_matrices() -> None:
    rng = np.random.default_rng(0)
    for _ in range(200):
        n, m = (int(v) for v in rng.integers(0, 6, 2))
        d2 = rng.exponential(8.0, (n, m))
        found = set(zip(*(a.tolist() for a in associate(d2, GATE)), strict=True))
        expected = hungarian(d2, GATE)
        assert len(found) == len(expected)
        assert sum(d2[p] for p in found) == sum(d2[p] for p in expected)
