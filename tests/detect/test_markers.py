"""Poses and markers of legs, people and tracks: one look for the bags and the ROS node."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from legdet.detect.markers import (
    CYLINDER,
    DELETEALL,
    STILL_SPEED_M_S,
    TEXT_VIEW_FACING,
    leg_poses,
    markers,
    people_poses,
    track_poses,
    yaw_quaternion,
)
from legdet.results.detections import Detections, Legs, People
from legdet.results.tracks import Tracks


def _detections() -> Detections:
    legs = Legs(
        x=np.array([1.0, 1.2, 3.0]),
        y=np.array([0.0, 0.1, -1.0]),
        probability=np.array([0.9, 0.8, 0.95], np.float32),
        segment=np.array([2, 3, 7]),
    )
    people = People(
        x=np.array([1.1, 3.0]),
        y=np.array([0.05, -1.0]),
        probability=np.array([0.85, 0.6], np.float32),
        left_leg=np.array([0, 2]),
        right_leg=np.array([1, -1]),
    )
    return Detections(
        stamp=12.5, frame_id="l", scan_index=4, n_segments=9, legs=legs, people=people
    )


def _tracks(vx: list[float], vy: list[float]) -> Tracks:
    n = len(vx)
    return Tracks(
        stamp=12.5,
        frame_id="l",
        scan_index=4,
        track_id=np.arange(7, 7 + n),
        x=np.linspace(1.0, 2.0, n),
        y=np.zeros(n),
        vx=np.array(vx),
        vy=np.array(vy),
        probability=np.full(n, 0.5, np.float32),
        covariance=np.tile(np.eye(2) * 0.01, (n, 1, 1)),
        age=np.full(n, 5),
        misses=np.zeros(n, np.int64),
    )


def test_poses_of_legs_people_and_tracks() -> None:
    detections = _detections()
    legs = leg_poses(detections)
    people = people_poses(detections)
    assert legs.shape == (3, 3)
    np.testing.assert_allclose(legs[:, :2], [[1.0, 0.0], [1.2, 0.1], [3.0, -1.0]])
    np.testing.assert_allclose(people, [[1.1, 0.05, 0.0], [3.0, -1.0, 0.0]])
    tracks = track_poses(_tracks([0.0, 1.0, 0.5 * STILL_SPEED_M_S], [1.0, -1.0, 0.0]))
    np.testing.assert_allclose(tracks[:, 2], [math.pi / 2, -math.pi / 4, 0.0])


def test_empty_detections_give_empty_poses() -> None:
    empty = Detections(0.0, "l", 0, 0, Legs.empty(), People.empty())
    assert leg_poses(empty).shape == (0, 3)
    assert people_poses(empty).shape == (0, 3)
    assert track_poses(_tracks([], [])).shape == (0, 3)
    assert [m.action for m in markers(empty)] == [DELETEALL]


def test_yaw_quaternion() -> None:
    q = yaw_quaternion(np.array([0.0, math.pi]))
    np.testing.assert_allclose(q, [[0, 0, 0, 1], [0, 0, 1, 0]], atol=1e-12)


def test_markers_clear_then_draw_legs_people_and_track_ids() -> None:
    found = markers(_detections(), _tracks([0.0, 0.0], [0.0, 0.0]))
    assert found[0].action == DELETEALL
    by_ns: dict[str, list[Any]] = {}
    for m in found[1:]:
        by_ns.setdefault(m.ns, []).append(m)
    legs, people, ids = by_ns["legdet/legs"], by_ns["legdet/people"], by_ns["legdet/track_ids"]
    assert [m.marker_id for m in legs] == [0, 1, 2]
    assert [(m.x, m.y) for m in legs] == [(1.0, 0.0), (1.2, 0.1), (3.0, -1.0)]
    assert [m.marker_id for m in people] == [0, 1]
    assert {m.type for m in legs + people} == {CYLINDER}
    assert people[0].scale[0] > legs[0].scale[0]
    assert legs[2].rgba[0] > legs[1].rgba[0]  # redder = more probable
    assert people[0].rgba[3] > people[1].rgba[3]  # more opaque = more probable
    assert [(m.marker_id, m.text) for m in ids] == [(7, "7"), (8, "8")]
    assert {m.type for m in ids} == {TEXT_VIEW_FACING}
    assert all(0.0 <= c <= 1.0 for m in found[1:] for c in m.rgba)
