"""The domain gap: known answers on generated samples (same, shifted, different only in range)."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.typing import NDArray

from legdet.errors import FeatureError
from legdet.experiments.bench.domain import (
    DomainSample,
    domain_auc,
    feature_gaps,
    measure_gap,
    range_weights,
)

COLUMNS = ("a", "b", "c")
N = 600


def _sample(
    sim: NDArray[np.float64],
    real: NDArray[np.float64],
    sim_range: NDArray[np.float64],
    real_range: NDArray[np.float64],
    *,
    weighted: bool = True,
) -> DomainSample:
    range_m = np.concatenate([sim_range, real_range])
    is_sim = np.concatenate([np.ones(len(sim), np.bool_), np.zeros(len(real), np.bool_)])
    weight = range_weights(range_m, is_sim) if weighted else np.ones(range_m.size)
    return DomainSample(COLUMNS, np.vstack([sim, real]), range_m, is_sim, weight)


def _same_range(rng: np.random.Generator) -> NDArray[np.float64]:
    return rng.uniform(1.0, 4.0, N)


def test_range_weights_equalise_every_band_and_drop_unshared_ones() -> None:
    range_m = np.array([0.1, 0.2, 0.3, 0.7, 0.6, 1.2])
    is_sim = np.array([True, True, False, True, False, True])
    weight = range_weights(range_m, is_sim, band_m=0.5)
    # band 0: 2 sim, 1 real; band 1: 1 sim, 1 real; band 2: sim only
    np.testing.assert_allclose(weight, [0.5, 0.5, 1.0, 1.0, 1.0, 0.0])


def test_range_weights_reject_a_band_that_is_not_positive() -> None:
    with pytest.raises(FeatureError, match=r"band_m is 0.0; expected > 0"):
        range_weights(np.ones(3), np.ones(3, np.bool_), band_m=0.0)


def test_two_samples_of_one_distribution_are_indistinguishable() -> None:
    rng = np.random.default_rng(0)
    sample = _sample(
        rng.normal(size=(N, 3)), rng.normal(size=(N, 3)), _same_range(rng), _same_range(rng)
    )
    auc, per_fold = domain_auc(sample, seed=0)
    assert abs(auc - 0.5) < 0.08
    assert len(per_fold) == 5


def test_clearly_shifted_samples_are_told_apart() -> None:
    rng = np.random.default_rng(1)
    real = rng.normal(size=(N, 3))
    real[:, 1] += 4.0
    sample = _sample(rng.normal(size=(N, 3)), real, _same_range(rng), _same_range(rng))
    auc, _ = domain_auc(sample, seed=0)
    assert auc > 0.97
    gaps = feature_gaps(sample)
    assert gaps[0].name == "b"
    assert gaps[0].auc > 0.97
    assert gaps[0].real_median > gaps[0].sim_median + 3.0
    assert all(g.auc < 0.6 for g in gaps[1:])


def test_range_weights_hide_a_difference_in_range_alone() -> None:
    rng = np.random.default_rng(2)
    sim_range = rng.uniform(1.0, 5.0, 2 * N)
    real_range = 1.0 + 4.0 * rng.uniform(size=2 * N) ** 0.25  # mostly far: density ~ r^3

    def features(r: NDArray[np.float64]) -> NDArray[np.float64]:
        noise = rng.normal(size=(r.size, 3))
        return np.column_stack([r + 0.05 * noise[:, 0], 0.1 * r + noise[:, 1], noise[:, 2]])

    sim, real = features(sim_range), features(real_range)
    raw, _ = domain_auc(_sample(sim, real, sim_range, real_range, weighted=False), seed=0)
    matched, _ = domain_auc(_sample(sim, real, sim_range, real_range), seed=0)
    assert raw > 0.72
    assert matched < 0.58


def test_measure_gap_counts_the_rows_in_shared_bands() -> None:
    rng = np.random.default_rng(3)
    sim_range = np.concatenate([rng.uniform(1.0, 3.0, N), rng.uniform(8.0, 9.0, 50)])
    sample = _sample(
        rng.normal(size=(N + 50, 3)), rng.normal(size=(N, 3)), sim_range, rng.uniform(1, 3, N)
    )
    gap = measure_gap("legs", sample, target=0.65, seed=0)
    assert (gap.n_sim, gap.n_sim_all, gap.n_real, gap.n_real_all) == (N, N + 50, N, N)
    assert gap.range_span_m[1] < 3.0
    assert gap.is_met
    figures = gap.as_dict()
    assert "sample" not in figures
    assert [f["name"] for f in figures["features"]] == [g.name for g in gap.features]  # type: ignore[attr-defined]


def test_too_few_rows_in_shared_bands_is_an_error() -> None:
    rng = np.random.default_rng(4)
    sample = _sample(
        rng.normal(size=(N, 3)),
        rng.normal(size=(3, 3)),
        _same_range(rng),
        rng.uniform(1.0, 2.0, 3),
    )
    with pytest.raises(FeatureError, match=r"3 real rows in shared range bands; expected at"):
        domain_auc(sample, seed=0)


def test_a_sample_whose_columns_do_not_match_is_an_error() -> None:
    with pytest.raises(FeatureError, match=r"values have shape \(4, 2\); expected \(n, 3\)"):
        DomainSample(COLUMNS, np.zeros((4, 2)), np.ones(4), np.ones(4, np.bool_), np.ones(4))
