"""The linear sum assignment as a compiled kernel, for the leg pairing and the tracker.

:func:`linear_sum_assignment` solves the rectangular assignment problem with the shortest
augmenting path algorithm of D. F. Crouse, "On implementing 2D rectangular assignment
algorithms", IEEE Transactions on Aerospace and Electronic Systems 52(4), 2016, pp. 1685-1686:
the algorithm of ``scipy.optimize.linear_sum_assignment``, with the same order of rows and
columns and the same choice among equal costs (the tests hold the two equal on random and tied
matrices). Compiled, it runs inside the other kernels: at the handful of legs or tracks of one
scan, calling scipy from Python costs more than solving the problem. This kernel runs in
detection and tracking, scipy only in the tests, and ``tests/test_assignment.py`` holds the two
equal.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from legdet.jit import compiled

__all__ = ["linear_sum_assignment"]


@compiled
def _solve_wide(cost: NDArray[np.float64]) -> tuple[NDArray[np.int64], bool]:
    """The column of each row of a cost matrix with no more rows than columns, and feasibility."""
    nr, nc = cost.shape
    u = np.zeros(nr)
    v = np.zeros(nc)
    shortest = np.empty(nc)
    path = np.full(nc, -1, np.int64)
    col4row = np.full(nr, -1, np.int64)
    row4col = np.full(nc, -1, np.int64)
    in_rows = np.zeros(nr, np.bool_)
    in_cols = np.zeros(nc, np.bool_)
    remaining = np.empty(nc, np.int64)
    for current in range(nr):
        # Shortest augmenting path from row ``current``.
        for it in range(nc):
            remaining[it] = nc - it - 1  # reversed: a constant matrix gives the identity
        in_rows[:] = False
        in_cols[:] = False
        shortest[:] = np.inf
        min_value = 0.0
        n_remaining = nc
        i = current
        sink = -1
        while sink == -1:
            index = -1
            lowest = np.inf
            in_rows[i] = True
            for it in range(n_remaining):
                j = remaining[it]
                r = min_value + cost[i, j] - u[i] - v[j]
                if r < shortest[j]:
                    path[j] = i
                    shortest[j] = r
                # Among equal costs, prefer a column that ends the path (a free column).
                if shortest[j] < lowest or (shortest[j] == lowest and row4col[j] == -1):
                    lowest = shortest[j]
                    index = it
            min_value = lowest
            if min_value == np.inf:  # no finite way to place this row
                return col4row, False
            j = remaining[index]
            if row4col[j] == -1:
                sink = j
            else:
                i = row4col[j]
            in_cols[j] = True
            n_remaining -= 1
            remaining[index] = remaining[n_remaining]
        # Dual variables.
        u[current] += min_value
        for i in range(nr):
            if in_rows[i] and i != current:
                u[i] += min_value - shortest[col4row[i]]
        for j in range(nc):
            if in_cols[j]:
                v[j] -= min_value - shortest[j]
        # Augment along the path.
        j = sink
        while True:
            i = path[j]
            row4col[j] = i
            col4row[i], j = j, col4row[i]
            if i == current:
                break
    return col4row, True


@compiled
def linear_sum_assignment(
    cost: NDArray[np.float64],
) -> tuple[NDArray[np.int64], NDArray[np.int64], bool]:
    """Return the assignment of least total cost, as ``scipy.optimize.linear_sum_assignment``.

    Args:
        cost: Cost matrix, shape (n, m); +inf marks a forbidden pair.

    Returns:
        Row indices (ascending) and their columns, ``min(n, m)`` pairs; and whether the problem
        is feasible (False, with no pairs, when the matrix holds NaN or -inf, or when the
        forbidden pairs leave no complete assignment; scipy raises ValueError then).
    """
    n, m = cost.shape
    none = np.zeros(0, np.int64)
    if n == 0 or m == 0:
        return none, none, True
    for i in range(n):
        for j in range(m):
            if np.isnan(cost[i, j]) or cost[i, j] == -np.inf:
                return none, none, False
    if n <= m:
        col4row, ok = _solve_wide(cost)
        if not ok:
            return none, none, False
        return np.arange(n), col4row, True
    # A tall matrix is solved transposed; the pairs are then ordered by row.
    row4col, ok = _solve_wide(np.ascontiguousarray(cost.T))
    if not ok:
        return none, none, False
    cols = np.argsort(row4col)
    return row4col[cols], cols.astype(np.int64), True
