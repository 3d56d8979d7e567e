from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import pytest
from numpy.typing import ArrayLike

from legdet.segment import Segments
from legdet.sensors.laser import Scan

MakeSegments = Callable[..., Segments]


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
