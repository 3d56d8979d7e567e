"""The track table: every track's arrays, and the compiled per-scan bookkeeping over them.

The tracker (:mod:`legdet.track.tracker`, whose docstring states the rules) keeps its tracks as
parallel arrays, one row per track: ``mean`` (n, 4) and ``cov`` (n, 4, 4) of the Kalman filter
in the fixed frame, ``track_id``, ``hits``, ``age`` (scans seen, the first included), ``misses``
(consecutive), ``probability`` and ``confirmed``. The kernels below do the tracker's steps 5 to 7
and its output in one pass each; at a handful of tracks, numpy's cost would be its per-call
overhead.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from legdet.jit import compiled

__all__ = ["apply_scan", "rebuild", "report", "to_fixed_frame"]


@compiled
def to_fixed_frame(
    x: NDArray[np.float64], y: NDArray[np.float64], pose: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Move laser-frame points into the fixed frame: ``t + R(yaw) p``, shape (m, 2)."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    z = np.empty((x.size, 2))
    for i in range(x.size):
        z[i, 0] = pose[0] + c * x[i] - s * y[i]
        z[i, 1] = pose[1] + s * x[i] + c * y[i]
    return z


@compiled
def apply_scan(
    hits: NDArray[np.int64],
    age: NDArray[np.int64],
    misses: NDArray[np.int64],
    probability: NDArray[np.float64],
    confirmed: NDArray[np.bool_],
    cov: NDArray[np.float64],
    track_of: NDArray[np.int64],
    matched_probability: NDArray[np.float64],
    smoothing: float,
    confirm_hits: int,
    confirm_window: int,
    max_misses: int,
    max_variance: float,
) -> NDArray[np.bool_]:
    """Steps 5 and 6 in place: hits, misses, age, probability, confirmation; return what stays."""
    n = hits.size
    is_hit = np.zeros(n, np.bool_)
    evidence = np.zeros(n)
    for i in range(track_of.size):
        is_hit[track_of[i]] = True
        evidence[track_of[i]] = matched_probability[i]
    keep = np.empty(n, np.bool_)
    for t in range(n):
        probability[t] = (1.0 - smoothing) * probability[t] + smoothing * evidence[t]
        if is_hit[t]:
            hits[t] += 1
            misses[t] = 0
        else:
            misses[t] += 1
        age[t] += 1
        if age[t] <= confirm_window and hits[t] >= confirm_hits:
            confirmed[t] = True
        hopeless = (not confirmed[t]) and hits[t] + max(confirm_window - age[t], 0) < confirm_hits
        lost = confirmed[t] and misses[t] > max_misses
        a, c = cov[t, 0, 0], cov[t, 1, 1]
        b = 0.5 * (cov[t, 0, 1] + cov[t, 1, 0])
        largest = 0.5 * (a + c) + math.sqrt(0.25 * (a - c) ** 2 + b * b)
        keep[t] = not (hopeless or lost or largest > max_variance)
    return keep


@compiled
def rebuild(
    keep: NDArray[np.bool_],
    z: NDArray[np.float64],
    new_probability: NDArray[np.float64],
    mean: NDArray[np.float64],
    cov: NDArray[np.float64],
    track_id: NDArray[np.int64],
    hits: NDArray[np.int64],
    age: NDArray[np.int64],
    misses: NDArray[np.int64],
    probability: NDArray[np.float64],
    confirmed: NDArray[np.bool_],
    next_id: int,
    initial_cov: NDArray[np.float64],
    is_confirmed_at_once: bool,
) -> tuple[
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.int64],
    NDArray[np.int64],
    NDArray[np.int64],
    NDArray[np.int64],
    NDArray[np.float64],
    NDArray[np.bool_],
]:
    """Return the track state with the rows in ``keep``, then one new track per row of ``z``."""
    rows = np.flatnonzero(keep)
    n = rows.size + z.shape[0]
    out_mean = np.zeros((n, 4))
    out_cov = np.zeros((n, 4, 4))
    out_id = np.empty(n, np.int64)
    out_hits = np.ones(n, np.int64)
    out_age = np.ones(n, np.int64)
    out_misses = np.zeros(n, np.int64)
    out_probability = np.empty(n)
    out_confirmed = np.full(n, is_confirmed_at_once)
    for i in range(rows.size):
        t = rows[i]
        out_mean[i] = mean[t]
        out_cov[i] = cov[t]
        out_id[i] = track_id[t]
        out_hits[i] = hits[t]
        out_age[i] = age[t]
        out_misses[i] = misses[t]
        out_probability[i] = probability[t]
        out_confirmed[i] = confirmed[t]
    for j in range(z.shape[0]):  # rule 7: at the detection, standing still, a fresh id
        i = rows.size + j
        out_mean[i, 0] = z[j, 0]
        out_mean[i, 1] = z[j, 1]
        out_cov[i] = initial_cov
        out_id[i] = next_id + j
        out_probability[i] = new_probability[j]
    return (
        out_mean,
        out_cov,
        out_id,
        out_hits,
        out_age,
        out_misses,
        out_probability,
        out_confirmed,
    )


@compiled
def report(
    track_id: NDArray[np.int64],
    mean: NDArray[np.float64],
    cov: NDArray[np.float64],
    confirmed: NDArray[np.bool_],
    age: NDArray[np.int64],
    misses: NDArray[np.int64],
    probability: NDArray[np.float64],
    max_reported_misses: int,
    min_reported_probability: float,
    pose: NDArray[np.float64],
) -> tuple[
    NDArray[np.int64],
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float32],
    NDArray[np.int64],
]:
    """Pick the reported tracks and move them into the laser frame at ``pose``.

    Returns:
        Their ids; states ``R' (p - t), R' v`` (k, 4); position covariances ``R' P R``
        (k, 2, 2); probabilities (float32, clipped to [0, 1]); and scans since the start and
        consecutive misses (k, 2).
    """
    is_shown = confirmed & (misses <= max_reported_misses)
    is_shown &= probability >= min_reported_probability
    rows = np.flatnonzero(is_shown)
    k = rows.size
    ids = np.empty(k, np.int64)
    state = np.empty((k, 4))
    out = np.empty((k, 2, 2))
    p_out = np.empty(k, np.float32)
    counts = np.empty((k, 2), np.int64)
    c, s = math.cos(pose[2]), math.sin(pose[2])
    for i in range(k):
        t = rows[i]
        ids[i] = track_id[t]
        p_out[i] = min(max(probability[t], 0.0), 1.0)
        counts[i, 0] = age[t] - 1
        counts[i, 1] = misses[t]
        dx, dy = mean[t, 0] - pose[0], mean[t, 1] - pose[1]
        state[i, 0] = c * dx + s * dy
        state[i, 1] = -s * dx + c * dy
        state[i, 2] = c * mean[t, 2] + s * mean[t, 3]
        state[i, 3] = -s * mean[t, 2] + c * mean[t, 3]
        p00, p01, p10, p11 = cov[t, 0, 0], cov[t, 0, 1], cov[t, 1, 0], cov[t, 1, 1]
        # R' P R with R = [[c, -s], [s, c]]
        q00, q01 = c * p00 + s * p10, c * p01 + s * p11
        q10, q11 = -s * p00 + c * p10, -s * p01 + c * p11
        out[i, 0, 0] = q00 * c + q01 * s
        out[i, 0, 1] = -q00 * s + q01 * c
        out[i, 1, 0] = q10 * c + q11 * s
        out[i, 1, 1] = -q10 * s + q11 * c
    return ids, state, out, p_out, counts
