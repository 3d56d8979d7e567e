from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray

from legdet.config import SegmentConfig
from legdet.experiments.bench.reference import reference_features
from legdet.features.leigh import LEIGH
from legdet.features.paper import PAPER
from legdet.features.registry import feature_set
from legdet.segment import Segments, segment_scans
from legdet.sensors.laser import Scan

MakeSegments = Callable[..., Segments]

PAPER_COLUMNS = (
    "depth",
    "width",
    "perimeter",
    "radius",
    "sigma",
    "area",
    "distance",
    "n_points",
    "angles",
)


def _arc(cx: float, cy: float, r: float, start: float, span: float, n: int) -> NDArray[np.float64]:
    """Points of an arc, clockwise about its centre (as a CCW-scanning sensor sees a body)."""
    t = start - np.linspace(0.0, span, n)
    return np.column_stack([cx + r * np.cos(t), cy + r * np.sin(t)])


def _interior_angle_sum(p: NDArray[np.float64]) -> float:
    """Sum of the interior angles of the closed polygon of a convex (or flat) point sequence."""
    prev = np.roll(p, 1, axis=0) - p
    nxt = np.roll(p, -1, axis=0) - p
    cos = (prev * nxt).sum(axis=1) / (np.linalg.norm(prev, axis=1) * np.linalg.norm(nxt, axis=1))
    return float(np.arccos(np.clip(cos, -1.0, 1.0)).sum())


def test_columns_and_order() -> None:
    assert PAPER.columns == PAPER_COLUMNS
    assert feature_set("paper") is PAPER
    assert PAPER.name == "paper"
    assert {f.name: f.unit for f in PAPER.features} == {
        "depth": "m",
        "width": "m",
        "perimeter": "m",
        "radius": "m",
        "sigma": "m^2",
        "area": "m^2",
        "distance": "m",
        "n_points": "1",
        "angles": "rad",
    }


def test_right_triangle_by_hand(make_segments: MakeSegments) -> None:
    values = PAPER.compute(make_segments([[[3.0, 0.0], [2.0, 0.0], [2.0, 1.0]]]))[0]
    row = dict(zip(PAPER.columns, values, strict=True))
    # Chord from (3, 0) to (2, 1); the middle point lies sqrt(2)/2 off it.
    assert row["width"] == pytest.approx(math.sqrt(2.0))
    assert row["depth"] == pytest.approx(math.sqrt(2.0) / 2.0)
    assert row["perimeter"] == pytest.approx(2.0 + math.sqrt(2.0))
    assert row["radius"] == pytest.approx(math.sqrt(2.0) / 2.0)
    assert row["sigma"] == pytest.approx(0.0, abs=1e-20)
    assert row["area"] == pytest.approx(0.5)
    assert row["distance"] == pytest.approx(math.hypot(7.0 / 3.0, 1.0 / 3.0))
    assert row["n_points"] == 3.0
    assert row["angles"] == pytest.approx(math.pi / 2.0)


def test_straight_segment_by_hand(make_segments: MakeSegments) -> None:
    p = np.column_stack([np.full(5, 2.0), np.linspace(-0.2, 0.2, 5)])
    row = dict(zip(PAPER.columns, PAPER.compute(make_segments([p]))[0], strict=True))
    assert row["width"] == pytest.approx(0.4)
    assert row["depth"] == pytest.approx(0.0, abs=1e-15)
    assert row["perimeter"] == pytest.approx(0.8)
    assert row["radius"] == 10.0
    assert row["sigma"] == pytest.approx(0.0, abs=1e-20)
    assert row["area"] == pytest.approx(0.0, abs=1e-15)
    assert row["distance"] == pytest.approx(2.0)
    assert row["angles"] == pytest.approx(math.pi)


def test_features_equal_the_reference_on_simulated_scans(lms_scans: list[Scan]) -> None:
    segments = segment_scans(lms_scans, SegmentConfig())
    assert segments.n_segments > 1000
    values = PAPER.compute(segments)
    expected = np.array(
        [
            reference_features(np.column_stack(segments.points_of(i)))
            for i in range(segments.n_segments)
        ]
    )
    bad = ~np.isclose(values, expected, rtol=1e-7, atol=1e-10)
    problems = [
        f"{column}: {int(bad[:, j].sum())} segments, n_points "
        f"{sorted(set(values[bad[:, j], 7].astype(int).tolist()))}"
        for j, column in enumerate(PAPER.columns)
        if bad[:, j].any()
    ]
    assert not problems, "; ".join(problems)


