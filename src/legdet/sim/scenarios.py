"""The paper's three CoppeliaSim scenarios, and a randomized one, as functions of a seed and a size.

1. ``single``: the robot stands still while one person walks consecutive S shapes, first across the
   laser's view (perpendicular to it), then along it (parallel), and back (paper, section 5.1).
2. ``group``: 25 people, 13 standing and 12 sitting on chairs, each randomly rotated; the robot
   drives a loop through them while they stand still.
3. ``objects``: walls, rectangles and cylinders of 1-50 cm radius (leg-like ones among them); the
   robot drives a loop.
4. ``random``: a room of random size with furniture (tables, chairs, desks, bins, poles), standing
   and walking people, and a robot that stands or drives: more varied training data.

Object ids: walls and furniture count from 1; legs use :data:`legdet.sim.simulate.LEG_ID_BASE`.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from legdet.scan import sensor
from legdet.sim.people import Crowd, concat, sample_sitting, sample_standing, sample_walking
from legdet.sim.simulate import RobotPath, Scenario
from legdet.sim.world import ObjectClass, World

__all__ = ["DEFAULT_SCANS", "SCENARIOS", "make_scenario"]

DEFAULT_SCANS = {"single": 4900, "group": 1200, "objects": 600, "random": 2000}
"""Scans per scenario by default; together they give about the paper's simulated data set."""


class _Ids:
    """Hands out object ids."""

    def __init__(self) -> None:
        self.next = 1

    def take(self) -> int:
        self.next += 1
        return self.next - 1


def _room(half_x: float, half_y: float, ids: _Ids, cx: float = 0.0, cy: float = 0.0) -> World:
    corners = [
        [cx - half_x, cy - half_y],
        [cx + half_x, cy - half_y],
        [cx + half_x, cy + half_y],
        [cx - half_x, cy + half_y],
    ]
    return World.polygon(corners, ids.take(), ObjectClass.WALL)


def _leg_ring(
    x: float, y: float, yaw: float, length: float, width: float, radius: float, object_id: int
) -> World:
    """Four legs at the corners of a rectangle: a table, chair or desk at laser height."""
    c, s = math.cos(yaw), math.sin(yaw)
    parts = []
    for sx, sy in ((0.5, 0.5), (-0.5, 0.5), (-0.5, -0.5), (0.5, -0.5)):
        dx, dy = sx * length, sy * width
        parts.append(
            World.circle(
                x + dx * c - dy * s,
                y + dx * s + dy * c,
                radius,
                object_id,
                ObjectClass.FURNITURE_LEG,
            )
        )
    return World.merge(parts)


def _distance_to_path(xy: NDArray[np.float64], path: NDArray[np.float64]) -> NDArray[np.float64]:
    """Distance of points (n, 2) to a closed polyline (k, 2)."""
    a = path
    b = np.roll(path, -1, axis=0)
    ab = b - a
    ap = xy[:, None, :] - a[None, :, :]
    u = np.clip((ap * ab).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-12), 0.0, 1.0)
    nearest = a[None] + u[..., None] * ab[None]
    return np.asarray(np.hypot(*(xy[:, None, :] - nearest).transpose(2, 0, 1)).min(axis=1))


def _place(
    rng: np.random.Generator,
    n: int,
    box: tuple[float, float, float, float],
    spacing: float,
    avoid: Callable[[NDArray[np.float64]], NDArray[np.bool_]],
    taken: list[NDArray[np.float64]],
) -> NDArray[np.float64]:
    """Draw up to ``n`` positions in ``box`` (x0, x1, y0, y1) by rejection sampling.

    Positions are ``spacing`` apart from each other and from ``taken`` and lie where ``avoid`` is
    False; fewer come back when the box is full.
    """
    out: list[NDArray[np.float64]] = []
    for _ in range(200 * max(n, 1)):
        if len(out) == n:
            break
        p = np.array([rng.uniform(box[0], box[1]), rng.uniform(box[2], box[3])])
        if avoid(p[None])[0]:
            continue
        others = taken + out
        if others and np.min(np.hypot(*(np.array(others) - p).T)) < spacing:
            continue
        out.append(p)
    taken.extend(out)
    return np.array(out, np.float64).reshape(-1, 2)


