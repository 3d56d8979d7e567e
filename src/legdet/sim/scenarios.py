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
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from legdet.config import SimConfig
from legdet.sensors.laser import Scan, sensor
from legdet.sim.people import Crowd, concat, sample_sitting, sample_standing, sample_walking
from legdet.sim.simulate import RobotPath, Scenario, simulate
from legdet.sim.world import ObjectClass, World

__all__ = [
    "DEFAULT_SCANS",
    "MAX_SCANS",
    "MAX_SEED",
    "SCENARIOS",
    "make_scenario",
    "simulated_scans",
]

DEFAULT_SCANS = {"single": 4900, "group": 1200, "objects": 770, "random": 2000}
"""Scans per scenario by default; together they give about the paper's simulated data set."""

MAX_SCANS = 100_000
"""Most scans one scenario may have (2.8 hours at 10 Hz): more is a typo, not a recording."""

MAX_SEED = 2**63 - 1
"""Largest seed; seeds are 0 to this."""


RECORD_PERIOD_S = 0.1
"""Time between recorded scans (10 Hz, as a robot logs them); each scan is still one sweep."""


class _Ids:
    """Hands out object ids."""

    def __init__(self) -> None:
        self.next = 1

    def take(self) -> int:
        self.next += 1
        return self.next - 1


def _room(half_x: float, half_y: float, ids: _Ids) -> World:
    corners = [[-half_x, -half_y], [half_x, -half_y], [half_x, half_y], [-half_x, half_y]]
    return World.polygon(corners, ids.take(), ObjectClass.WALL)


def _leg_ring(yaw: float, length: float, width: float, radius: float, object_id: int) -> World:
    """Four legs at the corners of a rectangle around the origin: a table, chair or desk."""
    c, s = math.cos(yaw), math.sin(yaw)
    parts = []
    for sx, sy in ((0.5, 0.5), (-0.5, 0.5), (-0.5, -0.5), (0.5, -0.5)):
        dx, dy = sx * length, sy * width
        parts.append(
            World.circle(
                dx * c - dy * s, dx * s + dy * c, radius, object_id, ObjectClass.FURNITURE_LEG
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


class _Layout:
    """Free space of a room: things already placed (as discs) and paths to keep clear."""

    def __init__(
        self, rng: np.random.Generator, half_x: float, half_y: float, margin: float = 0.1
    ) -> None:
        self.rng = rng
        self.half = (half_x - margin, half_y - margin)
        self.discs: list[tuple[float, float, float]] = []
        self.paths: list[tuple[NDArray[np.float64], float]] = []

    def keep_clear(self, path: NDArray[np.float64], clearance: float) -> None:
        """Keep everything placed later ``clearance`` metres away from a closed path."""
        self.paths.append((path, clearance))

    def is_free(self, x: float, y: float, radius: float, gap: float) -> bool:
        """Whether a disc fits: inside the room, ``gap`` from other discs, clear of paths."""
        if abs(x) + radius > self.half[0] or abs(y) + radius > self.half[1]:
            return False
        p = np.array([[x, y]])
        for path, clearance in self.paths:
            if _distance_to_path(p, path)[0] < radius + clearance:
                return False
        return all(math.hypot(x - ox, y - oy) >= radius + r + gap for ox, oy, r in self.discs)

    def place(
        self, radius: float, gap: float = 0.3, tries: int = 300
    ) -> tuple[float, float] | None:
        """Find a free spot for a disc and take it (None when the room is full)."""
        for _ in range(tries):
            x = self.rng.uniform(-self.half[0] + radius, self.half[0] - radius)
            y = self.rng.uniform(-self.half[1] + radius, self.half[1] - radius)
            if self.is_free(x, y, radius, gap):
                self.discs.append((x, y, radius))
                return x, y
        return None

    def put(self, thing: World, gap: float = 0.3) -> World | None:
        """Place an object built around the origin; return it moved there (None if no room)."""
        spot = self.place(thing.radius(), gap)
        return None if spot is None else thing.moved(*spot)

    def walk(self, n_points: int, clearance: float, tries: int = 400) -> NDArray[np.float64] | None:
        """A closed walking path through free space that stays ``clearance`` from every disc."""
        for _ in range(tries):
            pts = np.column_stack(
                [
                    self.rng.uniform(-self.half[0] + 0.5, self.half[0] - 0.5, n_points),
                    self.rng.uniform(-self.half[1] + 0.5, self.half[1] - 0.5, n_points),
                ]
            )
            if all(
                _distance_to_path(np.array([[x, y]]), pts)[0] >= r + clearance
                for x, y, r in self.discs
            ):
                return pts
        return None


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


def _loop(half_x: float, half_y: float, margin: float) -> NDArray[np.float64]:
    hx, hy = half_x - margin, half_y - margin
    return np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])


