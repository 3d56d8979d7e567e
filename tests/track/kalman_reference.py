"""The plain numpy Kalman filter: the reference the compiled kernels of legdet.track.kalman are
tested against (vectorized over tracks; used only by the tests)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from legdet.track.kalman import process_noise, transition


def predict(
    mean: NDArray[np.float64], cov: NDArray[np.float64], dt: float, acceleration_std: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Move every track forward by one time step.

    Args:
        mean: States, shape (n, 4).
        cov: Covariances, shape (n, 4, 4).
        dt: Time step (s); 0 leaves the tracks as they are.
        acceleration_std: Standard deviation of the random acceleration per axis (m/s^2).

    Returns:
        The predicted states (n, 4) and covariances (n, 4, 4).
    """
    f = transition(dt)
    q = process_noise(dt, acceleration_std)
    return mean @ f.T, f @ cov @ f.T + q


def _innovation_covariance(cov: NDArray[np.float64], measurement_std: float) -> NDArray[np.float64]:
    """Return S = H P H' + R for every track, shape (n, 2, 2)."""
    return cov[:, :2, :2] + np.eye(2) * measurement_std**2


def mahalanobis_squared(
    mean: NDArray[np.float64],
    cov: NDArray[np.float64],
    z: NDArray[np.float64],
    measurement_std: float,
) -> NDArray[np.float64]:
    """Return the squared Mahalanobis distance of every detection from every track's prediction.

    ``d^2 = nu' S^-1 nu`` with the innovation ``nu = z - H x`` and its covariance
    ``S = H P H' + R``; under the model it follows a chi-square law with 2 degrees of freedom.

    Args:
        mean: Predicted states, shape (n, 4).
        cov: Predicted covariances, shape (n, 4, 4).
        z: Detected positions, shape (m, 2) (m).
        measurement_std: Standard deviation of a detection per axis (m).

    Returns:
        Distances squared, shape (n, m).
    """
    s_inv = np.linalg.inv(_innovation_covariance(cov, measurement_std))
    nu = z[None, :, :] - mean[:, None, :2]
    d2: NDArray[np.float64] = np.einsum("nmi,nij,nmj->nm", nu, s_inv, nu)
    return d2


def update(
    mean: NDArray[np.float64],
    cov: NDArray[np.float64],
    z: NDArray[np.float64],
    measurement_std: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Correct every track with its own detection.

    Args:
        mean: Predicted states, shape (n, 4).
        cov: Predicted covariances, shape (n, 4, 4).
        z: The detection of each track, shape (n, 2) (m).
        measurement_std: Standard deviation of a detection per axis (m).

    Returns:
        The corrected states (n, 4) and covariances (n, 4, 4).
    """
    r = np.eye(2) * measurement_std**2
    s = _innovation_covariance(cov, measurement_std)
    gain = cov[:, :, :2] @ np.linalg.inv(s)  # K = P H' S^-1, shape (n, 4, 2)
    nu = z - mean[:, :2]
    new_mean = mean + np.einsum("nij,nj->ni", gain, nu)
    i_kh = np.eye(4) - np.concatenate([gain, np.zeros_like(gain)], axis=2)  # I - K H
    new_cov = i_kh @ cov @ np.swapaxes(i_kh, 1, 2) + gain @ r @ np.swapaxes(gain, 1, 2)
    return new_mean, new_cov
