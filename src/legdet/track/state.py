"""The track table: every track's arrays, and the compiled per-scan bookkeeping over them.

The tracker (:mod:`legdet.track.tracker`, whose docstring states the rules) keeps its tracks as
parallel arrays, one row per track, in a :class:`TrackTable`: ``mean`` (n, 4) and ``cov``
(n, 4, 4) of the Kalman filter in the fixed frame, ``track_id``, ``hits``, ``age`` (scans seen,
the first included), ``misses`` (consecutive), ``probability``, ``confirmed``, ``origin`` and
``travel``. The arrays are buffers with room for more rows than the ``n`` tracks in their first
rows, so that tracks come and go in place. Its settings, in the kernel's units, are a
:class:`TrackSettings`; the tracker builds both once (the table again when it grows) and hands
them over as :func:`legdet.jit.packed` tuples.

:func:`step` is one scan in one compiled call: prediction, association, update
(:mod:`legdet.track.kalman`, :mod:`legdet.track.association`), then the bookkeeping of steps 5 to
7 (:func:`apply_scan`, :func:`rebuild_in_place`) and the output (:func:`report`). At a handful
of tracks the cost of numpy, or of a call from Python, is its per-call overhead, not the
arithmetic.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from legdet.jit import compiled
from legdet.track.association import associate
from legdet.track.kalman import mahalanobis_squared_fast, predict_in_place, update_in_place

__all__ = [
    "TrackSettings",
    "TrackTable",
    "apply_scan",
    "rebuild_in_place",
    "report",
    "step",
    "to_fixed_frame",
]


class TrackTable(NamedTuple):
    """The track buffers, one row per track (the first ``n`` rows hold tracks)."""

    mean: NDArray[np.float64]
    """States in the fixed frame (capacity, 4)."""
    cov: NDArray[np.float64]
    """Covariances (capacity, 4, 4)."""
    track_id: NDArray[np.int64]
    """Track ids (capacity,)."""
    hits: NDArray[np.int64]
    """Matched scans (capacity,)."""
    age: NDArray[np.int64]
    """Scans seen, the first included (capacity,)."""
    misses: NDArray[np.int64]
    """Consecutive unmatched scans (capacity,)."""
    probability: NDArray[np.float64]
    """Track probabilities (capacity,)."""
    confirmed: NDArray[np.bool_]
    """Confirmation flags (capacity,)."""
    origin: NDArray[np.float64]
    """Where each track started, fixed frame (capacity, 2)."""
    travel: NDArray[np.float64]
    """Farthest each track's position has been from its origin (m) (capacity,)."""


class TrackSettings(NamedTuple):
    """The tracking settings as the kernel reads them (from a ``TrackConfig``)."""

    acceleration_std: float
    """Process noise (m/s^2)."""
    measurement_std: float
    """Detection error per axis (m)."""
    gate: float
    """Largest squared Mahalanobis distance of a match."""
    smoothing: float
    """Weight of the newest evidence in a track's probability."""
    confirm_hits: int
    """Matches that confirm a track ..."""
    confirm_window: int
    """... within this many first scans."""
    max_misses: int
    """Misses after which a confirmed track is deleted."""
    max_variance: float
    """Position variance beyond which a track is deleted (m^2)."""
    initial_cov: NDArray[np.float64]
    """Covariance of a new track (4, 4)."""
    is_confirmed_at_once: bool
    """Whether a new track is confirmed at its first detection."""
    max_reported_misses: int
    """Misses up to which a confirmed track is reported."""
    min_reported_probability: float
    """Probability from which a confirmed track is reported."""
    moved_m: float
    """Travel from which a track takes static detections (m)."""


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
    table: TrackTable,
    n: int,
    track_of: NDArray[np.int64],
    matched_probability: NDArray[np.float64],
    settings: TrackSettings,
) -> NDArray[np.bool_]:
    """Do steps 5 and 6 in place on the first ``n`` rows; return which of them stay.

    Steps 5 and 6 update hits, misses, age, probability and confirmation.
    """
    hits, age, misses = table.hits, table.age, table.misses
    probability, confirmed, cov = table.probability, table.confirmed, table.cov
    smoothing, confirm_hits = settings.smoothing, settings.confirm_hits
    confirm_window = settings.confirm_window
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
        lost = confirmed[t] and misses[t] > settings.max_misses
        a, c = cov[t, 0, 0], cov[t, 1, 1]
        b = 0.5 * (cov[t, 0, 1] + cov[t, 1, 0])
        largest = 0.5 * (a + c) + math.sqrt(0.25 * (a - c) ** 2 + b * b)
        keep[t] = not (hopeless or lost or largest > settings.max_variance)
    return keep


