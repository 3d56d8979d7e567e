"""The multi-person tracker: ids kept, standing people tracked, odometry, bad input."""

from __future__ import annotations

import logging
import math

import numpy as np
import pytest
from numpy.typing import ArrayLike, NDArray
from scipy.stats import chi2

from legdet.config import TrackConfig
from legdet.errors import LegdetError
from legdet.results import Tracks
from legdet.results.detections import Detections, Legs, People
from legdet.track import Tracker
from legdet.track.tracker import gate_distance

PERIOD = 0.1


def detections(
    k: int, xy: ArrayLike, probability: float = 0.9, stamp: float | None = None
) -> Detections:
    """People at ``xy`` (laser frame) in scan ``k``, stamped ``k * PERIOD`` unless given."""
    p = np.asarray(xy, np.float64).reshape(-1, 2)
    n = p.shape[0]
    people = People(
        p[:, 0], p[:, 1], np.full(n, probability, np.float32), np.arange(n), np.full(n, -1)
    )
    return Detections(
        stamp=k * PERIOD if stamp is None else stamp,
        frame_id="laser",
        scan_index=k,
        n_segments=n,
        legs=Legs.empty(),
        people=people,
    )


def to_laser(pose: NDArray[np.float64], xy: NDArray[np.float64]) -> NDArray[np.float64]:
    """World points seen from a laser at ``pose``: R(-yaw) (p - t)."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    d = xy - pose[:2]
    return np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]])


def test_a_person_standing_still_for_100_scans_keeps_one_id() -> None:
    rng = np.random.default_rng(0)
    tracker = Tracker()
    ids: set[int] = set()
    last: Tracks | None = None
    for k in range(100):
        last = tracker.update(detections(k, np.array([2.0, 0.5]) + rng.normal(0.0, 0.03, 2)))
        ids.update(last.track_id.tolist())
    assert ids == {0}
    assert last is not None
    assert last.n == 1
    assert math.hypot(last.x[0] - 2.0, last.y[0] - 0.5) < 0.05
    assert math.hypot(last.vx[0], last.vy[0]) < 0.15
    assert last.age[0] == 99
    assert last.misses[0] == 0


def test_confirmation_needs_three_hits_in_five_scans() -> None:
    tracker = Tracker()
    assert tracker.update(detections(0, [1.0, 0.0])).n == 0
    assert tracker.update(detections(1, [1.0, 0.0])).n == 0
    assert tracker.update(detections(2, np.zeros((0, 2)))).n == 0
    confirmed = tracker.update(detections(3, [1.0, 0.0]))  # third hit in the fourth scan
    assert confirmed.track_id.tolist() == [0]


def test_a_flicker_is_never_confirmed_and_is_dropped() -> None:
    tracker = Tracker()
    tracker.update(detections(0, [1.0, 0.0]))
    tracker.update(detections(1, np.zeros((0, 2))))
    tracker.update(detections(2, np.zeros((0, 2))))
    tracker.update(detections(3, np.zeros((0, 2))))
    # 1 hit + at most 1 more scan in the window of 5 < 3 hits: dropped after the fourth scan
    assert tracker.n_tracks == 0


def test_single_hit_confirmation_reports_at_once() -> None:
    tracker = Tracker(TrackConfig(confirm_hits=1, confirm_window=1))
    assert tracker.update(detections(0, [[1.0, 0.0], [3.0, 1.0]])).track_id.tolist() == [0, 1]


def test_a_lost_track_coasts_then_is_deleted() -> None:
    tracker = Tracker(TrackConfig(max_misses=3, max_reported_misses=3))
    for k in range(5):
        tracker.update(detections(k, [1.0, 0.0], probability=1.0))
    coasting = [tracker.update(detections(k, np.zeros((0, 2)))) for k in range(5, 9)]
    assert [t.n for t in coasting] == [1, 1, 1, 0]  # misses 1, 2, 3 kept; 4 > 3 deleted
    assert [int(t.misses[0]) for t in coasting[:3]] == [1, 2, 3]
    p = [float(t.probability[0]) for t in coasting[:3]]
    assert p[0] > p[1] > p[2] > 0.0


def test_a_hidden_track_is_silent_after_two_misses_and_keeps_its_id() -> None:
    tracker = Tracker()  # max_reported_misses 2, max_misses 10
    for k in range(5):
        tracker.update(detections(k, [1.0, 0.0]))
    hidden = [tracker.update(detections(k, np.zeros((0, 2)))).n for k in range(5, 10)]
    assert hidden == [1, 1, 0, 0, 0]
    assert tracker.n_tracks == 1
    assert tracker.update(detections(10, [1.0, 0.05])).track_id.tolist() == [0]


def test_probability_is_the_moving_average_of_detection_probabilities() -> None:
    # a = 0.3; scan 0 starts the track at 0.5; then evidence 1: p = 0.7 * 0.5 + 0.3 = 0.65,
    # then 0.7 * 0.65 + 0.3 = 0.755 (confirmed: 3 hits); a miss: p = 0.7 * 0.755 = 0.5285.
    tracker = Tracker()
    tracker.update(detections(0, [1.0, 0.0], probability=0.5))
    tracker.update(detections(1, [1.0, 0.0], probability=1.0))
    confirmed = tracker.update(detections(2, [1.0, 0.0], probability=1.0))
    assert confirmed.probability[0] == pytest.approx(0.755, rel=1e-6)
    missed = tracker.update(detections(3, np.zeros((0, 2))))
    assert missed.probability[0] == pytest.approx(0.5285, rel=1e-6)


def test_tracks_below_the_reporting_probability_are_silent() -> None:
    tracker = Tracker(TrackConfig(min_reported_probability=0.6))
    for k in range(4):
        low = tracker.update(detections(k, [1.0, 0.0], probability=0.55))
    assert low.n == 0
    assert tracker.n_tracks == 1
    for k in range(4, 10):
        high = tracker.update(detections(k, [1.0, 0.0], probability=0.9))
    assert high.track_id.tolist() == [0]


def test_two_walkers_keep_their_ids_and_velocities() -> None:
    rng = np.random.default_rng(1)
    tracker = Tracker()
    tracks = None
    for k in range(60):
        t = k * PERIOD
        a = [-2.0 + 1.0 * t, 1.0]  # walks along +x at 1 m/s
        b = [3.0, 2.0 - 0.5 * t]  # walks along -y at 0.5 m/s
        tracks = tracker.update(detections(k, np.array([a, b]) + rng.normal(0, 0.03, (2, 2))))
        if k >= 2:
            assert tracks.track_id.tolist() == [0, 1]
    assert tracks is not None
    np.testing.assert_allclose(tracks.vx, [1.0, 0.0], atol=0.2)
    np.testing.assert_allclose(tracks.vy, [0.0, -0.5], atol=0.2)


def test_a_far_detection_starts_a_new_track() -> None:
    tracker = Tracker()
    for k in range(3):
        tracker.update(detections(k, [1.0, 0.0]))
    tracks = tracker.update(detections(3, [[1.0, 0.0], [4.0, 0.0]]))
    assert tracks.track_id.tolist() == [0]
    assert tracker.n_tracks == 2  # the far one is tentative, id 1


def test_a_static_person_seen_from_a_moving_robot_keeps_one_id_and_stands_still() -> None:
    rng = np.random.default_rng(2)
    person = np.array([[4.0, 1.0]])
    tracker = Tracker()
    ids: set[int] = set()
    tracks = None
    for k in range(80):
        t = k * PERIOD
        pose = np.array([0.6 * t, 0.2 * t, 0.4 * t])  # drives and turns at 0.4 rad/s
        seen = to_laser(pose, person) + rng.normal(0.0, 0.03, 2)
        tracks = tracker.update(detections(k, seen), odometry=pose)
        ids.update(tracks.track_id.tolist())
        if tracks.n:
            np.testing.assert_allclose(
                [tracks.x[0], tracks.y[0]], to_laser(pose, person)[0], atol=0.1
            )
    assert ids == {0}
    assert tracks is not None
    assert math.hypot(tracks.vx[0], tracks.vy[0]) < 0.15


def test_without_odometry_a_moving_robot_makes_the_person_move() -> None:
    # the same scene with odometry left out: the person seems to move (the velocity is not ~0)
    person = np.array([[4.0, 1.0]])
    tracker = Tracker()
    tracks = None
    for k in range(40):
        pose = np.array([0.6 * k * PERIOD, 0.0, 0.0])
        tracks = tracker.update(detections(k, to_laser(pose, person)))
    assert tracks is not None
    assert tracks.vx[0] == pytest.approx(-0.6, abs=0.05)


def test_nan_odometry_keeps_the_last_pose_and_warns(caplog: pytest.LogCaptureFixture) -> None:
    person = np.array([[3.0, 0.0]])
    tracker = Tracker()
    with caplog.at_level(logging.WARNING, logger="legdet.track.tracker"):
        for k in range(30):
            pose = np.array([0.05 * k, 0.0, 0.0])
            odometry = pose if not 10 <= k < 20 else np.array([math.nan, 0.0, math.inf])
            # during the bad stretch the robot really stands still, as the tracker assumes
            seen_from = pose if not 10 <= k < 20 else np.array([0.45, 0.0, 0.0])
            tracks = tracker.update(detections(k, to_laser(seen_from, person)), odometry)
            assert np.isfinite(tracks.x).all()
            assert np.isfinite(tracks.vx).all()
            assert tracks.track_id.tolist() == ([0] if k >= 2 else [])
    warnings = [r for r in caplog.records if "not finite" in r.getMessage()]
    assert len(warnings) == 1  # once per run of bad poses


def test_nan_odometry_before_any_pose_is_the_laser_frame() -> None:
    tracker = Tracker()
    for k in range(4):
        tracks = tracker.update(detections(k, [2.0, 0.0]), np.array([math.nan] * 3))
    np.testing.assert_allclose([tracks.x[0], tracks.y[0]], [2.0, 0.0], atol=1e-9)


def test_the_first_pose_carries_existing_tracks_into_the_fixed_frame() -> None:
    person = np.array([[3.0, 1.0]])
    tracker = Tracker()
    first_pose = np.array([1.0, -2.0, 0.5])
    for k in range(5):  # no odometry yet, the robot stands at first_pose
        tracker.update(detections(k, to_laser(first_pose, person)))
    for k in range(5, 30):
        pose = first_pose + np.array([0.05 * (k - 5), 0.0, 0.02 * (k - 5)])
        tracks = tracker.update(detections(k, to_laser(pose, person)), pose)
        assert tracks.track_id.tolist() == [0]
    assert math.hypot(tracks.vx[0], tracks.vy[0]) < 0.1


def test_odometry_of_the_wrong_shape_is_an_error() -> None:
    with pytest.raises(LegdetError, match=r"odometry of scan 0 has shape \(2,\)"):
        Tracker().update(detections(0, [1.0, 0.0]), np.zeros(2))


def test_stamps_that_do_not_advance_use_the_fallback_period(
    caplog: pytest.LogCaptureFixture,
) -> None:
    tracker = Tracker()
    with caplog.at_level(logging.WARNING, logger="legdet.track.tracker"):
        for k in range(6):
            tracks = tracker.update(detections(k, [1.0 + 0.1 * k, 0.0], stamp=5.0))
    assert tracks.track_id.tolist() == [0]
    # one fallback period (0.1 s) per scan: 0.1 m per scan is 1 m/s
    assert tracks.vx[0] == pytest.approx(1.0, abs=0.3)
    assert sum("not later than" in r.getMessage() for r in caplog.records) == 5


def test_a_stamp_going_back_resets_the_time_base() -> None:
    tracker = Tracker()
    for k in range(5):
        tracker.update(detections(k, [1.0, 0.0]))
    tracker.update(detections(5, [1.0, 0.0], stamp=-100.0))  # back in time: one fallback step
    tracks = tracker.update(detections(6, [1.0, 0.0], stamp=-99.9))
    assert tracks.track_id.tolist() == [0]


def test_a_long_gap_deletes_tracks_by_their_uncertainty() -> None:
    tracker = Tracker()
    for k in range(5):
        tracker.update(detections(k, [1.0, 0.0]))
    tracks = tracker.update(detections(5, np.zeros((0, 2)), stamp=60.0))
    assert tracks.n == 0
    assert tracker.n_tracks == 0


def test_ids_are_never_reused_and_reset_starts_again() -> None:
    tracker = Tracker(TrackConfig(confirm_hits=1, confirm_window=1, max_misses=0))
    assert tracker.update(detections(0, [1.0, 0.0])).track_id.tolist() == [0]
    assert tracker.update(detections(1, np.zeros((0, 2)))).n == 0  # deleted
    assert tracker.update(detections(2, [1.0, 0.0])).track_id.tolist() == [1]
    tracker.reset()
    assert tracker.update(detections(0, [1.0, 0.0])).track_id.tolist() == [0]


def test_probabilities_stay_in_the_unit_interval() -> None:
    rng = np.random.default_rng(3)
    tracker = Tracker()
    for k in range(50):
        n = int(rng.integers(0, 5))
        d = detections(k, rng.uniform(-5, 5, (n, 2)), probability=float(rng.uniform()))
        tracks = tracker.update(d)
        assert ((tracks.probability >= 0.0) & (tracks.probability <= 1.0)).all()


def test_confirm_window_shorter_than_hits_is_rejected() -> None:
    with pytest.raises(ValueError, match=r"confirm_window 2 is shorter than track\.confirm_hits 3"):
        TrackConfig(confirm_hits=3, confirm_window=2)


def test_the_gate_is_the_chi_square_quantile() -> None:
    assert gate_distance(0.99) == chi2.ppf(0.99, df=2)
    for p in np.linspace(0.01, 0.9999, 500):
        assert math.isclose(gate_distance(float(p)), chi2.ppf(p, df=2), rel_tol=1e-14)


def test_the_track_table_grows_and_keeps_its_tracks() -> None:
    # 20 people: more rows than the table starts with, and growing again while it holds them
    crowd = np.column_stack([np.arange(20) * 0.8 - 8.0, np.full(20, 3.0)])
    tracker = Tracker()
    for k in range(5):
        tracks = tracker.update(detections(k, crowd))
    assert tracker.n_tracks == 20
    assert sorted(tracks.track_id.tolist()) == list(range(20))
    order = np.argsort(tracks.track_id)
    np.testing.assert_allclose(np.column_stack([tracks.x, tracks.y])[order], crowd, atol=1e-9)