def test_angles_separate_shapes_that_the_interior_angle_sum_cannot(
    make_segments: MakeSegments,
) -> None:
    n = 9
    # A 20 cm piece of wall 3 m ahead, and the near half of a 6 cm leg 2 m ahead.
    wall = np.column_stack([np.full(n, 3.0), np.linspace(-0.1, 0.1, n)])
    leg = _arc(2.0, 0.0, 0.06, 1.5 * math.pi, math.pi, n)
    angles = PAPER.compute(make_segments([wall, leg]))[:, PAPER.columns.index("angles")]
    assert angles[0] == pytest.approx(math.pi)
    assert angles[1] == pytest.approx(math.pi / 2.0)
    assert angles[0] - angles[1] > 1.0
    # The literal "sum of the internal angles of the polygon" is (n - 2) pi for both.
    assert _interior_angle_sum(wall) == pytest.approx((n - 2) * math.pi)
    assert _interior_angle_sum(leg) == pytest.approx((n - 2) * math.pi)


def test_angles_do_not_depend_on_the_point_count(make_segments: MakeSegments) -> None:
    arcs = [_arc(2.0, 0.0, 0.06, 1.5 * math.pi, math.pi, n) for n in (4, 7, 15, 40)]
    angles = PAPER.compute(make_segments(arcs))[:, PAPER.columns.index("angles")]
    np.testing.assert_allclose(angles, math.pi / 2.0, atol=1e-9)


@st.composite
def point_sets(draw: st.DrawFn) -> list[NDArray[np.float64]]:
    """Segments of random points, with duplicates, collinear runs and coincident points."""
    parts = []
    for _ in range(draw(st.integers(1, 6))):
        n = draw(st.integers(1, 25))
        kind = draw(st.sampled_from(["random", "duplicates", "collinear", "identical"]))
        coord = st.floats(-30.0, 30.0, allow_nan=False)
        if kind == "random":
            p = np.array(draw(st.lists(st.tuples(coord, coord), min_size=n, max_size=n)))
        elif kind == "duplicates":
            base = draw(st.lists(st.tuples(coord, coord), min_size=1, max_size=3))
            picks = draw(st.lists(st.integers(0, len(base) - 1), min_size=n, max_size=n))
            p = np.array([base[i] for i in picks])
        elif kind == "collinear":
            x0, y0, dx, dy = (draw(coord) for _ in range(4))
            t = np.array(draw(st.lists(st.floats(-2.0, 2.0), min_size=n, max_size=n)))
            p = np.column_stack([x0 + t * dx, y0 + t * dy])
        else:
            p = np.tile([draw(coord), draw(coord)], (n, 1))
        parts.append(p.reshape(-1, 2).astype(np.float64))
    return parts


@settings(max_examples=300, deadline=None)
@given(point_sets(), st.data())
def test_features_are_always_finite(parts: list[NDArray[np.float64]], data: st.DataObject) -> None:
    flags = data.draw(st.lists(st.booleans(), min_size=len(parts), max_size=len(parts)))
    seg = Segments(
        x=np.concatenate([p[:, 0] for p in parts]),
        y=np.concatenate([p[:, 1] for p in parts]),
        beam=np.arange(sum(len(p) for p in parts), dtype=np.int32),
        offsets=np.concatenate([[0], np.cumsum([len(p) for p in parts])]),
        scan_index=np.zeros(len(parts), np.int64),
        occluded_before=np.array(flags, bool),
        occluded_after=np.array(flags[::-1], bool),
    )
    for fs in (PAPER, LEIGH):
        values = fs.compute(seg)  # raises FeatureError on any non-finite value
        assert values.shape == (len(parts), len(fs.columns))
        assert np.isfinite(values).all()
    paper = PAPER.compute(seg)
    sizes = np.array([len(p) for p in parts])
    np.testing.assert_array_equal(paper[:, PAPER.columns.index("n_points")], sizes)
    assert (paper[:, :7] >= 0.0).all()
    assert (paper[sizes >= 3, PAPER.columns.index("radius")] <= 10.0).all()
    angles = paper[:, PAPER.columns.index("angles")]
    assert ((angles >= 0.0) & (angles <= 2.0 * math.pi)).all()