def _s_path(
    origin: NDArray[np.float64],
    direction: float,
    length: float,
    amplitude: float,
    wavelength: float,
) -> NDArray[np.float64]:
    """A polyline of consecutive S shapes along ``direction`` from ``origin``."""
    s = np.linspace(0.0, length, max(int(length / 0.05), 2))
    lateral = amplitude * np.sin(2.0 * math.pi * s / wavelength)
    c, d = math.cos(direction), math.sin(direction)
    return np.column_stack([origin[0] + s * c - lateral * d, origin[1] + s * d + lateral * c])


def single(seed: int, n_scans: int, sensor_name: str = "sick_lms200") -> Scenario:
    """One person walking S shapes across, then along the view of a robot that stands still."""
    rng = np.random.default_rng([seed, 11])
    across = _s_path(np.array([3.5, -3.0]), math.pi / 2.0, 6.0, 0.6, 3.0)
    along = _s_path(np.array([1.2, 0.0]), 0.0, 5.5, 0.6, 2.75)
    link = np.array([[3.5, 3.0], [2.2, 2.0], [1.2, 0.0]])
    back = np.array([[6.7, 0.0], [6.0, -2.0], [3.5, -3.0]])
    path = np.vstack([across, link[1:], along[1:], back[1:]])
    crowd = sample_walking(rng, [path], np.array([rng.uniform(0.8, 1.5)]), first_id=0)
    return Scenario(
        name="single",
        seed=seed,
        world=World.empty(),
        crowd=crowd,
        robot=RobotPath(np.zeros((1, 2))),
        sensor_name=sensor_name,
        n_scans=n_scans,
        scan_period=sensor(sensor_name).scan_time,
    )


def _loop(half_x: float, half_y: float, margin: float) -> NDArray[np.float64]:
    hx, hy = half_x - margin, half_y - margin
    return np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])


def group(seed: int, n_scans: int, sensor_name: str = "sick_lms200") -> Scenario:
    """25 people (13 standing, 12 sitting), randomly rotated; the robot drives a loop among them."""
    rng = np.random.default_rng([seed, 12])
    ids = _Ids()
    half_x, half_y = 7.0, 6.0
    path = _loop(half_x, half_y, 2.2)
    near_path = lambda p: _distance_to_path(p, path) < 0.9  # noqa: E731
    taken: list[NDArray[np.float64]] = []
    box = (-half_x + 0.6, half_x - 0.6, -half_y + 0.6, half_y - 0.6)
    standing_xy = _place(rng, 13, box, 0.9, near_path, taken)
    chairs_xy = _place(rng, 12, box, 1.1, near_path, taken)
    chair_yaw = rng.uniform(-math.pi, math.pi, len(chairs_xy))
    parts = [_room(half_x, half_y, ids)]
    for (x, y), yaw in zip(chairs_xy, chair_yaw, strict=True):
        parts.append(
            _leg_ring(
                x,
                y,
                yaw,
                rng.uniform(0.38, 0.46),
                rng.uniform(0.38, 0.46),
                rng.uniform(0.011, 0.02),
                ids.take(),
            )
        )
    standing = _moved(sample_standing(rng, len(standing_xy), _region(box), 0), standing_xy)
    sitting = sample_sitting(
        rng, len(chairs_xy), np.column_stack([chairs_xy, chair_yaw]), first_id=len(standing_xy)
    )
    return Scenario(
        name="group",
        seed=seed,
        world=World.merge(parts),
        crowd=concat([standing, sitting]),
        robot=RobotPath(path, speed=0.5),
        sensor_name=sensor_name,
        n_scans=n_scans,
        scan_period=sensor(sensor_name).scan_time,
    )


