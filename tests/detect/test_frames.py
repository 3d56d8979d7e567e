"""Detections and tracks moved into another frame."""

from __future__ import annotations

import math

import numpy as np

from legdet.detect.frames import detections_in_frame, tracks_in_frame
from legdet.results.detections import Detections, Legs, People
from legdet.results.tracks import Tracks


def _detections() -> Detections:
    legs = Legs(np.array([1.0, 1.0]), np.array([0.1, -0.1]), np.array([0.9, 0.8]), np.array([3, 4]))
    people = People(
        np.array([1.0]), np.array([0.0]), np.array([0.85]), np.array([0]), np.array([1])
    )
    return Detections(2.5, "laser", 7, 12, legs, people)


def test_detections_move_by_the_frame_pose() -> None:
    moved = detections_in_frame(_detections(), np.array([10.0, 5.0, math.pi / 2]), "odom")
    assert moved.frame_id == "odom"
    assert (moved.stamp, moved.scan_index, moved.n_segments) == (2.5, 7, 12)
    assert np.allclose(moved.people.x, [10.0])
    assert np.allclose(moved.people.y, [6.0])
    assert np.allclose(moved.legs.x, [9.9, 10.1])
    assert np.allclose(moved.legs.y, [6.0, 6.0])
    assert moved.legs.segment.tolist() == [3, 4]
    assert moved.people.right_leg.tolist() == [1]


def test_tracks_rotate_velocity_and_covariance() -> None:
    tracks = Tracks(
        stamp=1.0,
        frame_id="laser",
        scan_index=3,
        track_id=np.array([4]),
        x=np.array([2.0]),
        y=np.array([0.0]),
        vx=np.array([1.0]),
        vy=np.array([0.0]),
        probability=np.array([0.7], np.float32),
        covariance=np.array([[[0.04, 0.0], [0.0, 0.01]]]),
        age=np.array([5]),
        misses=np.array([0]),
    )
    moved = tracks_in_frame(tracks, np.array([1.0, 0.0, math.pi / 2]), "odom")
    assert moved.frame_id == "odom"
    assert np.allclose([moved.x[0], moved.y[0]], [1.0, 2.0])
    assert np.allclose([moved.vx[0], moved.vy[0]], [0.0, 1.0])
    assert np.allclose(moved.covariance[0], [[0.01, 0.0], [0.0, 0.04]])
    assert moved.track_id.tolist() == [4]
