"""The compiled per-scan bookkeeping of the track table, rule by rule."""

from __future__ import annotations

import math
from types import ModuleType

import numpy as np

from legdet.track import kalman, state
from legdet.track.state import TrackSettings, TrackTable

SETTINGS = TrackSettings(
    acceleration_std=1.5,
    measurement_std=0.15,
    gate=9.21,
    smoothing=0.3,
    confirm_hits=3,
    confirm_window=5,
    max_misses=10,
    max_variance=1.0,
    initial_cov=kalman.initial_covariance(1, 0.15, 1.0)[0],
    is_confirmed_at_once=False,
    max_reported_misses=2,
    min_reported_probability=0.0,
    moved_m=0.5,
)


def table(n: int) -> dict[str, np.ndarray]:
    return {
        "hits": np.ones(n, np.int64),
        "age": np.ones(n, np.int64),
        "misses": np.zeros(n, np.int64),
        "probability": np.full(n, 0.5),
        "confirmed": np.zeros(n, bool),
        "cov": kalman.initial_covariance(n, 0.15, 1.0),
    }


def as_table(t: dict[str, np.ndarray], **arrays: np.ndarray) -> TrackTable:
    """The kernel's table of the arrays in ``t`` and ``arrays``; zeros for the ones not given."""
    n = t["hits"].size
    given = {**{k: v for k, v in t.items() if k != "id"}, **arrays}
    if "id" in t:
        given["track_id"] = t["id"]
    return TrackTable(
        mean=given.get("mean", np.zeros((n, 4))),
        cov=given["cov"],
        track_id=given.get("track_id", np.zeros(n, np.int64)),
        hits=given["hits"],
        age=given["age"],
        misses=given["misses"],
        probability=given["probability"],
        confirmed=given["confirmed"],
        origin=given.get("origin", np.zeros((n, 2))),
        travel=given.get("travel", np.zeros(n)),
    )


def apply(t: dict[str, np.ndarray], track_of: list[int], p: list[float]) -> np.ndarray:
    n = t["hits"].size
    return state.apply_scan(as_table(t), n, np.array(track_of, np.int64), np.array(p), SETTINGS)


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


def test_rebuild_keeps_rows_in_place_and_appends_new_tracks() -> None:
    t = table(4)  # room for one more than the 3 tracks held
    mean = np.arange(16, dtype=np.float64).reshape(4, 4)
    ids = np.array([7, 8, 9, -1])
    t["hits"][:3] = [2, 3, 4]
    initial = kalman.initial_covariance(1, 0.15, 1.0)[0]
    n = state.rebuild_in_place(
        as_table(t, mean=mean, track_id=ids), np.array([True, False, True]),
        np.array([[5.0, 6.0]]), np.array([0.8]), 10, SETTINGS._replace(initial_cov=initial),
    )  # fmt: skip
    assert n == 3
    assert ids[:n].tolist() == [7, 9, 10]
    np.testing.assert_array_equal(mean[:n], [[0, 1, 2, 3], [8, 9, 10, 11], [5.0, 6.0, 0.0, 0.0]])
    np.testing.assert_array_equal(t["cov"][2], initial)
    assert t["hits"][:n].tolist() == [2, 4, 1]
    assert (t["age"][:n].tolist(), t["misses"][:n].tolist()) == ([1, 1, 1], [0, 0, 0])
    assert t["probability"][:n].tolist() == [0.5, 0.5, 0.8]
    assert t["confirmed"][:n].tolist() == [False, False, False]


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
    reported = TrackTable(
        mean=mean, cov=cov, track_id=np.array([4, 5, 6, 7]), hits=np.ones(4, np.int64),
        age=np.array([1, 2, 3, 4], np.int64), misses=misses,
        probability=np.array([0.2, 0.9, 0.9, 1.0 + 1e-12]), confirmed=confirmed,
        origin=np.zeros((4, 2)), travel=np.zeros(4),
    )  # fmt: skip
    settings = SETTINGS._replace(max_reported_misses=2, min_reported_probability=0.0)
    out, p, out_cov, counts = state.report(reported, 4, settings, pose)
    assert counts[0].tolist() == [4, 7]  # 5 has missed 3 > 2 scans, 6 is tentative
    np.testing.assert_allclose(out[:2].T, laser[[0, 3]], atol=1e-12)
    c, s = math.cos(0.7), math.sin(0.7)
    r = np.array([[c, -s], [s, c]])
    np.testing.assert_allclose(out[2:].T, mean[[0, 3], 2:] @ r, atol=1e-12)
    np.testing.assert_allclose(out_cov, r.T @ cov[[0, 3], :2, :2] @ r, atol=1e-12)
    assert p.dtype == np.float32
    assert p.tolist() == [np.float32(0.2), 1.0]  # clipped to [0, 1]
    assert counts[1:].tolist() == [[0, 3], [0, 1]]  # age - 1, misses


