from __future__ import annotations

import importlib.util
from collections.abc import Callable, Sequence
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest
from numpy.typing import ArrayLike

from legdet.features.table import FeatureTable
from legdet.segment import Segments
from legdet.sensors.laser import Scan

MakeSegments = Callable[..., Segments]


@pytest.fixture(autouse=True)
def _own_cache(tmp_path_factory: pytest.TempPathFactory, monkeypatch: pytest.MonkeyPatch) -> Path:
    """Give every test an empty legdet cache (compiled trees), never the user's."""
    folder = tmp_path_factory.mktemp("legdet-cache")
    monkeypatch.setenv("LEGDET_CACHE_DIR", str(folder))
    return folder


@pytest.fixture(scope="session")
def lms_scans() -> list[Scan]:
    """100 seeded SICK LMS200 scans of random rooms with people and furniture (10 rooms)."""
    from legdet.sim.scenarios import simulated_scans

    return simulated_scans("random", 100, seed=7, per_seed=10)


def _make_segments(
    parts: Sequence[ArrayLike],
    occluded_before: Sequence[bool] | None = None,
    occluded_after: Sequence[bool] | None = None,
) -> Segments:
    points = [np.asarray(p, np.float64).reshape(-1, 2) for p in parts]
    sizes = [len(p) for p in points]
    n = len(points)
    stacked = np.concatenate(points) if points else np.zeros((0, 2))
    return Segments(
        x=stacked[:, 0],
        y=stacked[:, 1],
        beam=np.arange(stacked.shape[0], dtype=np.int32),
        offsets=np.concatenate([[0], np.cumsum(sizes)]),
        scan_index=np.zeros(n, np.int64),
        occluded_before=np.array([False] * n if occluded_before is None else occluded_before, bool),
        occluded_after=np.array([False] * n if occluded_after is None else occluded_after, bool),
    )


@pytest.fixture
def make_segments() -> MakeSegments:
    """Build ``Segments`` of one scan from a list of (n, 2) point arrays (and occlusion flags)."""
    return _make_segments


REAL_POSITIVES = tuple(f"positive_{k}.bag:/training_scan" for k in range(1, 7))
"""Recording names of a table laid out as the leg_tracker bags' (six positive recordings)."""
REAL_LASERS = tuple(f"negative_2.bag:/{side}_scan" for side in ("left", "rear", "right"))
"""The three lasers of its negative recording."""


def _real_rows(recording: str, label: int, n_scans: int, per_scan: int, seed: int) -> FeatureTable:
    rng = np.random.default_rng(seed)
    n = n_scans * per_scan
    scan = np.repeat(np.arange(n_scans), per_scan)
    centre = 1.0 if label == 1 else 0.0  # feature "a": legs near 1, not legs near 0
    return FeatureTable(
        feature_set="test",
        columns=("a",),
        values=(centre + 0.3 * rng.standard_normal(n))[:, None],
        source=np.full(n, "bag"),
        recording=np.full(n, recording),
        scan_index=scan.astype(np.int64),
        segment_index=np.tile(np.arange(per_scan), n_scans).astype(np.int64),
        stamp=(scan * 0.1).astype(np.float64),
        x=rng.uniform(1, 5, n),
        y=rng.uniform(-2, 2, n),
        range=np.ones(n),
        label=np.full(n, label, np.int8),
    )


@pytest.fixture(scope="session")
def real_like_table() -> FeatureTable:
    """A labelled table in the leg_tracker layout: 6 positive recordings (2 legs a scan, 20
    scans, plus unknown rows in the first), 3 negative lasers (10 segments a scan, 30 scans)."""
    parts = [_real_rows(name, 1, 20, 2, k) for k, name in enumerate(REAL_POSITIVES)]
    parts.append(_real_rows(REAL_POSITIVES[0], -1, 5, 3, 99))
    parts += [_real_rows(name, 0, 30, 10, 10 + k) for k, name in enumerate(REAL_LASERS)]
    return FeatureTable.concatenate(parts)


@pytest.fixture(scope="session")
def tf_bags() -> ModuleType:
    """Builders of transform messages for generated bags (``io/tf_bags.py``)."""
    path = Path(__file__).parent / "io" / "tf_bags.py"
    spec = importlib.util.spec_from_file_location("tf_bags", path)
    assert spec is not None
    assert spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