def _region(box: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
    """(x0, x1, y0, y1) as the (x_min, y_min, x_max, y_max) of the people samplers."""
    return box[0], box[2], box[1], box[3]


def _moved(crowd: Crowd, xy: NDArray[np.float64]) -> Crowd:
    """Put standing people at the given positions."""
    from dataclasses import replace  # noqa: PLC0415

    return replace(crowd, position=xy, path=np.repeat(xy[:, None, :], crowd.path.shape[1], axis=1))


def _clutter(
    rng: np.random.Generator,
    n: int,
    box: tuple[float, float, float, float],
    avoid: Callable[[NDArray[np.float64]], NDArray[np.bool_]],
    taken: list[NDArray[np.float64]],
    ids: _Ids,
) -> list[World]:
    """Rectangles, cylinders of 1-50 cm radius (leg-like ones included) and short walls."""
    parts = []
    for x, y in _place(rng, n, box, 0.8, avoid, taken):
        kind = rng.choice(5, p=[0.3, 0.25, 0.2, 0.15, 0.1])
        yaw = rng.uniform(-math.pi, math.pi)
        if kind == 0:
            parts.append(
                World.box(x, y, rng.uniform(0.1, 1.5), rng.uniform(0.05, 0.8), yaw, ids.take())
            )
        elif kind == 1:  # leg-like cylinders: the hard negatives
            parts.append(World.circle(x, y, rng.uniform(0.03, 0.09), ids.take(), ObjectClass.POLE))
        elif kind == 2:
            parts.append(World.circle(x, y, rng.uniform(0.01, 0.03), ids.take(), ObjectClass.POLE))
        elif kind == 3:
            parts.append(World.circle(x, y, rng.uniform(0.1, 0.5), ids.take(), ObjectClass.BIN))
        else:
            half = rng.uniform(0.3, 1.5)
            c, s = math.cos(yaw), math.sin(yaw)
            parts.append(
                World.polyline(
                    [[x - half * c, y - half * s], [x + half * c, y + half * s]],
                    ids.take(),
                    ObjectClass.WALL,
                )
            )
    return parts


def objects(seed: int, n_scans: int, sensor_name: str = "sick_lms200") -> Scenario:
    """Walls, rectangles and cylinders of many sizes, no people; the robot drives a loop."""
    rng = np.random.default_rng([seed, 13])
    ids = _Ids()
    half_x, half_y = 8.0, 6.0
    path = _loop(half_x, half_y, 2.5)
    near_path = lambda p: _distance_to_path(p, path) < 0.8  # noqa: E731
    box = (-half_x + 0.4, half_x - 0.4, -half_y + 0.4, half_y - 0.4)
    parts = [_room(half_x, half_y, ids), *_clutter(rng, 40, box, near_path, [], ids)]
    return Scenario(
        name="objects",
        seed=seed,
        world=World.merge(parts),
        crowd=concat([]),
        robot=RobotPath(path, speed=0.5),
        sensor_name=sensor_name,
        n_scans=n_scans,
        scan_period=sensor(sensor_name).scan_time,
    )


def _furniture(
    rng: np.random.Generator,
    n: int,
    box: tuple[float, float, float, float],
    avoid: Callable[[NDArray[np.float64]], NDArray[np.bool_]],
    taken: list[NDArray[np.float64]],
    ids: _Ids,
) -> list[World]:
    """Tables, chairs, desks, bins and poles."""
    parts = []
    for x, y in _place(rng, n, box, 1.0, avoid, taken):
        kind = rng.choice(5, p=[0.25, 0.3, 0.15, 0.15, 0.15])
        yaw = rng.uniform(-math.pi, math.pi)
        if kind == 0:  # table
            parts.append(
                _leg_ring(
                    x,
                    y,
                    yaw,
                    rng.uniform(0.7, 1.8),
                    rng.uniform(0.6, 0.9),
                    rng.uniform(0.015, 0.04),
                    ids.take(),
                )
            )
        elif kind == 1:  # chair
            parts.append(
                _leg_ring(
                    x,
                    y,
                    yaw,
                    rng.uniform(0.38, 0.46),
                    rng.uniform(0.38, 0.46),
                    rng.uniform(0.01, 0.02),
                    ids.take(),
                )
            )
        elif kind == 2:  # desk: a side panel and two legs
            length = rng.uniform(1.0, 1.8)
            c, s = math.cos(yaw), math.sin(yaw)
            oid = ids.take()
            parts.append(
                World.box(
                    x - 0.5 * length * c, y - 0.5 * length * s, 0.03, 0.6, yaw, oid, ObjectClass.BOX
                )
            )
            parts.append(
                World.circle(
                    x + 0.5 * length * c,
                    y + 0.5 * length * s,
                    0.025,
                    oid,
                    ObjectClass.FURNITURE_LEG,
                )
            )
        elif kind == 3:
            parts.append(World.circle(x, y, rng.uniform(0.12, 0.25), ids.take(), ObjectClass.BIN))
        else:
            parts.append(World.circle(x, y, rng.uniform(0.015, 0.06), ids.take(), ObjectClass.POLE))
    return parts


def random_scene(seed: int, n_scans: int, sensor_name: str = "sick_lms200") -> Scenario:
    """A random room with furniture, clutter, standing and walking people; the robot may drive."""
    rng = np.random.default_rng([seed, 14])
    ids = _Ids()
    half_x, half_y = rng.uniform(4.0, 9.0), rng.uniform(3.0, 7.0)
    is_driving = rng.random() < 0.5
    path = _loop(half_x, half_y, min(half_x, half_y) * 0.5)
    near = (
        (lambda p: _distance_to_path(p, path) < 0.8)
        if is_driving
        else (lambda p: np.hypot(p[:, 0] + half_x - 0.5, p[:, 1]) < 0.8)
    )
    box = (-half_x + 0.5, half_x - 0.5, -half_y + 0.5, half_y - 0.5)
    taken: list[NDArray[np.float64]] = []
    parts = [_room(half_x, half_y, ids)]
    parts += _furniture(rng, int(rng.integers(6, 16)), box, near, taken, ids)
    parts += _clutter(rng, int(rng.integers(4, 14)), box, near, taken, ids)
    standing_xy = _place(rng, int(rng.integers(0, 6)), box, 0.9, near, taken)
    standing = _moved(sample_standing(rng, len(standing_xy), _region(box), 0), standing_xy)
    walkers = []
    for _ in range(int(rng.integers(1, 5))):
        pts = np.column_stack([rng.uniform(box[0], box[1], 4), rng.uniform(box[2], box[3], 4)])
        walkers.append(pts)
    walking = sample_walking(
        rng, walkers, rng.uniform(0.5, 1.6, len(walkers)), first_id=standing.n_people
    )
    robot = (
        RobotPath(path, speed=rng.uniform(0.2, 0.8))
        if is_driving
        else RobotPath(np.array([[-half_x + 0.5, 0.0]]), yaw=0.0)
    )
    return Scenario(
        name="random",
        seed=seed,
        world=World.merge(parts),
        crowd=concat([standing, walking]),
        robot=robot,
        sensor_name=sensor_name,
        n_scans=n_scans,
        scan_period=sensor(sensor_name).scan_time,
    )


SCENARIOS: dict[str, Callable[[int, int, str], Scenario]] = {
    "single": single,
    "group": group,
    "objects": objects,
    "random": random_scene,
}
"""Scenario builders by name: ``builder(seed, n_scans, sensor_name) -> Scenario``."""


def make_scenario(
    name: str, seed: int, n_scans: int | None = None, sensor_name: str = "sick_lms200"
) -> Scenario:
    """Build a named scenario.

    Args:
        name: ``single``, ``group``, ``objects`` or ``random``.
        seed: Seed of every random choice.
        n_scans: Number of scans (default: :data:`DEFAULT_SCANS`).
        sensor_name: Sensor preset.

    Returns:
        The scenario.

    Raises:
        ScanError: If the name or the sensor is unknown (the message lists the choices).
    """
    from legdet.errors import ScanError  # noqa: PLC0415

    if name not in SCENARIOS:
        msg = f"no scenario {name!r}; scenarios: {', '.join(SCENARIOS)}"
        raise ScanError(msg)
    sensor(sensor_name)
    return SCENARIOS[name](seed, DEFAULT_SCANS[name] if n_scans is None else n_scans, sensor_name)
