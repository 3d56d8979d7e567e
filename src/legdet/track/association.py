"""Which detection belongs to which track: gated global assignment.

A pair (track, detection) is allowed when its squared Mahalanobis distance is inside the gate.
Among the allowed pairs, :func:`associate` finds the assignment with the most pairs and, among
those, the least total distance: the Hungarian algorithm (scipy's, compiled:
:func:`legdet.assignment.linear_sum_assignment`) on the distances, where a pair outside the gate
costs more than any sum of pairs inside. In the common case where no track and no detection has
two allowed partners, the allowed pairs already are that assignment, and the Hungarian algorithm
is skipped (:func:`unique_pairs`). Both are compiled, so the tracker's scan kernel
(:func:`legdet.track.state.step`) calls them without going back to Python.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from legdet.assignment import linear_sum_assignment
from legdet.jit import compiled

__all__ = ["associate", "unique_pairs"]


@compiled
def unique_pairs(
    d2: NDArray[np.float64], gate: float
) -> tuple[NDArray[np.int64], NDArray[np.int64], bool]:
    """Return the pairs inside the gate, and whether each track and detection has at most one."""
    n, m = d2.shape
    per_track = np.zeros(n, np.int64)
    per_detection = np.zeros(m, np.int64)
    count = 0
    for t in range(n):
        for k in range(m):
            if d2[t, k] <= gate:
                per_track[t] += 1
                per_detection[k] += 1
                count += 1
    track_of = np.empty(count, np.int64)
    det_of = np.empty(count, np.int64)
    i = 0
    for t in range(n):
        for k in range(m):
            if d2[t, k] <= gate:
                track_of[i] = t
                det_of[i] = k
                i += 1
    is_simple = (n == 0 or per_track.max() <= 1) and (m == 0 or per_detection.max() <= 1)
    return track_of, det_of, is_simple


@compiled
def associate(d2: NDArray[np.float64], gate: float) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Match tracks and detections by their distances.

    Args:
        d2: Squared Mahalanobis distance of every detection from every track, shape (n, m).
        gate: Largest allowed squared distance.

    Returns:
        The matched track rows and detection columns, pair by pair (by track).
    """
    track_of, det_of, is_simple = unique_pairs(d2, gate)
    if is_simple:
        return track_of, det_of
    n, m = d2.shape
    outside = gate * (min(n, m) + 1) + 1.0
    cost = np.where(d2 <= gate, d2, outside)
    rows, cols, _ = linear_sum_assignment(cost)  # feasible: every cost is finite
    keep = np.zeros(rows.size, np.bool_)
    for i in range(rows.size):
        keep[i] = d2[rows[i], cols[i]] <= gate
    return rows[keep], cols[keep]
