"""The compiled per-scan bookkeeping of the track table, rule by rule."""

from __future__ import annotations

import math

import numpy as np

from legdet.track import kalman, state


def table(n: int) -> dict[str, np.ndarray]:
    return {
        "hits": np.ones(n, np.int64),
        "age": np.ones(n, np.int64),
        "misses": np.zeros(n, np.int64),
        "probability": np.full(n, 0.5),
        "confirmed": np.zeros(n, bool),
        "cov": kalman.initial_covariance(n, 0.15, 1.0),
    }


def apply(t: dict[str, np.ndarray], track_of: list[int], p: list[float]) -> np.ndarray:
    return state.apply_scan(
        t["hits"], t["age"], t["misses"], t["probability"], t["confirmed"], t["cov"],
        np.array(track_of, np.int64), np.array(p), 0.3, 3, 5, 10, 1.0,
    )  # fmt: skip


def test_hits_misses_age_and_probability() -> None:
    t = table(2)
    keep = apply(t, [1], [0.9])
    assert keep.tolist() == [True, True]
    assert t["hits"].tolist() == [1, 2]
    assert t["misses"].tolist() == [1, 0]
    assert t["age"].tolist() == [2, 2]
    np.testing.assert_allclose(t["probability"], [0.35, 0.62])  # 0.7 * 0.5 (+ 0.3 * 0.9)


def test_confirmation_in_the_window_and_hopeless_tracks() -> None:
    t = table(2)
    apply(t, [0], [1.0])
    apply(t, [0], [1.0])  # track 0: 3 hits in 3 scans -> confirmed
    assert t["confirmed"].tolist() == [True, False]
    keep = apply(t, [], [])  # track 1: 1 hit, age 4: at most 2 hits by scan 5 -> dropped
    assert keep.tolist() == [True, False]


def test_lost_and_vague_tracks_go() -> None:
    t = table(2)
    t["confirmed"][:] = True
    t["misses"][0] = 10
    t["cov"][1, 0, 0] = 1.5  # variance 1.5 m^2 > 1 m^2 (max_position_std_m 1 m)
    assert apply(t, [], []).tolist() == [False, False]


def test_rebuild_keeps_rows_and_appends_new_tracks() -> None:
    t = table(3)
    mean = np.arange(12, dtype=np.float64).reshape(3, 4)
    initial = kalman.initial_covariance(1, 0.15, 1.0)[0]
    out = state.rebuild(
        np.array([True, False, True]), np.array([[5.0, 6.0]]), np.array([0.8]),
        mean, t["cov"], np.array([7, 8, 9]), t["hits"], t["age"], t["misses"],
        t["probability"], t["confirmed"], 10, initial, False,
    )  # fmt: skip
    new_mean, new_cov, ids, hits, age, misses, probability, confirmed = out
    assert ids.tolist() == [7, 9, 10]
    np.testing.assert_array_equal(new_mean, [mean[0], mean[2], [5.0, 6.0, 0.0, 0.0]])
    np.testing.assert_array_equal(new_cov[2], initial)
    assert (hits.tolist(), age.tolist(), misses.tolist()) == ([1, 1, 1], [1, 1, 1], [0, 0, 0])
    assert probability.tolist() == [0.5, 0.5, 0.8]
    assert confirmed.tolist() == [False, False, False]


def test_report_is_the_inverse_of_to_fixed_frame() -> None:
    rng = np.random.default_rng(0)
    pose = np.array([1.0, -2.0, 0.7])
    laser = rng.normal(size=(4, 2))
    fixed = state.to_fixed_frame(laser[:, 0].copy(), laser[:, 1].copy(), pose)
    mean = np.column_stack([fixed, rng.normal(size=(4, 2))])
    cov = rng.normal(size=(4, 4, 4))
    cov = cov @ np.swapaxes(cov, 1, 2)
    confirmed = np.array([True, True, False, True])
    misses = np.array([0, 3, 0, 1], np.int64)
    ids, out, out_cov, p, counts = state.report(
        np.array([4, 5, 6, 7]), mean, cov, confirmed, np.array([1, 2, 3, 4], np.int64),
        misses, np.array([0.2, 0.9, 0.9, 1.0 + 1e-12]), 2, 0.0, pose,
    )  # fmt: skip
    assert ids.tolist() == [4, 7]  # 5 has missed 3 > 2 scans, 6 is tentative
    np.testing.assert_allclose(out[:, :2], laser[[0, 3]], atol=1e-12)
    c, s = math.cos(0.7), math.sin(0.7)
    r = np.array([[c, -s], [s, c]])
    np.testing.assert_allclose(out[:, 2:], mean[[0, 3], 2:] @ r, atol=1e-12)
    np.testing.assert_allclose(out_cov, r.T @ cov[[0, 3], :2, :2] @ r, atol=1e-12)
    assert p.dtype == np.float32
    assert p.tolist() == [np.float32(0.2), 1.0]  # clipped to [0, 1]
    assert counts.tolist() == [[0, 0], [3, 1]]  # age - 1, misses