def _loop_time(path: NDArray[np.float64], speed: float) -> float:
    return float(np.sum(np.hypot(*(np.roll(path, -1, axis=0) - path).T)) / speed)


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
        scan_period=RECORD_PERIOD_S,
    )


def _chairs_for(
    sitting: Crowd, seats: NDArray[np.float64], ids: _Ids, rng: np.random.Generator
) -> list[World]:
    """A chair at each seat, wide enough that its sitter's shins pass between its front legs."""
    legs = sitting.legs_at(0.0)
    out = []
    for i in range(sitting.n_people):
        yaw = float(sitting.yaw[i])
        left = np.array([-math.sin(yaw), math.cos(yaw)])
        seat_centre = seats[i]
        half = 0.0
        for k in range(2):
            if not legs.visible[i, k]:
                continue
            lateral = abs(float((legs.centre[i, k] - seat_centre) @ left))
            phi = float(legs.yaw[i, k]) - yaw - math.pi / 2.0
            a, b = legs.axes[i, k]
            half = max(half, lateral + math.hypot(a * math.cos(phi), b * math.sin(phi)))
        radius = rng.uniform(0.011, 0.02)
        width = max(rng.uniform(0.38, 0.46), 2.0 * (half + radius + 0.02))
        chair = _leg_ring(yaw, rng.uniform(0.38, 0.46), width, radius, ids.take())
        out.append(chair.moved(*seat_centre))
    return out


def group(seed: int, n_scans: int, sensor_name: str = "sick_lms200") -> Scenario:
    """25 people (13 standing, 12 sitting), randomly rotated; the robot drives a loop among them."""
    rng = np.random.default_rng([seed, 12])
    ids = _Ids()
    half_x, half_y = 7.0, 6.0
    path = _loop(half_x, half_y, 2.2)
    layout = _Layout(rng, half_x, half_y, margin=0.4)
    layout.keep_clear(path, 0.6)
    standing_xy = np.array([layout.place(0.35, 0.2) for _ in range(13)], np.float64)
    seats = np.array([layout.place(0.55, 0.2) for _ in range(12)], np.float64)
    seat_yaw = rng.uniform(-math.pi, math.pi, len(seats))
    standing = _moved(sample_standing(rng, len(standing_xy), (0.0, 0.0, 0.0, 0.0), 0), standing_xy)
    sitting = sample_sitting(
        rng, len(seats), np.column_stack([seats, seat_yaw]), first_id=len(standing_xy)
    )
    parts = [_room(half_x, half_y, ids), *_chairs_for(sitting, seats, ids, rng)]
    speed = 0.5
    return Scenario(
        name="group",
        seed=seed,
        world=World.merge(parts),
        crowd=concat([standing, sitting]),
        robot=RobotPath(path, speed=speed),
        sensor_name=sensor_name,
        n_scans=n_scans,
        scan_period=RECORD_PERIOD_S,
    )


