"""Leg probabilities averaged over the scans a segment goes on through (``detect.history_*``)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from legdet.config import Config, DetectConfig, SimConfig
from legdet.detect import LegDetector
from legdet.detect.history import (
    SPEED_COLUMN,
    HistorySettings,
    LegHistory,
    history_columns,
    model_columns,
    model_rows,
    smooth_rows,
    with_history_means,
    with_history_speed,
)
from legdet.errors import FeatureError
from legdet.features.table import FeatureTable
from legdet.sim import make_scenario, simulate

SETTINGS = HistorySettings(scans=4, radius_m=0.4, gap_s=0.5)


def _one(history: LegHistory, stamp: float, x: float, y: float, p: float) -> float:
    return float(history.update(stamp, np.array([x]), np.array([y]), np.array([p]))[0])


def test_a_segment_seen_again_gets_the_mean_of_its_last_scans() -> None:
    history = LegHistory(SETTINGS)
    got = [_one(history, 0.1 * k, 2.0 + 0.05 * k, 0.0, p) for k, p in enumerate([0.9, 0.1] * 3)]
    assert got[0] == pytest.approx(0.9)  # seen for the first time: its own
    assert got[1] == pytest.approx(0.5)
    assert got[2] == pytest.approx((0.9 + 0.1 + 0.9) / 3)
    assert got[3:] == pytest.approx([0.5, 0.5, 0.5])  # four scans in all, no more


def test_a_segment_out_of_reach_a_pause_or_a_step_back_in_time_starts_again() -> None:
    history = LegHistory(SETTINGS)
    assert _one(history, 0.0, 2.0, 0.0, 0.9) == pytest.approx(0.9)
    assert _one(history, 0.1, 2.5, 0.0, 0.1) == pytest.approx(0.1)  # 0.5 m away: a new one
    assert _one(history, 0.2, 2.5, 0.1, 0.3) == pytest.approx(0.2)  # goes on from 2.5, 0
    assert _one(history, 0.8, 2.5, 0.1, 0.7) == pytest.approx(0.7)  # after a 0.6 s pause
    assert _one(history, 0.9, 2.5, 0.1, 0.3) == pytest.approx(0.5)
    assert _one(history, 0.5, 2.5, 0.1, 0.2) == pytest.approx(0.2)  # earlier than the last
    history.reset()
    assert _one(history, 0.6, 2.5, 0.1, 0.4) == pytest.approx(0.4)


def test_each_segment_goes_on_from_the_nearest_one_and_a_scan_without_any_keeps_the_history() -> (
    None
):
    history = LegHistory(SETTINGS)
    history.update(0.0, np.array([1.0, 1.3]), np.array([0.0, 0.0]), np.array([1.0, 0.0]))
    assert history.update(0.1, np.zeros(0), np.zeros(0), np.zeros(0)).size == 0
    got = history.update(0.2, np.array([1.25, 1.05]), np.array([0.0, 0.0]), np.array([0.0, 1.0]))
    assert got == pytest.approx([0.0, 1.0])  # each took its own neighbour, not the other's


def test_one_scan_of_history_is_no_history_and_probabilities_stay_in_unit_range() -> None:
    rng = np.random.default_rng(0)
    off = LegHistory(HistorySettings(1, 0.4, 0.5))
    on = LegHistory(HistorySettings(8, 0.4, 0.5))
    for k in range(30):
        x, y, p = rng.uniform(0, 2, 6), rng.uniform(0, 2, 6), rng.uniform(0, 1, 6)
        assert off.update(0.1 * k, x, y, p) == pytest.approx(p)
        got = on.update(0.1 * k, x, y, p)
        assert np.all((got >= 0.0) & (got <= 1.0))


def _table(recording: list[str], scan: list[int], x: list[float], p_stamp: float) -> FeatureTable:
    n = len(scan)
    return FeatureTable(
        feature_set="test",
        columns=("a",),
        values=np.zeros((n, 1)),
        source=np.full(n, "bag"),
        recording=np.array(recording),
        scan_index=np.array(scan, np.int64),
        segment_index=np.zeros(n, np.int64),
        stamp=np.array(scan, np.float64) * p_stamp,
        x=np.array(x, np.float64),
        y=np.zeros(n),
        range=np.ones(n),
        label=np.full(n, -1, np.int8),
    )


def test_rows_of_a_table_get_what_the_detector_would_give_each_recording() -> None:
    # two recordings interleaved, rows out of scan order; scan 3 of "b" is missing (a pause)
    rows = [("a", 0, 1.0, 0.8), ("b", 1, 3.0, 0.6), ("a", 1, 1.1, 0.2), ("b", 0, 3.0, 0.2)]
    rows += [("a", 2, 1.1, 0.5), ("b", 9, 3.0, 1.0)]
    table = _table([r[0] for r in rows], [r[1] for r in rows], [r[2] for r in rows], 0.1)
    got = smooth_rows(table, np.array([r[3] for r in rows]), SETTINGS)
    assert got == pytest.approx([0.8, 0.4, 0.5, 0.2, 0.5, 1.0])


def test_the_detector_averages_over_its_lasers_scans_as_the_history_does() -> None:
    scans = simulate(make_scenario("group", 3, n_scans=6), SimConfig()).scans()
    every_segment = {"leg_threshold": 0.0, "single_leg_min_probability": 1.0}
    plain = LegDetector(
        "simulator", Config().with_overrides("detect", history_scans=1, **every_segment)
    )
    averaged = LegDetector("simulator", Config().with_overrides("detect", **every_segment))
    history = LegHistory(HistorySettings.of(DetectConfig()))
    moved = 0.0
    for k, scan in enumerate(scans):
        raw = plain.detect(scan, k).legs
        want = history.update(scan.stamp, raw.x, raw.y, raw.probability)
        got = averaged.detect(scan, k).legs
        assert got.probability == pytest.approx(want, abs=1e-6)
        moved = max(moved, float(np.max(np.abs(got.probability - raw.probability))))
    assert moved > 0.05  # the history did change the probabilities
    # another laser's scans have their own history; reset() forgets the first laser's
    other = replace(scans[0], frame_id="other_laser")
    first = plain.detect(scans[0], 0).legs.probability
    assert averaged.detect(other, 0).legs.probability == pytest.approx(first, abs=1e-6)
    averaged.reset()
    assert averaged.detect(scans[-1], 5).legs.probability == pytest.approx(
        plain.detect(scans[-1], 5).legs.probability, abs=1e-6
    )


def test_feature_means_follow_each_segment_back_as_far_as_asked() -> None:
    history = LegHistory(SETTINGS, feature_scans=3)
    got = []
    for k, value in enumerate([1.0, 2.0, 3.0, 4.0]):
        history.begin(0.1 * k, np.array([2.0, 5.0]), np.array([0.0, 0.0]))
        got.append(history.feature_means(np.array([[value, 10.0 * value], [-value, 0.0]])))
        history.probability_means(np.array([0.5, 0.5]))
    assert got[0] == pytest.approx(np.array([[1.0, 10.0], [-1.0, 0.0]]))  # no history yet
    assert got[1][0] == pytest.approx([1.5, 15.0])
    assert got[3][0] == pytest.approx([3.0, 30.0])  # 2, 3, 4: three scans in all
    assert got[3][1] == pytest.approx([-3.0, 0.0])  # the other segment has its own history


def test_history_columns_of_a_table_are_what_the_detector_computes() -> None:
    scans = simulate(make_scenario("random", 4, n_scans=6), SimConfig()).scans()
    detector = LegDetector("simulator")
    history = LegHistory(HistorySettings.of(DetectConfig()), feature_scans=4)
    rows, want = [], []
    for k, scan in enumerate(scans):
        segments = detector.segmenter.segment(scan)
        values = detector.feature_set.compute(segments)
        history.begin(scan.stamp, *segments.centroids())
        want.append(history.feature_means(values))
        history.probability_means(np.zeros(segments.n_segments))
        cx, cy = segments.centroids()
        rows.append((k, scan.stamp, cx, cy, values))
    n = sum(r[2].size for r in rows)
    table = FeatureTable(
        feature_set="paper",
        columns=detector.feature_set.columns,
        values=np.vstack([r[4] for r in rows]),
        source=np.full(n, "sim"),
        recording=np.full(n, "a"),
        scan_index=np.concatenate([np.full(r[2].size, r[0]) for r in rows]),
        segment_index=np.concatenate([np.arange(r[2].size) for r in rows]),
        stamp=np.concatenate([np.full(r[2].size, r[1]) for r in rows]),
        x=np.concatenate([r[2] for r in rows]),
        y=np.concatenate([r[3] for r in rows]),
        range=np.ones(n),
        label=np.full(n, -1, np.int8),
    )
    got = with_history_means(table, 4, HistorySettings.of(DetectConfig()))
    assert got.columns == (*table.columns, *history_columns(table.columns))
    assert got.columns[-1] == "history_" + table.columns[-1]
    assert got.values[:, len(table.columns) :] == pytest.approx(np.vstack(want))
    assert not np.allclose(got.values[:, len(table.columns) :], table.values)  # it averaged
    assert model_rows(table, 0, DetectConfig()) is table
    with pytest.raises(FeatureError, match="at least 2"):
        with_history_means(table, 1, SETTINGS)
    with pytest.raises(FeatureError, match="history_"):
        with_history_means(got, 4, SETTINGS)


def test_the_speed_is_how_fast_a_segment_moves_over_its_last_scans() -> None:
    history = LegHistory(SETTINGS, speed_scans=3)
    got = []
    stamp0 = 1.7e9  # a wall-clock stamp: the means keep every digit
    for k in range(5):
        # a leg walking at 1.5 m/s along x (0.15 m a scan at 10 Hz), a chair leg that stays put
        history.begin(stamp0 + 0.1 * k, np.array([1.0 + 0.15 * k, 3.0]), np.array([0.0, 1.0]))
        got.append(history.speeds())
        history.probability_means(np.array([0.5, 0.5]))
    assert got[0] == pytest.approx([0.0, 0.0])  # seen for the first time: no speed yet
    assert got[1][0] == pytest.approx(1.5)  # from the mean of 2 scans, over half their span
    assert got[4][0] == pytest.approx(1.5)  # the last 3 scans only
    assert np.all(np.concatenate(got)[1::2] == pytest.approx(0.0))  # the chair leg
    history.begin(stamp0 + 0.5, np.array([9.0]), np.array([9.0]))  # out of reach: new
    assert history.speeds() == pytest.approx([0.0])


def test_speed_columns_of_a_table_are_what_the_detector_computes() -> None:
    scans = simulate(make_scenario("random", 4, n_scans=6), SimConfig()).scans()
    detector = LegDetector("simulator")
    history = LegHistory(HistorySettings.of(DetectConfig()), speed_scans=4)
    rows, want = [], []
    for k, scan in enumerate(scans):
        segments = detector.segmenter.segment(scan)
        history.begin(scan.stamp, *segments.centroids())
        want.append(history.speeds())
        history.probability_means(np.zeros(segments.n_segments))
        cx, cy = segments.centroids()
        rows.append((k, scan.stamp, cx, cy))
    n = sum(r[2].size for r in rows)
    table = FeatureTable(
        feature_set="paper",
        columns=("a",),
        values=np.zeros((n, 1)),
        source=np.full(n, "sim"),
        recording=np.full(n, "a"),
        scan_index=np.concatenate([np.full(r[2].size, r[0]) for r in rows]),
        segment_index=np.concatenate([np.arange(r[2].size) for r in rows]),
        stamp=np.concatenate([np.full(r[2].size, r[1]) for r in rows]),
        x=np.concatenate([r[2] for r in rows]),
        y=np.concatenate([r[3] for r in rows]),
        range=np.ones(n),
        label=np.full(n, -1, np.int8),
    )
    got = model_rows(table, 0, DetectConfig(), history_speed=4)
    assert got.columns == ("a", SPEED_COLUMN) == model_columns(("a",), 0, 4)
    assert got.values[:, 1] == pytest.approx(np.concatenate(want))
    assert np.any(got.values[:, 1] > 0.1)  # the simulated walkers move
    both = model_rows(table, 3, DetectConfig(), history_speed=4)
    assert both.columns == ("a", "history_a", SPEED_COLUMN) == model_columns(("a",), 3, 4)
    assert both.values[:, 2] == pytest.approx(got.values[:, 1])
    with pytest.raises(FeatureError, match="at least 2"):
        with_history_speed(table, 1, SETTINGS)
    with pytest.raises(FeatureError, match=SPEED_COLUMN):
        with_history_speed(got, 4, SETTINGS)
