from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
from numpy.typing import NDArray

from legdet.config import SegmentConfig
from legdet.features.geometry import RADIUS_CAP_M
from legdet.features.leigh import LEIGH
from legdet.features.registry import feature_set
from legdet.segment import Segments, segment_scans
from legdet.sensors.laser import Scan

MakeSegments = Callable[..., Segments]

LEIGH_COLUMNS = (
    "num_points",
    "std",
    "avg_median_dev",
    "width_first_last",
    "linearity",
    "circularity",
    "radius_kasa",
    "boundary_length",
    "boundary_regularity",
    "mean_curvature",
    "mean_angular_difference",
    "iav",
    "std_iav",
    "distance_median",
    "distance_per_point",
    "occluded_after",
    "occluded_before",
)


def _row(make_segments: MakeSegments, points: list[list[float]]) -> dict[str, float]:
    values = LEIGH.compute(make_segments([points]))[0]
    return dict(zip(LEIGH.columns, values.tolist(), strict=True))


def _ccw(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """Counter-clockwise angle from vectors a to vectors b (rows), in [0, 2 pi)."""
    theta = np.arctan2(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], (a * b).sum(axis=1))
    out: NDArray[np.float64] = np.where(theta < 0.0, theta + 2.0 * math.pi, theta)
    return out


def _plain_leigh(p: NDArray[np.float64], before: bool, after: bool) -> list[float]:
    """The 17 definitions, one segment at a time, in plain numpy."""
    n = len(p)
    median = np.median(p, axis=0)
    steps = np.linalg.norm(np.diff(p, axis=0), axis=1)
    centred = p - p.mean(axis=0)
    smallest = max(float(np.linalg.eigvalsh(centred.T @ centred / n)[0]), 0.0)
    # Kasa: least squares of x^2 + y^2 = 2 a x + 2 b y + c.
    design = np.column_stack([2.0 * p, np.ones(n)])
    (a, b, c), *_ = np.linalg.lstsq(design, (p**2).sum(axis=1), rcond=None)
    radius = math.sqrt(c + a * a + b * b)
    if radius > RADIUS_CAP_M:
        radius, circularity = RADIUS_CAP_M, n * smallest
    else:
        circularity = float(((np.hypot(p[:, 0] - a, p[:, 1] - b) - radius) ** 2).sum())
    prev, mid, nxt = p[:-2], p[1:-1], p[2:]
    sides = (
        np.linalg.norm(nxt - mid, axis=1)
        * np.linalg.norm(prev - mid, axis=1)
        * np.linalg.norm(nxt - prev, axis=1)
    )
    u, v = prev - mid, nxt - mid
    cross = np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])
    inscribed = _ccw(p[0] - mid, p[-1] - mid)
    distance = float(np.linalg.norm(median))
    return [
        n,
        float(np.sqrt((centred**2).sum() / (n - 1))),
        float(np.linalg.norm(p - median, axis=1).mean()),
        float(np.linalg.norm(p[-1] - p[0])),
        n * smallest,
        circularity,
        radius,
        float(steps.sum()),
        float(np.std(steps, ddof=1)),
        float(np.mean(2.0 * cross / sides)),
        float(np.mean(_ccw(nxt - mid, prev - mid))),
        float(inscribed.mean()),
        float(np.std(inscribed, ddof=1)) if n > 3 else 0.0,
        distance,
        distance / n,
        float(after),
        float(before),
    ]


def test_columns_and_order() -> None:
    assert LEIGH.columns == LEIGH_COLUMNS
    assert len(LEIGH.columns) == 17
    assert feature_set("leigh") is LEIGH
    assert LEIGH.name == "leigh"


def test_right_angle_by_hand(make_segments: MakeSegments) -> None:
    # (1, 0), (0, 0), (0, 1), moved to (2, 3): a right angle at the middle point.
    row = _row(make_segments, [[3.0, 3.0], [2.0, 3.0], [2.0, 4.0]])
    assert row["num_points"] == 3.0
    assert row["std"] == pytest.approx(math.sqrt(2.0 / 3.0))
    assert row["avg_median_dev"] == pytest.approx(2.0 / 3.0)  # median point (2, 3)
    assert row["width_first_last"] == pytest.approx(math.sqrt(2.0))
    assert row["linearity"] == pytest.approx(1.0 / 3.0)
    assert row["circularity"] == pytest.approx(0.0, abs=1e-20)
    assert row["radius_kasa"] == pytest.approx(math.sqrt(2.0) / 2.0)
    assert row["boundary_length"] == pytest.approx(2.0)
    assert row["boundary_regularity"] == pytest.approx(0.0)
    assert row["mean_curvature"] == pytest.approx(math.sqrt(2.0))  # 1 / circumradius
    # From the next neighbour (0, 1) counter-clockwise to the previous one (1, 0): 270 degrees.
    assert row["mean_angular_difference"] == pytest.approx(1.5 * math.pi)
    assert row["iav"] == pytest.approx(math.pi / 2.0)
    assert row["std_iav"] == 0.0
    assert row["distance_median"] == pytest.approx(math.sqrt(13.0))
    assert row["distance_per_point"] == pytest.approx(math.sqrt(13.0) / 3.0)