def _reference_scan(
    reference: ModuleType,
    tracks: dict[str, np.ndarray],
    z: np.ndarray,
    p: np.ndarray,
    dt: float,
    next_id: int,
    initial: np.ndarray,
) -> dict[str, np.ndarray]:
    """One scan by the numpy reference filter and scipy's assignment, as the rules state it."""
    from scipy.optimize import linear_sum_assignment

    gate = 9.21
    t = {k: v.copy() for k, v in tracks.items()}
    t["mean"], t["cov"] = reference.predict(t["mean"], t["cov"], dt, 1.5)
    d2 = reference.mahalanobis_squared(t["mean"], t["cov"], z, 0.15)
    pairs: list[tuple[int, int]] = []
    if d2.size:
        rows, cols = linear_sum_assignment(np.where(d2 <= gate, d2, gate * (min(d2.shape) + 1) + 1))
        pairs = [(int(r), int(c)) for r, c in zip(rows, cols, strict=True) if d2[r, c] <= gate]
    track_of = np.array([r for r, _ in pairs], np.int64)
    det_of = np.array([c for _, c in pairs], np.int64)
    if pairs:
        m, c = reference.update(t["mean"][track_of], t["cov"][track_of], z[det_of], 0.15)
        t["mean"][track_of], t["cov"][track_of] = m, c
    keep = state.apply_scan(
        as_table(t), len(t["hits"]), track_of, p[det_of].astype(np.float64), SETTINGS
    )
    new = np.setdiff1d(np.arange(len(z)), det_of)
    out = {k: v[keep] for k, v in t.items()}
    out["mean"] = np.concatenate([out["mean"], np.column_stack([z[new], np.zeros((new.size, 2))])])
    out["cov"] = np.concatenate([out["cov"], np.repeat(initial[None], new.size, axis=0)])
    out["id"] = np.concatenate([out["id"], next_id + np.arange(new.size)])
    for name, value in (("hits", 1), ("age", 1), ("misses", 0), ("confirmed", False)):
        out[name] = np.concatenate([out[name], np.full(new.size, value, out[name].dtype)])
    out["probability"] = np.concatenate([out["probability"], p[new].astype(np.float64)])
    return out


def test_the_scan_kernel_equals_the_reference_filter_and_assignment(reference: ModuleType) -> None:
    rng = np.random.default_rng(3)
    initial = kalman.initial_covariance(1, 0.15, 1.0)[0]
    capacity = 64
    buffers = {
        "mean": np.zeros((capacity, 4)), "cov": np.zeros((capacity, 4, 4)),
        "id": np.zeros(capacity, np.int64), "hits": np.zeros(capacity, np.int64),
        "age": np.zeros(capacity, np.int64), "misses": np.zeros(capacity, np.int64),
        "probability": np.zeros(capacity), "confirmed": np.zeros(capacity, bool),
    }  # fmt: skip
    names = list(buffers)
    origin, travel = np.zeros((capacity, 2)), np.zeros(capacity)
    expected = {k: v[:0].copy() for k, v in buffers.items()}
    n, next_id, people = 0, 0, rng.uniform(-3, 3, (4, 2))
    pose = np.array([0.5, -0.2, 0.3])
    for _ in range(60):
        people += rng.normal(0, 0.05, people.shape)
        seen = people[rng.random(len(people)) < 0.8]  # some missed, and a false alarm now and then
        if rng.random() < 0.3:
            seen = np.concatenate([seen, rng.uniform(-3, 3, (1, 2))])
        p = rng.uniform(0.5, 1.0, len(seen)).astype(np.float32)
        c, s = math.cos(pose[2]), math.sin(pose[2])
        fixed = pose[:2] + seen @ np.array([[c, s], [-s, c]])
        expected = _reference_scan(reference, expected, fixed, p, 0.1, next_id, initial)
        b = as_table(buffers, origin=origin, travel=travel)
        settings = SETTINGS._replace(initial_cov=initial)
        n, n_new, shown_state, shown_p, shown_cov, counts = state.step(
            b, settings, n, next_id, seen[:, 0].copy(), seen[:, 1].copy(), p,
            np.zeros(len(seen), bool), pose, 0.1,
        )  # fmt: skip
        next_id += n_new
        assert n == len(expected["id"])
        for name in names:
            np.testing.assert_allclose(buffers[name][:n], expected[name], atol=1e-9)
        r = expected
        shown = state.report(as_table(r), len(r["id"]), SETTINGS, pose)
        np.testing.assert_array_equal(counts, shown[3])
        np.testing.assert_allclose(shown_state, shown[0], atol=1e-9)
        np.testing.assert_allclose(shown_cov, shown[2], atol=1e-9)
        np.testing.assert_array_equal(shown_p, shown[1])
    assert counts.shape[1] > 0  # some tracks were confirmed and shown
