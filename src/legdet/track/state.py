"""The track table: every track's arrays, and the compiled per-scan bookkeeping over them.

The tracker (:mod:`legdet.track.tracker`, whose docstring states the rules) keeps its tracks as
parallel arrays, one row per track: ``mean`` (n, 4) and ``cov`` (n, 4, 4) of the Kalman filter
in the fixed frame, ``track_id``, ``hits``, ``age`` (scans seen, the first included), ``misses``
(consecutive), ``probability`` and ``confirmed``. The arrays are buffers with room for more rows
than the ``n`` tracks in their first rows, so that tracks come and go in place.

:func:`step` is one scan in one compiled call: prediction, association, update
(:mod:`legdet.track.kalman`, :mod:`legdet.track.association`), then the bookkeeping of steps 5 to
7 (:func:`apply_scan`, :func:`rebuild_in_place`) and the output (:func:`report`). At a handful
of tracks the cost of numpy, or of a call from Python, is its per-call overhead, not the
arithmetic.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from legdet.jit import compiled
from legdet.track.association import associate
from legdet.track.kalman import mahalanobis_squared_fast, predict_in_place, update_in_place

__all__ = ["apply_scan", "rebuild_in_place", "report", "step", "to_fixed_frame"]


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
def rebuild_in_place(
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
    origin: NDArray[np.float64],
    travel: NDArray[np.float64],
    next_id: int,
    initial_cov: NDArray[np.float64],
    is_confirmed_at_once: bool,
) -> int:
    """Move the rows in ``keep`` (in order) to the front, then add one new track per row of ``z``.

    The buffers must have room for ``keep.sum() + len(z)`` rows.

    Returns:
        The number of tracks now in the buffers.
    """
    i = 0
    for t in range(keep.size):
        if not keep[t]:
            continue
        if i != t:
            mean[i] = mean[t]
            cov[i] = cov[t]
            track_id[i] = track_id[t]
            hits[i] = hits[t]
            age[i] = age[t]
            misses[i] = misses[t]
            probability[i] = probability[t]
            confirmed[i] = confirmed[t]
            origin[i] = origin[t]
            travel[i] = travel[t]
        i += 1
    for j in range(z.shape[0]):  # rule 7: at the detection, standing still, a fresh id
        mean[i, 0] = z[j, 0]
        mean[i, 1] = z[j, 1]
        mean[i, 2] = 0.0
        mean[i, 3] = 0.0
        cov[i] = initial_cov
        track_id[i] = next_id + j
        hits[i] = 1
        age[i] = 1
        misses[i] = 0
        probability[i] = new_probability[j]
        confirmed[i] = is_confirmed_at_once
        origin[i, 0] = z[j, 0]
        origin[i, 1] = z[j, 1]
        travel[i] = 0.0
        i += 1
    return i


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
) -> tuple[NDArray[np.float64], NDArray[np.float32], NDArray[np.float64], NDArray[np.int64]]:
    """Pick the reported tracks and move them into the laser frame at ``pose``.

    Returns:
        The arguments of :meth:`legdet.results.tracks.Tracks.from_kernel`: states ``R' (p - t),
        R' v`` (4, k); probabilities (float32, clipped to [0, 1]); position covariances
        ``R' P R`` (k, 2, 2); and ids, scans since the start and consecutive misses (3, k).
    """
    is_shown = confirmed & (misses <= max_reported_misses)
    is_shown &= probability >= min_reported_probability
    rows = np.flatnonzero(is_shown)
    k = rows.size
    state = np.empty((4, k))
    out = np.empty((k, 2, 2))
    p_out = np.empty(k, np.float32)
    counts = np.empty((3, k), np.int64)
    c, s = math.cos(pose[2]), math.sin(pose[2])
    for i in range(k):
        t = rows[i]
        counts[0, i] = track_id[t]
        counts[1, i] = age[t] - 1
        counts[2, i] = misses[t]
        p_out[i] = min(max(probability[t], 0.0), 1.0)
        dx, dy = mean[t, 0] - pose[0], mean[t, 1] - pose[1]
        state[0, i] = c * dx + s * dy
        state[1, i] = -s * dx + c * dy
        state[2, i] = c * mean[t, 2] + s * mean[t, 3]
        state[3, i] = -s * mean[t, 2] + c * mean[t, 3]
        p00, p01, p10, p11 = cov[t, 0, 0], cov[t, 0, 1], cov[t, 1, 0], cov[t, 1, 1]
        # R' P R with R = [[c, -s], [s, c]]
        q00, q01 = c * p00 + s * p10, c * p01 + s * p11
        q10, q11 = -s * p00 + c * p10, -s * p01 + c * p11
        out[i, 0, 0] = q00 * c + q01 * s
        out[i, 0, 1] = -q00 * s + q01 * c
        out[i, 1, 0] = q10 * c + q11 * s
        out[i, 1, 1] = -q10 * s + q11 * c
    return state, p_out, out, counts


@compiled
def step(
    mean: NDArray[np.float64],
    cov: NDArray[np.float64],
    track_id: NDArray[np.int64],
    hits: NDArray[np.int64],
    age: NDArray[np.int64],
    misses: NDArray[np.int64],
    probability: NDArray[np.float64],
    confirmed: NDArray[np.bool_],
    origin: NDArray[np.float64],
    travel: NDArray[np.float64],
    n: int,
    next_id: int,
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    detected_probability: NDArray[np.float32],
    is_static: NDArray[np.bool_],
    pose: NDArray[np.float64],
    dt: float,
    acceleration_std: float,
    measurement_std: float,
    gate: float,
    smoothing: float,
    confirm_hits: int,
    confirm_window: int,
    max_misses: int,
    max_variance: float,
    initial_cov: NDArray[np.float64],
    is_confirmed_at_once: bool,
    max_reported_misses: int,
    min_reported_probability: float,
    moved_m: float,
) -> tuple[
    int, int, NDArray[np.float64], NDArray[np.float32], NDArray[np.float64], NDArray[np.int64]
]:
    """Do one scan of the tracker (rules 3 to 7 of :mod:`legdet.track.tracker`) in place.

    The buffers hold ``n`` tracks and must have room for ``n + len(x)``.

    Args:
        mean: States in the fixed frame (buffer, first ``n`` rows used), (capacity, 4).
        cov: Covariances (capacity, 4, 4).
        track_id: Track ids (capacity,).
        hits: Matched scans (capacity,).
        age: Scans seen (capacity,).
        misses: Consecutive unmatched scans (capacity,).
        probability: Track probabilities (capacity,).
        confirmed: Confirmation flags (capacity,).
        origin: Where each track started, fixed frame (capacity, 2).
        travel: Farthest each track's position has been from its origin (m) (capacity,).
        n: Tracks held.
        next_id: Id of the next new track.
        x: Detected people's x in the laser frame (m), (m,).
        y: Their y (m).
        detected_probability: Their probabilities, float32 (m,).
        is_static: Whether each stands on static clutter (:mod:`legdet.track.static_map`): it
            counts only for a track that has travelled ``moved_m``, else it is dropped.
        pose: Laser pose (x, y, yaw) in the fixed frame.
        dt: Time step (s).
        acceleration_std: Process noise (m/s^2).
        measurement_std: Detection error per axis (m).
        gate: Largest squared Mahalanobis distance of a match.
        smoothing: Weight of the newest evidence in a track's probability.
        confirm_hits: Matches that confirm a track ...
        confirm_window: ... within this many first scans.
        max_misses: Misses after which a confirmed track is deleted.
        max_variance: Position variance beyond which a track is deleted (m^2).
        initial_cov: Covariance of a new track (4, 4).
        is_confirmed_at_once: Whether a new track is confirmed at its first detection.
        max_reported_misses: Misses up to which a confirmed track is reported.
        min_reported_probability: Probability from which a confirmed track is reported.
        moved_m: Travel from which a track takes static detections (m).

    Returns:
        The number of tracks now held, the number of new tracks, and the report of
        :func:`report`.
    """
    mean_n, cov_n = mean[:n], cov[:n]
    predict_in_place(mean_n, cov_n, dt, acceleration_std)
    z = to_fixed_frame(x, y, pose)
    d2 = mahalanobis_squared_fast(mean_n, cov_n, z, measurement_std)
    if is_static.any():
        usable = np.empty(x.size, np.bool_)
        for k in range(x.size):
            usable[k] = not is_static[k]
            for t in range(n):
                if usable[k]:
                    break
                usable[k] = travel[t] >= moved_m and d2[t, k] <= gate
        z, d2 = z[usable], np.ascontiguousarray(d2[:, usable])
        x, detected_probability = x[usable], detected_probability[usable]
    track_of, det_of = associate(d2, gate)
    if track_of.size:
        update_in_place(mean_n, cov_n, track_of, z[det_of], measurement_std)
    matched = np.empty(det_of.size)
    for i in range(det_of.size):
        matched[i] = detected_probability[det_of[i]]
    for i in range(track_of.size):
        t = track_of[i]
        dx, dy = mean[t, 0] - origin[t, 0], mean[t, 1] - origin[t, 1]
        travel[t] = max(travel[t], math.sqrt(dx * dx + dy * dy))
    keep = apply_scan(
        hits[:n],
        age[:n],
        misses[:n],
        probability[:n],
        confirmed[:n],
        cov_n,
        track_of,
        matched,
        smoothing,
        confirm_hits,
        confirm_window,
        max_misses,
        max_variance,
    )
    is_new = np.ones(x.size, np.bool_)
    is_new[det_of] = False
    n_new = int(is_new.sum())
    fresh = np.empty(n_new)
    at = 0
    for k in range(x.size):
        if is_new[k]:
            fresh[at] = detected_probability[k]
            at += 1
    n = rebuild_in_place(
        keep,
        z[is_new],
        fresh,
        mean,
        cov,
        track_id,
        hits,
        age,
        misses,
        probability,
        confirmed,
        origin,
        travel,
        next_id,
        initial_cov,
        is_confirmed_at_once,
    )
    shown = report(
        track_id[:n],
        mean[:n],
        cov[:n],
        confirmed[:n],
        age[:n],
        misses[:n],
        probability[:n],
        max_reported_misses,
        min_reported_probability,
        pose,
    )
    return n, n_new, shown[0], shown[1], shown[2], shown[3]
