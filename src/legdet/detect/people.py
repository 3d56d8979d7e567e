"""Legs to people: which legs of a scan belong together, and how sure we are of each person.

The rule (also in ``docs/detection.md``):

1. Candidates are the scan's legs (segments at or above the leg threshold).
2. Two legs at most ``detect.max_leg_pair_distance_m`` apart (centroid to centroid) may be one
   person. Among all ways of pairing, the one with the smallest total cost is taken, where a pair
   costs its distance and a leg left alone half the gate distance (a hair more, so that legs
   exactly at the gate still pair): so any two legs within the gate pair up unless closer
   partners make a cheaper whole. It is solved as an assignment
   (``scipy.optimize.linear_sum_assignment``) on the symmetric cost matrix whose diagonal is the
   cost of staying alone and whose entries beyond the gate are forbidden. Mutual assignments
   (``i -> j`` and ``j -> i``) are pairs. The assignment may also close longer cycles of legs
   (three or more legs all near each other): a cycle is cut into pairs along it, choosing among
   its alternating pairings (and, for an odd cycle, the leg left alone) the cheapest one. (The
   assignment is :func:`legdet.assignment.linear_sum_assignment`, scipy's algorithm compiled, so
   that the whole pairing is one kernel call.)
3. A pair is a person at the midpoint of its legs, with probability ``sqrt(p1 * p2)``, the
   geometric mean of the legs' probabilities: in [0, 1], equal to ``p`` when both legs have
   ``p``, and low when either leg is doubtful.
4. A leg left alone is a person seen on one leg (the other hidden behind it or by something
   else) when its probability is at least ``detect.single_leg_min_probability``; the person is at
   the leg, with probability ``p * detect.single_leg_factor``. The default, 1, makes only pairs
   people: on real scans an unpaired leg-like segment is far more often a chair or table leg
   (``legdet bench real --recipe real-portable``: 0.007 to 0.046 false people per scan with pairs
   only; with lone legs from 0.9, the same cap drives leg recall to 0.03).

People are ordered pairs first (by their first leg), then one-leg people (by leg). ``left_leg`` is
the pair's leg of lower index (legs are in scan order), ``right_leg`` the other, or -1.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from legdet.assignment import linear_sum_assignment
from legdet.config import DetectConfig
from legdet.jit import compiled, packed
from legdet.results.detections import Legs, People

__all__ = ["PairSettings", "pair_legs"]

_HAIR = 1e-9  # relative extra cost of a leg alone: legs exactly at the gate still pair
_NOBODY = People.empty()  # read-only, so one instance serves every empty scan


class PairSettings(NamedTuple):
    """The pairing settings as the kernel reads them (from a ``DetectConfig``)."""

    gate_m: float
    """Two legs at most this far apart may be one person (m)."""
    single_leg_min_probability: float
    """A leg left alone is a person at or above this probability (1: never)."""
    single_leg_factor: float
    """A person seen on one leg gets the leg's probability times this."""

    @classmethod
    def of(cls, config: DetectConfig) -> PairSettings:
        """The settings of a detection config, packed for the kernel (:func:`legdet.jit.packed`)."""
        return packed(
            cls(
                config.max_leg_pair_distance_m,
                config.single_leg_min_probability,
                config.single_leg_factor,
            )
        )


