"""The constant-velocity Kalman filter, against the textbook formulas written out per track."""

from __future__ import annotations

from types import ModuleType

import numpy as np
import pytest
from numpy.typing import NDArray

from legdet.track import kalman


def _random_tracks(
    rng: np.random.Generator, n: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    mean = rng.normal(size=(n, 4))
    a = rng.normal(size=(n, 4, 4))
    cov = a @ np.swapaxes(a, 1, 2) + 0.1 * np.eye(4)
    return mean, cov


def test_transition_moves_position_by_velocity(reference: ModuleType) -> None:
    mean = np.array([[1.0, 2.0, 0.5, -1.0]])
    moved, _ = reference.predict(mean, kalman.initial_covariance(1, 0.1, 1.0), 0.2, 1.0)
    np.testing.assert_allclose(moved, [[1.1, 1.8, 0.5, -1.0]])


def test_process_noise_is_the_white_acceleration_model() -> None:
    # sigma_a = 2, dt = 0.5: var 4; position 4 * 0.5^4 / 4 = 0.0625, cross 4 * 0.5^3 / 2 = 0.25,
    # velocity 4 * 0.5^2 = 1.
    q = kalman.process_noise(0.5, 2.0)
    np.testing.assert_allclose(np.diag(q), [0.0625, 0.0625, 1.0, 1.0])
    assert q[0, 2] == q[2, 0] == q[1, 3] == q[3, 1] == pytest.approx(0.25)
    assert q[0, 1] == q[0, 3] == q[2, 3] == 0.0


def test_zero_time_step_changes_nothing(reference: ModuleType) -> None:
    mean, cov = _random_tracks(np.random.default_rng(0), 3)
    m2, c2 = reference.predict(mean, cov, 0.0, 1.5)
    np.testing.assert_array_equal(m2, mean)
    np.testing.assert_allclose(c2, cov)


def test_batched_steps_equal_the_per_track_formulas(reference: ModuleType) -> None:
    rng = np.random.default_rng(1)
    mean, cov = _random_tracks(rng, 5)
    z = rng.normal(size=(5, 2))
    dt, sa, sz = 0.1, 1.5, 0.15
    pm, pc = reference.predict(mean, cov, dt, sa)
    um, uc = reference.update(pm, pc, z, sz)
    d2 = reference.mahalanobis_squared(pm, pc, z, sz)
    f, q = kalman.transition(dt), kalman.process_noise(dt, sa)
    h = np.hstack([np.eye(2), np.zeros((2, 2))])
    r = sz**2 * np.eye(2)
    for i in range(5):
        x = f @ mean[i]
        p = f @ cov[i] @ f.T + q
        s = h @ p @ h.T + r
        k = p @ h.T @ np.linalg.inv(s)
        np.testing.assert_allclose(pm[i], x)
        np.testing.assert_allclose(pc[i], p)
        np.testing.assert_allclose(um[i], x + k @ (z[i] - h @ x))
        np.testing.assert_allclose(uc[i], (np.eye(4) - k @ h) @ p, atol=1e-12)
        for j in range(5):
            nu = z[j] - h @ x
            assert d2[i, j] == pytest.approx(nu @ np.linalg.inv(s) @ nu)


def test_update_keeps_covariances_symmetric_and_shrinks_position(reference: ModuleType) -> None:
    mean, cov = _random_tracks(np.random.default_rng(2), 4)
    _, updated = reference.update(mean, cov, mean[:, :2] + 0.1, 0.1)
    np.testing.assert_allclose(updated, np.swapaxes(updated, 1, 2))
    assert (np.linalg.eigvalsh(updated) > 0).all()
    assert (
        np.trace(updated[:, :2, :2], axis1=1, axis2=2) < np.trace(cov[:, :2, :2], axis1=1, axis2=2)
    ).all()


def test_unit_covariance_distance_is_the_scaled_euclidean_one(reference: ModuleType) -> None:
    # P = 0 and sigma_z = 1: S = I, so d^2 is the squared Euclidean distance: 3^2 + 4^2 = 25.
    mean = np.zeros((1, 4))
    d2 = reference.mahalanobis_squared(
        mean, np.zeros((1, 4, 4)), np.array([[3.0, 4.0], [0.0, 0.0]]), 1.0
    )
    np.testing.assert_allclose(d2, [[25.0, 0.0]])


def test_empty_stacks_work(reference: ModuleType) -> None:
    mean, cov = np.zeros((0, 4)), np.zeros((0, 4, 4))
    m, c = reference.predict(mean, cov, 0.1, 1.0)
    assert m.shape == (0, 4)
    assert c.shape == (0, 4, 4)
    assert reference.mahalanobis_squared(m, c, np.zeros((3, 2)), 0.1).shape == (0, 3)


def test_compiled_kernels_equal_the_numpy_reference(reference: ModuleType) -> None:
    rng = np.random.default_rng(3)
    mean, cov = _random_tracks(rng, 6)
    z = rng.normal(size=(4, 2))
    pm, pc = reference.predict(mean, cov, 0.07, 1.5)
    m2, c2 = mean.copy(), cov.copy()
    kalman.predict_in_place(m2, c2, 0.07, 1.5)
    np.testing.assert_allclose(m2, pm)
    np.testing.assert_allclose(c2, pc, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(
        kalman.mahalanobis_squared_fast(pm, pc, z, 0.15),
        reference.mahalanobis_squared(pm, pc, z, 0.15),
        rtol=1e-9,
    )
    rows = np.array([4, 1, 2], np.int64)
    um, uc = reference.update(pm[rows], pc[rows], z[:3], 0.15)
    kalman.update_in_place(m2, c2, rows, z[:3], 0.15)
    np.testing.assert_allclose(m2[rows], um, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(c2[rows], uc, rtol=1e-9, atol=1e-12)
    untouched = [0, 3, 5]
    np.testing.assert_array_equal(m2[untouched], pm[untouched])
    largest = np.linalg.eigvalsh(pc[:, :2, :2])[:, -1]
    np.testing.assert_allclose(kalman.largest_position_variance(pc), largest, rtol=1e-12)


def test_compiled_kernels_take_empty_stacks() -> None:
    mean, cov = np.zeros((0, 4)), np.zeros((0, 4, 4))
    kalman.predict_in_place(mean, cov, 0.1, 1.0)
    assert kalman.mahalanobis_squared_fast(mean, cov, np.zeros((2, 2)), 0.1).shape == (0, 2)
    assert kalman.largest_position_variance(cov).shape == (0,)
