from __future__ import annotations

import math

import circle_fit
import numpy as np
import pytest

from legdet.experiments.bench.reference import reference_features, taubin_svd
from legdet.features.geometry import RADIUS_CAP_M


def _arc(r: float, start: float, span: float, n: int) -> np.ndarray:
    t = start + np.linspace(0.0, span, n)
    return np.column_stack([1.0 + r * np.cos(t), -2.0 + r * np.sin(t)])


@pytest.mark.parametrize("n", [3, 4, 10])
def test_taubin_svd_is_exact_on_noise_free_arcs(n: int) -> None:
    # An oracle must fit a circle through points that lie on one, three points included.
    cx, cy, r, mse = taubin_svd(_arc(0.5, 0.3, 2.0, n))
    assert (cx, cy, r) == pytest.approx((1.0, -2.0, 0.5), abs=1e-9)
    assert mse == pytest.approx(0.0, abs=1e-18)


def test_taubin_svd_agrees_with_circle_fit_on_noisy_arcs() -> None:
    rng = np.random.default_rng(5)
    for _ in range(50):
        p = _arc(rng.uniform(0.05, 2.0), rng.uniform(0, 6), rng.uniform(0.5, 5.0), 20)
        p += rng.normal(0.0, 0.01, p.shape)
        xc, yc, rc, _ = circle_fit.taubinSVD(p)
        cx, cy, r, _ = taubin_svd(p)
        if rc < RADIUS_CAP_M:
            assert (cx, cy, r) == pytest.approx((xc, yc, rc), rel=1e-9, abs=1e-12)


def test_taubin_svd_degenerate_sets() -> None:
    assert taubin_svd(np.array([[1.0, 2.0]]))[2:] == (0.0, 0.0)
    assert taubin_svd(np.array([[0.0, 0.0], [3.0, 4.0]]))[2:] == (2.5, 0.0)
    line = np.column_stack([np.linspace(0.0, 1.0, 5), np.linspace(2.0, 3.0, 5)])
    assert taubin_svd(line)[2] == RADIUS_CAP_M


def test_reference_features_of_a_right_triangle() -> None:
    depth, width, perimeter, radius, sigma, area, distance, n, angles = reference_features(
        np.array([[3.0, 0.0], [2.0, 0.0], [2.0, 1.0]])
    )
    assert (width, depth) == pytest.approx((math.sqrt(2.0), math.sqrt(2.0) / 2.0))
    assert perimeter == pytest.approx(2.0 + math.sqrt(2.0))
    assert radius == pytest.approx(math.sqrt(2.0) / 2.0)
    assert sigma == pytest.approx(0.0, abs=1e-20)
    assert area == pytest.approx(0.5)
    assert distance == pytest.approx(math.hypot(7.0 / 3.0, 1.0 / 3.0))
    assert n == 3.0
    assert angles == pytest.approx(math.pi / 2.0)
