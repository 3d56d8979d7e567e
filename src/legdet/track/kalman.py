"""Constant-velocity Kalman filters for many tracks at once.

State of one track: ``(x, y, vx, vy)`` in a fixed frame (metres, m/s); the filter measures
``(x, y)``. Over a time step ``dt`` the state moves with its velocity, and a white random
acceleration of standard deviation ``sigma_a`` per axis (the discrete white-noise acceleration
model) adds the process noise

    Q_axis = sigma_a^2 * [[dt^4 / 4, dt^3 / 2],
                          [dt^3 / 2, dt^2    ]]

to each axis' (position, velocity) block. A detection has independent errors of standard
deviation ``sigma_z`` on x and y. The update uses the Joseph form, which keeps covariances
symmetric and positive definite. Every function works on stacks of tracks, shape ``(n, 4)``
for means and ``(n, 4, 4)`` for covariances.

The tracker calls compiled kernels (:func:`predict_in_place`, :func:`mahalanobis_squared_fast`,
:func:`update_in_place`, :func:`largest_position_variance`) every scan: at a few tracks a numpy
version's cost is the overhead of its ~40 calls, not the arithmetic. The plain numpy twin of
these steps, vectorized over tracks, is the reference they are tested against; it is used only
by the tests and lives with them (``tests/track/kalman_reference.py``).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from legdet.jit import compiled

__all__ = [
    "initial_covariance",
    "largest_position_variance",
    "mahalanobis_squared_fast",
    "predict_in_place",
    "process_noise",
    "transition",
    "update_in_place",
]


def transition(dt: float) -> NDArray[np.float64]:
    """Return the constant-velocity transition matrix for a time step.

    Args:
        dt: Time step (s).

    Returns:
        F, shape (4, 4): position plus ``dt`` times velocity; velocity unchanged.
    """
    f = np.eye(4)
    f[0, 2] = f[1, 3] = dt
    return f


def process_noise(dt: float, acceleration_std: float) -> NDArray[np.float64]:
    """Return the process noise of a white random acceleration over one time step.

    Args:
        dt: Time step (s).
        acceleration_std: Standard deviation of the acceleration per axis (m/s^2).

    Returns:
        Q, shape (4, 4), in the state order (x, y, vx, vy).
    """
    q = np.zeros((4, 4))
    var = acceleration_std**2
    q[0, 0] = q[1, 1] = var * dt**4 / 4.0
    q[0, 2] = q[2, 0] = q[1, 3] = q[3, 1] = var * dt**3 / 2.0
    q[2, 2] = q[3, 3] = var * dt**2
    return q


def initial_covariance(n: int, position_std: float, velocity_std: float) -> NDArray[np.float64]:
    """Return the covariance of ``n`` new tracks: known position, unknown velocity.

    Args:
        n: Number of tracks.
        position_std: Standard deviation of the position per axis (m).
        velocity_std: Standard deviation of the velocity per axis (m/s).

    Returns:
        Diagonal covariances, shape (n, 4, 4).
    """
    diagonal = np.array([position_std**2, position_std**2, velocity_std**2, velocity_std**2])
    return np.repeat(np.diag(diagonal)[None], n, axis=0)


# --- compiled kernels: the same steps, one loop over tracks ---------------------------------------


@compiled
def predict_in_place(
    mean: NDArray[np.float64], cov: NDArray[np.float64], dt: float, acceleration_std: float
) -> None:
    """Do :func:`predict` on ``mean`` (n, 4) and ``cov`` (n, 4, 4), overwriting them."""
    var = acceleration_std * acceleration_std
    q_pp = var * dt**4 / 4.0
    q_pv = var * dt**3 / 2.0
    q_vv = var * dt * dt
    fp = np.empty((4, 4))
    for t in range(mean.shape[0]):
        mean[t, 0] += dt * mean[t, 2]
        mean[t, 1] += dt * mean[t, 3]
        p = cov[t]
        for j in range(4):  # F P: rows 0 and 1 gain dt times rows 2 and 3
            fp[0, j] = p[0, j] + dt * p[2, j]
            fp[1, j] = p[1, j] + dt * p[3, j]
            fp[2, j] = p[2, j]
            fp[3, j] = p[3, j]
        for i in range(4):  # (F P) F': columns 0 and 1 gain dt times columns 2 and 3
            p[i, 0] = fp[i, 0] + dt * fp[i, 2]
            p[i, 1] = fp[i, 1] + dt * fp[i, 3]
            p[i, 2] = fp[i, 2]
            p[i, 3] = fp[i, 3]
        for a in range(2):
            p[a, a] += q_pp
            p[a, a + 2] += q_pv
            p[a + 2, a] += q_pv
            p[a + 2, a + 2] += q_vv


@compiled
def mahalanobis_squared_fast(
    mean: NDArray[np.float64],
    cov: NDArray[np.float64],
    z: NDArray[np.float64],
    measurement_std: float,
) -> NDArray[np.float64]:
    """Do :func:`mahalanobis_squared`: distances squared, shape (n, m)."""
    r = measurement_std * measurement_std
    n, m = mean.shape[0], z.shape[0]
    d2 = np.empty((n, m))
    for t in range(n):
        a = cov[t, 0, 0] + r
        b = 0.5 * (cov[t, 0, 1] + cov[t, 1, 0])
        c = cov[t, 1, 1] + r
        det = a * c - b * b
        for k in range(m):
            u = z[k, 0] - mean[t, 0]
            v = z[k, 1] - mean[t, 1]
            d2[t, k] = (c * u * u - 2.0 * b * u * v + a * v * v) / det
    return d2


@compiled
def update_in_place(
    mean: NDArray[np.float64],
    cov: NDArray[np.float64],
    rows: NDArray[np.int64],
    z: NDArray[np.float64],
    measurement_std: float,
) -> None:
    """Do :func:`update` on tracks ``rows`` with detections ``z`` (len(rows), 2), overwriting."""
    r = measurement_std * measurement_std
    gain = np.empty((4, 2))
    ikh = np.empty((4, 4))
    tmp = np.empty((4, 4))
    for i in range(rows.size):
        t = rows[i]
        p = cov[t]
        a = p[0, 0] + r
        b = 0.5 * (p[0, 1] + p[1, 0])
        c = p[1, 1] + r
        det = a * c - b * b
        s00, s01, s11 = c / det, -b / det, a / det  # S^-1
        for j in range(4):  # K = P H' S^-1
            gain[j, 0] = p[j, 0] * s00 + p[j, 1] * s01
            gain[j, 1] = p[j, 0] * s01 + p[j, 1] * s11
        u = z[i, 0] - mean[t, 0]
        v = z[i, 1] - mean[t, 1]
        for j in range(4):
            mean[t, j] += gain[j, 0] * u + gain[j, 1] * v
        for j in range(4):  # I - K H
            for k in range(4):
                ikh[j, k] = (1.0 if j == k else 0.0) - (gain[j, k] if k < 2 else 0.0)
        for j in range(4):  # (I - K H) P
            for k in range(4):
                acc = 0.0
                for q in range(4):
                    acc += ikh[j, q] * p[q, k]
                tmp[j, k] = acc
        for j in range(4):  # ... (I - K H)' + K R K'
            for k in range(4):
                acc = 0.0
                for q in range(4):
                    acc += tmp[j, q] * ikh[k, q]
                p[j, k] = acc + r * (gain[j, 0] * gain[k, 0] + gain[j, 1] * gain[k, 1])


@compiled
def largest_position_variance(cov: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return the largest eigenvalue of each track's position covariance (m^2), shape (n,)."""
    out = np.empty(cov.shape[0])
    for t in range(cov.shape[0]):
        a, c = cov[t, 0, 0], cov[t, 1, 1]
        b = 0.5 * (cov[t, 0, 1] + cov[t, 1, 0])
        half = 0.5 * (a - c)
        out[t] = 0.5 * (a + c) + math.sqrt(half * half + b * b)
    return out
