"""The static map: leg-like clutter learned while the robot moves, people kept."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from legdet.config import TrackConfig
from legdet.results.detections import Detections, Legs, People
from legdet.sensors.laser import Scan
from legdet.track import Tracker
from legdet.track.static_map import StaticMap, shift_grid

PERIOD = 0.1
N_BEAMS = 1440
POLE = np.array([3.05, 1.05])  # fixed frame
PERSON = np.array([3.05, -0.95])  # fixed frame, standing still


def laser(p: NDArray[np.float64], pose: NDArray[np.float64]) -> NDArray[np.float64]:
    c, s = math.cos(pose[2]), math.sin(pose[2])
    d = p - pose[:2]
    return np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])


def scene(k: int, pose: NDArray[np.float64], objects: list[NDArray[np.float64]]) -> Scan:
    """A 360-degree scan whose only returns are 5 beams at each object (laser frame)."""
    ranges = np.full(N_BEAMS, np.inf, np.float32)
    step = 2 * math.pi / N_BEAMS
    for p in objects:
        q = laser(p, pose)
        beam = round((math.atan2(q[1], q[0]) + math.pi) / step) % N_BEAMS
        for b in range(beam - 2, beam + 3):
            ranges[b % N_BEAMS] = np.hypot(*q)
    return Scan(ranges, -math.pi, step, 0.05, 30.0, stamp=k * PERIOD)


def detections(k: int, legs_xy: list[NDArray[np.float64]]) -> Detections:
    """Each leg (laser frame) a person seen on one leg, probability 0.8."""
    xy = np.array(legs_xy, np.float64).reshape(-1, 2)
    n = xy.shape[0]
    p = np.full(n, 0.8, np.float32)
    legs = Legs(xy[:, 0], xy[:, 1], p, np.arange(n))
    people = People(xy[:, 0], xy[:, 1], p, np.arange(n), np.full(n, -1))
    return Detections(k * PERIOD, "laser", k, n, legs, people)


def drive(
    tracker: Tracker, n: int, speed: float, person: list[NDArray[np.float64]] | None = None
) -> list[tuple[set[int], set[int]]]:
    """Drive past a pole (a leg in 2 scans of 4) and a person (a leg in every scan).

    Returns the ids reported near the pole and near the person, per scan.
    """
    out = []
    for k in range(n):
        pose = np.array([speed * PERIOD * k, 0.0, 0.0])
        where = PERSON if person is None else person[k]
        seen = [laser(where, pose)] + ([laser(POLE, pose)] if k % 4 < 2 else [])
        tracks = tracker.update(detections(k, seen), pose, scene(k, pose, [POLE, where]))
        fixed = np.column_stack([tracks.x, tracks.y]) + pose[:2]
        near_pole = {
            int(t)
            for t, f in zip(tracks.track_id, fixed, strict=True)
            if np.hypot(*(f - POLE)) < 0.3
        }
        near_person = {
            int(t)
            for t, f in zip(tracks.track_id, fixed, strict=True)
            if np.hypot(*(f - where)) < 0.3
        }
        out.append((near_pole, near_person))
    return out


def on() -> TrackConfig:
    return TrackConfig(static_map=True, static_threshold=3.0, static_leg_weight=0.25)


def test_a_pole_is_suppressed_and_a_standing_person_kept_while_the_robot_drives() -> None:
    seen = drive(Tracker(on()), 100, 0.5)
    assert all(not pole for pole, _ in seen[40:])  # learned as clutter: no track reported
    person_ids = {i for _, person in seen[5:] for i in person}
    assert len(person_ids) == 1
    assert all(person for _, person in seen[5:])
    without = drive(Tracker(TrackConfig()), 100, 0.5)
    assert any(pole for pole, _ in without[40:])  # the map is what removes it


def test_a_standing_robot_learns_nothing() -> None:
    tracker = Tracker(on())
    seen = drive(tracker, 100, 0.0)
    assert tracker.static_map is not None
    assert tracker.static_map.n_updates == 0
    assert not tracker.static_map.grid.any()
    assert all(person for _, person in seen[5:])


def test_a_person_who_walked_then_stands_keeps_the_id() -> None:
    walk = [
        PERSON + np.array([0.1 * min(k, 20), 0.0]) for k in range(150)
    ]  # 1 m/s for 2 s, then stands
    tracker = Tracker(on())
    seen = drive(tracker, 150, 0.5, walk)
    ids = {i for _, person in seen[5:] for i in person}
    assert len(ids) == 1
    assert all(person for _, person in seen[5:])


def test_evidence_is_bounded_and_legs_take_it_away() -> None:
    config = TrackConfig(static_map=True, static_max_evidence=4.0, static_leg_weight=2.0)
    m = StaticMap(config)
    assert not m.is_new_viewpoint(np.zeros(3))
    x, y = np.array([1.05, 2.05]), np.array([0.05, 0.05])
    for k in range(1, 10):
        pose = np.array([0.2 * k, 0.0, 0.0])
        assert m.is_new_viewpoint(pose)
        m.update(pose, x, y, np.array([False, k > 6]))
    legs = m.is_static(x, y, np.array([0, 1]), np.array([-1, -1]))
    assert m.grid.max() == 4.0
    assert legs.tolist() == [False, False]  # threshold 5 > bound 4: nothing is static
    assert sorted(np.unique(m.grid).tolist()) == [-2.0, 0.0, 4.0]  # 6 up, then 3 x -2


def test_shift_moves_cells_and_forgets_what_falls_off() -> None:
    grid = np.arange(16, dtype=np.float64).reshape(4, 4)
    moved = shift_grid(grid, 1, -1)
    assert moved[0, 1] == grid[1, 0]
    assert moved[2, 3] == grid[3, 2]
    assert moved[3].tolist() == [0.0] * 4
    assert moved[:, 0].tolist() == [0.0] * 4