@compiled
def rebuild_in_place(
    table: TrackTable,
    keep: NDArray[np.bool_],
    z: NDArray[np.float64],
    new_probability: NDArray[np.float64],
    next_id: int,
    settings: TrackSettings,
) -> int:
    """Move the rows in ``keep`` (in order) to the front, then add one new track per row of ``z``.

    The buffers must have room for ``keep.sum() + len(z)`` rows.

    Returns:
        The number of tracks now in the buffers.
    """
    mean, cov, track_id, hits = table.mean, table.cov, table.track_id, table.hits
    age, misses, probability = table.age, table.misses, table.probability
    confirmed, origin, travel = table.confirmed, table.origin, table.travel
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
        cov[i] = settings.initial_cov
        track_id[i] = next_id + j
        hits[i] = 1
        age[i] = 1
        misses[i] = 0
        probability[i] = new_probability[j]
        confirmed[i] = settings.is_confirmed_at_once
        origin[i, 0] = z[j, 0]
        origin[i, 1] = z[j, 1]
        travel[i] = 0.0
        i += 1
    return i


@compiled
def report(
    table: TrackTable,
    n: int,
    settings: TrackSettings,
    pose: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float32], NDArray[np.float64], NDArray[np.int64]]:
    """Pick the reported tracks of the first ``n`` rows; move them into the laser frame at ``pose``.

    Returns:
        The arguments of :meth:`legdet.results.tracks.Tracks.from_kernel`: states ``R' (p - t),
        R' v`` (4, k); probabilities (float32, clipped to [0, 1]); position covariances
        ``R' P R`` (k, 2, 2); and ids, scans since the start and consecutive misses (3, k).
    """
    mean, cov, probability = table.mean, table.cov, table.probability
    is_shown = table.confirmed[:n] & (table.misses[:n] <= settings.max_reported_misses)
    is_shown &= probability[:n] >= settings.min_reported_probability
    rows = np.flatnonzero(is_shown)
    k = rows.size
    state = np.empty((4, k))
    out = np.empty((k, 2, 2))
    p_out = np.empty(k, np.float32)
    counts = np.empty((3, k), np.int64)
    c, s = math.cos(pose[2]), math.sin(pose[2])
    for i in range(k):
        t = rows[i]
        counts[0, i] = table.track_id[t]
        counts[1, i] = table.age[t] - 1
        counts[2, i] = table.misses[t]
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
    table: TrackTable,
    settings: TrackSettings,
    n: int,
    next_id: int,
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    detected_probability: NDArray[np.float32],
    is_static: NDArray[np.bool_],
    pose: NDArray[np.float64],
    dt: float,
) -> tuple[
    int, int, NDArray[np.float64], NDArray[np.float32], NDArray[np.float64], NDArray[np.int64]
]:
    """Do one scan of the tracker (rules 3 to 7 of :mod:`legdet.track.tracker`) in place.

    The buffers hold ``n`` tracks and must have room for ``n + len(x)``.

    Args:
        table: The track buffers, a :class:`TrackTable` or its :func:`legdet.jit.packed`.
        settings: The settings, a :class:`TrackSettings` or its :func:`legdet.jit.packed`.
        n: Tracks held.
        next_id: Id of the next new track.
        x: Detected people's x in the laser frame (m), (m,).
        y: Their y (m).
        detected_probability: Their probabilities, float32 (m,).
        is_static: Whether each stands on static clutter (:mod:`legdet.track.static_map`): it
            counts only for a track that has travelled ``settings.moved_m``, else it is dropped.
        pose: Laser pose (x, y, yaw) in the fixed frame.
        dt: Time step (s).

    Returns:
        The number of tracks now held, the number of new tracks, and the report of
        :func:`report`.
    """
    table, settings = TrackTable(*table), TrackSettings(*settings)  # named again: legdet.jit
    mean, origin, travel = table.mean, table.origin, table.travel
    mean_n, cov_n = mean[:n], table.cov[:n]
    measurement_std, gate = settings.measurement_std, settings.gate
    predict_in_place(mean_n, cov_n, dt, settings.acceleration_std)
    z = to_fixed_frame(x, y, pose)
    d2 = mahalanobis_squared_fast(mean_n, cov_n, z, measurement_std)
    if is_static.any():
        usable = np.empty(x.size, np.bool_)
        for k in range(x.size):
            usable[k] = not is_static[k]
            for t in range(n):
                if usable[k]:
                    break
                usable[k] = travel[t] >= settings.moved_m and d2[t, k] <= gate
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
    keep = apply_scan(table, n, track_of, matched, settings)
    is_new = np.ones(x.size, np.bool_)
    is_new[det_of] = False
    n_new = int(is_new.sum())
    fresh = np.empty(n_new)
    at = 0
    for k in range(x.size):
        if is_new[k]:
            fresh[at] = detected_probability[k]
            at += 1
    n = rebuild_in_place(table, keep, z[is_new], fresh, next_id, settings)
    shown = report(table, n, settings, pose)
    return n, n_new, shown[0], shown[1], shown[2], shown[3]
