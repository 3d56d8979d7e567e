from __future__ import annotations

import json
import math

import numpy as np
import pytest

from legdet.config import Config
from legdet.features.registry import feature_set
from legdet.features.table import LABEL_UNKNOWN
from legdet.pipeline import extract_features, extract_features_chunked
from legdet.segment import segment_scans
from legdet.sensors.laser import Scan
from legdet.version import legdet_version


def _hand_scan(stamp: float, n_objects: int) -> Scan:
    ranges = np.full(90, math.inf, np.float32)
    for k in range(n_objects):
        ranges[10 + 20 * k : 18 + 20 * k] = 1.0 + k
    return Scan(ranges, 0.0, math.radians(1.0), 0.05, 20.0, stamp=stamp)


@pytest.mark.parametrize("name", ["paper", "leigh"])
def test_table_rows_match_the_segments(lms_scans: list[Scan], name: str) -> None:
    scans = lms_scans[:4]
    config = Config().with_overrides("features", feature_set=name)
    segments, table = extract_features(
        scans, config, source="sim", recording="room", first_scan_index=10
    )
    fs = feature_set(name)
    assert table.feature_set == name
    assert table.columns == fs.columns
    assert table.n_rows == segments.n_segments > 0
    np.testing.assert_array_equal(table.values, fs.compute(segments))
    np.testing.assert_array_equal(table.scan_index, segments.scan_index + 10)
    for k in range(len(scans)):
        rows = segments.scan_index == k
        np.testing.assert_array_equal(table.segment_index[rows], np.arange(rows.sum()))
    cx, cy = segments.centroids()
    np.testing.assert_allclose(table.x, cx)
    np.testing.assert_allclose(table.y, cy)
    np.testing.assert_allclose(table.range, np.hypot(cx, cy))
    assert (table.label == LABEL_UNKNOWN).all()
    assert set(table.source.tolist()) == {"sim"}
    assert set(table.recording.tolist()) == {"room"}


def test_range_is_the_paper_distance(lms_scans: list[Scan]) -> None:
    _, table = extract_features(lms_scans[:3], Config(), source="sim", recording="room")
    np.testing.assert_allclose(table.range, table.values[:, table.columns.index("distance")])


def test_same_segmentation_as_segment_scans(lms_scans: list[Scan]) -> None:
    config = Config()
    segments, _ = extract_features(lms_scans[:3], config, source="sim", recording="r")
    expected = segment_scans(lms_scans[:3], config.segment)
    np.testing.assert_array_equal(segments.offsets, expected.offsets)
    np.testing.assert_array_equal(segments.x, expected.x)


def test_hand_made_scans_give_known_rows() -> None:
    scans = [_hand_scan(1.0, 2), _hand_scan(2.0, 0), _hand_scan(3.0, 3)]
    _, table = extract_features(scans, Config(), source="file", recording="hand")
    assert table.n_rows == 5
    assert table.scan_index.tolist() == [0, 0, 2, 2, 2]
    assert table.segment_index.tolist() == [0, 1, 0, 1, 2]
    assert table.stamp.tolist() == [1.0, 1.0, 3.0, 3.0, 3.0]
    np.testing.assert_array_equal(table.values[:, table.columns.index("n_points")], 8)
    np.testing.assert_allclose(table.range, [1.0, 2.0, 1.0, 2.0, 3.0], rtol=1e-3)


def test_metadata_describes_the_run() -> None:
    config = Config().with_overrides("segment", jump_distance_m=0.2)
    _, table = extract_features([_hand_scan(0.0, 1)], config, source="file", recording="hand")
    assert table.metadata["legdet_version"] == legdet_version()
    assert table.metadata["feature_set"] == "paper"
    assert table.metadata["feature_set_version"] == "1"
    assert json.loads(table.metadata["config"])["segment"]["jump_distance_m"] == 0.2


def test_no_segments_give_an_empty_table() -> None:
    empty = Scan(np.full(10, math.nan, np.float32), 0.0, 0.01, 0.1, 10.0)
    segments, table = extract_features([empty], Config(), source="file", recording="x")
    assert segments.n_segments == 0
    assert table.n_rows == 0
    assert table.values.shape == (0, 9)


def test_chunks_number_scans_across_the_recording() -> None:
    scans = [_hand_scan(float(k), 1) for k in range(5)]
    chunks = list(
        extract_features_chunked(scans, Config(), source="f", recording="r", chunk_size=2)
    )
    assert [done for done, _ in chunks] == [2, 4, 5]
    indices = np.concatenate([t.scan_index for _, t in chunks])
    assert indices.tolist() == [0, 1, 2, 3, 4]
    _, whole = extract_features(scans, Config(), source="f", recording="r")
    np.testing.assert_array_equal(np.concatenate([t.values for _, t in chunks]), whole.values)