def _region(box: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
    """(x0, x1, y0, y1) as the (x_min, y_min, x_max, y_max) of the people samplers."""
    return box[0], box[2], box[1], box[3]


def _moved(crowd: Crowd, xy: NDArray[np.float64]) -> Crowd:
    """Put standing people at the given positions."""
    xy = np.asarray(xy, np.float64).reshape(-1, 2)
    return replace(crowd, position=xy, path=np.repeat(xy[:, None, :], crowd.path.shape[1], axis=1))


def _clutter_item(rng: np.random.Generator, ids: _Ids) -> World:
    """A rectangle, a cylinder of 1-50 cm radius (leg-like ones included) or a short wall."""
    kind = rng.choice(5, p=[0.3, 0.25, 0.2, 0.15, 0.1])
    yaw = rng.uniform(-math.pi, math.pi)
    if kind == 0:
        return World.box(0.0, 0.0, rng.uniform(0.1, 1.5), rng.uniform(0.05, 0.8), yaw, ids.take())
    if kind == 1:  # leg-like cylinders: the hard negatives
        return World.circle(0.0, 0.0, rng.uniform(0.03, 0.09), ids.take(), ObjectClass.POLE)
    if kind == 2:
        return World.circle(0.0, 0.0, rng.uniform(0.01, 0.03), ids.take(), ObjectClass.POLE)
    if kind == 3:
        return World.circle(0.0, 0.0, rng.uniform(0.1, 0.5), ids.take(), ObjectClass.BIN)
    half = rng.uniform(0.3, 1.5)
    c, s = math.cos(yaw), math.sin(yaw)
    return World.polyline(
        [[-half * c, -half * s], [half * c, half * s]], ids.take(), ObjectClass.WALL
    )


def _furniture_item(rng: np.random.Generator, ids: _Ids) -> World:
    """A table, a chair, a desk (side panel and legs), a bin or a pole."""
    kind = rng.choice(5, p=[0.25, 0.3, 0.15, 0.15, 0.15])
    yaw = rng.uniform(-math.pi, math.pi)
    if kind == 0:
        return _leg_ring(
            yaw, rng.uniform(0.7, 1.8), rng.uniform(0.6, 0.9), rng.uniform(0.015, 0.04), ids.take()
        )
    if kind == 1:
        return _leg_ring(
            yaw,
            rng.uniform(0.38, 0.46),
            rng.uniform(0.38, 0.46),
            rng.uniform(0.01, 0.02),
            ids.take(),
        )
    if kind == 2:
        length = rng.uniform(1.0, 1.8)
        c, s = math.cos(yaw), math.sin(yaw)
        oid = ids.take()
        panel = World.box(-0.5 * length * c, -0.5 * length * s, 0.03, 0.6, yaw, oid)
        leg = World.circle(
            0.5 * length * c, 0.5 * length * s, 0.025, oid, ObjectClass.FURNITURE_LEG
        )
        return World.merge([panel, leg])
    if kind == 3:
        return World.circle(0.0, 0.0, rng.uniform(0.12, 0.25), ids.take(), ObjectClass.BIN)
    return World.circle(0.0, 0.0, rng.uniform(0.015, 0.06), ids.take(), ObjectClass.POLE)


def _fill(layout: _Layout, n: int, make: Callable[[], World], gap: float) -> list[World]:
    placed = [layout.put(make(), gap) for _ in range(n)]
    return [w for w in placed if w is not None]


def objects(seed: int, n_scans: int, sensor_name: str = "sick_lms200") -> Scenario:
    """Walls, rectangles and cylinders of many sizes, no people; the robot drives a loop."""
    rng = np.random.default_rng([seed, 13])
    ids = _Ids()
    half_x, half_y = 8.0, 6.0
    path = _loop(half_x, half_y, 2.5)
    layout = _Layout(rng, half_x, half_y)
    layout.keep_clear(path, 0.5)
    parts = [_room(half_x, half_y, ids), *_fill(layout, 40, lambda: _clutter_item(rng, ids), 0.3)]
    return Scenario(
        name="objects",
        seed=seed,
        world=World.merge(parts),
        crowd=concat([]),
        robot=RobotPath(path, speed=0.6),
        sensor_name=sensor_name,
        n_scans=n_scans,
        scan_period=RECORD_PERIOD_S,
    )


def random_scene(seed: int, n_scans: int, sensor_name: str = "sick_lms200") -> Scenario:
    """A random room with furniture, clutter, standing and walking people; the robot may drive."""
    rng = np.random.default_rng([seed, 14])
    ids = _Ids()
    half_x, half_y = rng.uniform(4.0, 9.0), rng.uniform(3.0, 7.0)
    is_driving = rng.random() < 0.5
    layout = _Layout(rng, half_x, half_y)
    if is_driving:
        path = _loop(half_x, half_y, min(half_x, half_y) * 0.5)
        layout.keep_clear(path, 0.6)
        robot = RobotPath(path, speed=rng.uniform(0.2, 0.8))
    else:
        robot = RobotPath(np.array([[-half_x + 0.5, 0.0]]), yaw=0.0)
        layout.discs.append((-half_x + 0.5, 0.0, 0.5))
    parts = [_room(half_x, half_y, ids)]
    parts += _fill(layout, int(rng.integers(6, 16)), lambda: _furniture_item(rng, ids), 0.4)
    parts += _fill(layout, int(rng.integers(4, 14)), lambda: _clutter_item(rng, ids), 0.4)
    spots = [layout.place(0.35, 0.3) for _ in range(int(rng.integers(0, 6)))]
    standing_xy = np.array([p for p in spots if p is not None], np.float64).reshape(-1, 2)
    standing = _moved(sample_standing(rng, len(standing_xy), (0.0, 0.0, 0.0, 0.0), 0), standing_xy)
    paths = [layout.walk(int(rng.integers(3, 5)), 0.4) for _ in range(int(rng.integers(1, 5)))]
    walkers = [p for p in paths if p is not None]
    walking = sample_walking(
        rng, walkers, rng.uniform(0.5, 1.6, len(walkers)), first_id=standing.n_people
    )
    return Scenario(
        name="random",
        seed=seed,
        world=World.merge(parts),
        crowd=concat([standing, walking]),
        robot=robot,
        sensor_name=sensor_name,
        n_scans=n_scans,
        scan_period=RECORD_PERIOD_S,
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
        ConfigError: If ``n_scans`` is not 1 to :data:`MAX_SCANS` or ``seed`` not 0 to
            :data:`MAX_SEED`.
    """
    from legdet.errors import ConfigError, ScanError  # noqa: PLC0415

    if name not in SCENARIOS:
        msg = f"no scenario {name!r}; scenarios: {', '.join(SCENARIOS)}"
        raise ScanError(msg)
    if n_scans is not None and not 1 <= n_scans <= MAX_SCANS:
        msg = f"scenario {name!r}: scans {n_scans}; expected 1 to {MAX_SCANS:,} scans"
        raise ConfigError(msg)
    if not 0 <= seed <= MAX_SEED:
        msg = f"scenario {name!r}: seed {seed}; expected 0 to {MAX_SEED} (2**63 - 1)"
        raise ConfigError(msg)
    sensor(sensor_name)
    return SCENARIOS[name](seed, DEFAULT_SCANS[name] if n_scans is None else n_scans, sensor_name)


def simulated_scans(
    name: str, n_scans: int, seed: int = 0, sensor_name: str = "sick_lms200", per_seed: int = 50
) -> list[Scan]:
    """Scans of a scenario drawn from several seeds (varied rooms), for benchmarks and tests.

    Args:
        name: Scenario name (see :mod:`legdet.sim.scenarios`).
        n_scans: Number of scans.
        seed: Base seed; scenario ``i`` uses ``seed * 1000 + i``.
        sensor_name: Sensor preset.
        per_seed: Scans taken from each scenario.

    Returns:
        The scans, with the default sensor model.
    """
    scans: list[Scan] = []
    i = 0
    while len(scans) < n_scans:
        count = min(per_seed, n_scans - len(scans))
        scenario = make_scenario(name, seed * 1000 + i, count, sensor_name)
        scans += simulate(scenario, SimConfig()).scans()
        i += 1
    return scans
