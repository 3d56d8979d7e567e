"""The inference-time protocol: batches, calls, figures and the table (no timing asserts)."""

from __future__ import annotations

import logging
import math

import numpy as np
import pytest
from numpy.typing import NDArray

from legdet.errors import ConfigError, FeatureError
from legdet.experiments.timing import (
    PAPER_MACHINE,
    InferenceTime,
    format_timing,
    inference_time,
    split_batches,
)
from legdet.learn.evaluate import PAPER_TABLE2_TIMING


class Recorder:
    """A fake predict_proba that records the batches it is given."""

    def __init__(self) -> None:
        self.batches: list[NDArray[np.float32]] = []

    def __call__(self, X: NDArray[np.float32]) -> NDArray[np.float64]:
        self.batches.append(X.copy())
        return np.full((X.shape[0], 2), 0.5)


def _rows(n: int, n_features: int = 3) -> NDArray[np.float32]:
    """Rows whose first column is their index, so batches can be traced back."""
    X = np.zeros((n, n_features), np.float32)
    X[:, 0] = np.arange(n)
    return X


def test_disjoint_batches() -> None:
    fake = Recorder()
    result = inference_time(fake, _rows(20_000), "fake", warmup=3)
    assert len(fake.batches) == 3 + 19
    timed = fake.batches[3:]
    assert all(b.shape == (1000, 3) and b.dtype == np.float32 for b in timed)
    assert all(b.flags.c_contiguous for b in timed)
    ids = np.concatenate([b[:, 0] for b in timed]).astype(np.int64)
    assert np.unique(ids).size == 19 * 1000  # no row in two batches
    for k in range(3):  # warm-up reuses the first batches
        np.testing.assert_array_equal(fake.batches[k], timed[k])
    assert result.sampling == "disjoint"
    assert (result.model, result.n_splits, result.batch) == ("fake", 19, 1000)
    assert math.isfinite(result.mean_ms)
    assert result.mean_ms >= 0
    assert math.isfinite(result.std_ms)
    assert result.std_ms >= 0
    assert "cpu" in result.machine
    assert result.as_dict()["model"] == "fake"


def test_seeded() -> None:
    a, b, c = Recorder(), Recorder(), Recorder()
    for fake, seed in ((a, 1), (b, 1), (c, 2)):
        inference_time(fake, _rows(500), "fake", n_splits=4, batch=100, seed=seed, warmup=0)
    assert all(np.array_equal(x, y) for x, y in zip(a.batches, b.batches, strict=True))
    assert not all(np.array_equal(x, y) for x, y in zip(a.batches, c.batches, strict=True))


def test_overlapping_batches(caplog: pytest.LogCaptureFixture) -> None:
    fake = Recorder()
    with caplog.at_level(logging.WARNING, logger="legdet.experiments.timing"):
        result = inference_time(fake, _rows(150), "fake", n_splits=5, batch=100, warmup=0)
    assert result.sampling == "overlapping"
    assert "sampling overlapping" in caplog.text
    assert len(fake.batches) == 5
    batches = [b[:, 0].astype(np.int64) for b in fake.batches]
    assert all(np.unique(ids).size == 100 for ids in batches)  # distinct rows within a batch
    assert len({tuple(sorted(ids)) for ids in batches}) == 5  # distinct batches


def test_with_replacement(caplog: pytest.LogCaptureFixture) -> None:
    fake = Recorder()
    with caplog.at_level(logging.WARNING, logger="legdet.experiments.timing"):
        result = inference_time(fake, _rows(10, 2), "tiny", n_splits=3, batch=50, warmup=1)
    assert result.sampling == "with replacement"
    assert "with replacement" in caplog.text
    assert len(fake.batches) == 4
    assert all(b.shape == (50, 2) for b in fake.batches)


def test_converts_to_float32() -> None:
    fake = Recorder()
    inference_time(fake, _rows(40).astype(np.float64), "fake", n_splits=2, batch=20, warmup=0)
    assert all(b.dtype == np.float32 for b in fake.batches)


def test_split_batches_shapes() -> None:
    indices, sampling = split_batches(100, 4, 25, seed=0)
    assert sampling == "disjoint"
    assert sorted(np.concatenate(indices).tolist()) == list(range(100))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"n_splits": 1}, "n_splits=1"),
        ({"batch": 0}, "batch=0"),
        ({"warmup": -1}, "warmup=-1"),
    ],
)
def test_config_errors(kwargs: dict[str, int], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        inference_time(Recorder(), _rows(10), "fake", **kwargs)


@pytest.mark.parametrize(
    ("X", "match"),
    [
        (np.zeros(10, np.float32), r"got \(10,\)"),
        (np.zeros((0, 3), np.float32), r"got \(0, 3\)"),
        (np.array([["a", "b"]]), "not numeric"),
    ],
)
def test_data_errors(X: NDArray[np.float32], match: str) -> None:
    with pytest.raises(FeatureError, match=match):
        inference_time(Recorder(), X, "fake")


def _timing(model: str, mean_ms: float, std_ms: float) -> InferenceTime:
    return InferenceTime(
        model=model,
        mean_ms=mean_ms,
        std_ms=std_ms,
        n_splits=19,
        batch=1000,
        machine={"cpu": "Test CPU", "cores": "4", "python": "3.11.0"},
    )


def test_format_timing() -> None:
    rows = [_timing("XGBoost", 2.04, 0.9), _timing("KNN", 50.0, 0.3)]
    text = format_timing(rows, PAPER_TABLE2_TIMING)
    lines = text.splitlines()
    assert lines[0] == "| Model | Mean (ms) | STD (ms) |"
    assert lines[2] == "| XGBoost | **2.0** (paper 2.0) | 0.9 (paper 0.4) |"
    assert lines[3] == "| KNN | 50.0 (paper 57.4) | **0.3** (paper 4.8) |"
    assert "19 batches of 1,000 rows (disjoint)" in text
    assert "Machine: Test CPU, 4 cores, python 3.11.0." in text
    assert PAPER_MACHINE in text
    plain = format_timing(rows, None)
    assert "paper" not in plain.lower()


def test_format_timing_needs_rows() -> None:
    with pytest.raises(FeatureError, match="no rows"):
        format_timing([], None)