def test_uneven_straight_segment_by_hand(make_segments: MakeSegments) -> None:
    row = _row(make_segments, [[0.0, 0.0], [1.0, 0.0], [3.0, 0.0], [6.0, 0.0]])
    assert row["num_points"] == 4.0
    assert row["std"] == pytest.approx(math.sqrt(7.0))
    assert row["avg_median_dev"] == pytest.approx(2.0)  # median point (2, 0)
    assert row["width_first_last"] == pytest.approx(6.0)
    assert row["linearity"] == pytest.approx(0.0, abs=1e-15)
    assert row["circularity"] == pytest.approx(0.0, abs=1e-15)
    assert row["radius_kasa"] == RADIUS_CAP_M
    assert row["boundary_length"] == pytest.approx(6.0)
    assert row["boundary_regularity"] == pytest.approx(1.0)  # steps 1, 2, 3
    assert row["mean_curvature"] == 0.0
    assert row["mean_angular_difference"] == pytest.approx(math.pi)
    assert row["iav"] == pytest.approx(math.pi)
    assert row["std_iav"] == pytest.approx(0.0, abs=1e-12)
    assert row["distance_median"] == pytest.approx(2.0)
    assert row["distance_per_point"] == pytest.approx(0.5)


def test_one_and_two_points(make_segments: MakeSegments) -> None:
    one = _row(make_segments, [[3.0, 4.0]])
    assert one["num_points"] == 1.0
    assert one["std"] == 0.0
    assert one["avg_median_dev"] == 0.0
    assert one["width_first_last"] == 0.0
    assert one["radius_kasa"] == 0.0
    assert one["boundary_length"] == 0.0
    assert one["boundary_regularity"] == 0.0
    assert one["mean_curvature"] == 0.0
    assert one["mean_angular_difference"] == pytest.approx(math.pi)
    assert one["iav"] == pytest.approx(math.pi)
    assert one["std_iav"] == 0.0
    assert one["distance_median"] == pytest.approx(5.0)
    two = _row(make_segments, [[3.0, 0.0], [3.0, 0.4]])
    assert two["std"] == pytest.approx(math.sqrt(0.08))
    assert two["width_first_last"] == pytest.approx(0.4)
    assert two["radius_kasa"] == pytest.approx(0.2)
    assert two["boundary_length"] == pytest.approx(0.4)
    assert two["boundary_regularity"] == 0.0
    assert two["mean_curvature"] == 0.0
    assert two["iav"] == pytest.approx(math.pi)
    assert two["distance_median"] == pytest.approx(math.hypot(3.0, 0.2))
    assert two["distance_per_point"] == pytest.approx(math.hypot(3.0, 0.2) / 2.0)


def test_occlusion_columns_follow_the_segment_flags(make_segments: MakeSegments) -> None:
    part = [[1.0, 0.0], [1.0, 0.1], [1.0, 0.2]]
    seg = make_segments(
        [part, part, part, part],
        occluded_before=[True, False, True, False],
        occluded_after=[False, True, True, False],
    )
    values = LEIGH.compute(seg)
    np.testing.assert_array_equal(values[:, LEIGH.columns.index("occluded_before")], [1, 0, 1, 0])
    np.testing.assert_array_equal(values[:, LEIGH.columns.index("occluded_after")], [0, 1, 1, 0])
    # Nothing else depends on the flags.
    others = [j for j, c in enumerate(LEIGH.columns) if not c.startswith("occluded")]
    np.testing.assert_array_equal(values[1:, others], np.repeat(values[:1, others], 3, axis=0))


def test_features_equal_the_definitions_on_simulated_scans(lms_scans: list[Scan]) -> None:
    segments = segment_scans(lms_scans[:30], SegmentConfig(min_points=3))
    assert segments.n_segments > 300
    values = LEIGH.compute(segments)
    expected = np.array(
        [
            _plain_leigh(
                np.column_stack(segments.points_of(i)),
                bool(segments.occluded_before[i]),
                bool(segments.occluded_after[i]),
            )
            for i in range(segments.n_segments)
        ]
    )
    # The cap decision of a nearly straight set may fall either way near the cap; compare the rest.
    radius = LEIGH.columns.index("radius_kasa")
    clear = np.abs(expected[:, radius] - RADIUS_CAP_M) > 0.5
    np.testing.assert_allclose(values[clear], expected[clear], rtol=1e-6, atol=1e-9)
    assert clear.mean() > 0.8