@compiled
def _costs(
    x: NDArray[np.float64], y: NDArray[np.float64], gate: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Distances between legs and the assignment's costs.

    The diagonal is the cost of staying alone (the gate, a hair more, as both directions of a pair
    count); beyond the gate, more than leaving everyone alone, so the assignment never takes it.
    """
    n = x.size
    alone = gate * (1.0 + _HAIR)
    forbidden = 2.0 * n * alone + 1.0
    d = np.empty((n, n))
    cost = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            d[i, j] = math.hypot(x[i] - x[j], y[i] - y[j])
            cost[i, j] = alone if i == j else (d[i, j] if d[i, j] <= gate else forbidden)
    return cost, d


@compiled
def _mates(partner: NDArray[np.int64], d: NDArray[np.float64]) -> NDArray[np.int64]:
    """Each leg's partner in a person, or -1: mutual assignments, and cycles cut into pairs."""
    n = partner.size
    mate = np.full(n, -1, np.int64)
    visited = partner == np.arange(n)
    cycle = np.empty(n, np.int64)
    for first in range(n):
        if visited[first]:
            continue
        k = 0
        j = first
        while not visited[j]:
            visited[j] = True
            cycle[k] = j
            k += 1
            j = partner[j]
        # Pair consecutive legs of the cycle from each possible start (a 2-cycle: the pair
        # itself); for an odd cycle the leg before the start stays alone. Keep the cheapest.
        odd = k % 2
        best_cost, best_start = np.inf, 0
        for start in range(k if odd else 2):
            cost = 0.0  # (an odd cycle leaves one leg alone whatever the start)
            for t in range(0, k - 1, 2):
                cost += d[cycle[(start + t) % k], cycle[(start + t + 1) % k]]
            if cost < best_cost:
                best_cost, best_start = cost, start
        for t in range(0, k - 1, 2):
            a, b = cycle[(best_start + t) % k], cycle[(best_start + t + 1) % k]
            mate[a], mate[b] = b, a
    return mate


@compiled
def _people(
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    p: NDArray[np.float32],
    partner: NDArray[np.int64],
    d: NDArray[np.float64],
    settings: PairSettings,
) -> tuple[NDArray[np.float64], NDArray[np.float32], NDArray[np.int64]]:
    """People from the legs and the assignment: pairs by first leg, then legs alone.

    Returns:
        Positions (2, m): x, y; probabilities (m,); leg indices (2, m): left, right or -1.
    """
    min_probability, factor = settings.single_leg_min_probability, settings.single_leg_factor
    n = x.size
    mate = _mates(partner, d)
    order = np.empty(n, np.int64)
    m = 0
    for i in range(n):
        if mate[i] > i:
            order[m] = i
            m += 1
    n_pairs = m
    for i in range(n):
        if mate[i] < 0 and min_probability < 1.0 and p[i] >= min_probability:
            order[m] = i
            m += 1
    xy = np.empty((2, m))
    pp = np.empty(m, np.float32)
    legs = np.full((2, m), -1, np.int64)
    for r in range(m):
        a = order[r]
        if r < n_pairs:
            b = mate[a]
            xy[0, r], xy[1, r] = (x[a] + x[b]) / 2.0, (y[a] + y[b]) / 2.0
            pp[r] = math.sqrt(float(p[a]) * float(p[b]))
            legs[1, r] = b
        else:
            xy[0, r], xy[1, r] = x[a], y[a]
            pp[r] = p[a] * factor
        legs[0, r] = a
    return xy, pp, legs


@compiled
def _pair(
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    p: NDArray[np.float32],
    settings: PairSettings,
) -> tuple[NDArray[np.float64], NDArray[np.float32], NDArray[np.int64]]:
    """The whole rule in one call: costs, assignment, cycles cut, people (as :func:`_people`)."""
    settings = PairSettings(*settings)  # named again: legdet.jit
    cost, d = _costs(x, y, settings.gate_m)
    _, partner, _ = linear_sum_assignment(cost)  # feasible: no cost is infinite
    return _people(x, y, p, partner, d, settings)


def pair_legs(legs: Legs, config: DetectConfig | PairSettings) -> People:
    """Group a scan's legs into people by the rule of this module.

    Args:
        legs: The legs of one scan (laser frame, m).
        config: Detection settings (pairing gate, single-leg probability floor and factor), or
            their :meth:`PairSettings.of`, built once by a caller that pairs many scans.

    Returns:
        The people, pairs first, then people seen on one leg.
    """
    if legs.n == 0:
        return _NOBODY
    settings = config if isinstance(config, tuple) else PairSettings.of(config)
    xy, probability, leg = _pair(legs.x, legs.y, legs.probability, settings)
    return People.from_kernel(xy, probability, leg)
