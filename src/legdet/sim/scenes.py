"""Seeded scenes and noisy scans of them: the first, static part of the built-in simulator.

A scene is a room with standing people (two leg circles each) and leg-like and box-like clutter.
:func:`simulate_scan` casts a sensor's beams into it and adds the sensor's datasheet range noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from legdet.scan import Scan, SensorSpec
from legdet.sim.raycast import cast_scan
from legdet.sim.world import ObjectClass, World

__all__ = ["Scene", "random_room", "simulate_scan"]

# Shin cross-sections at 30 cm height: radius 4-7 cm (adult calf/shin width 8-14 cm).
_LEG_RADIUS_M = (0.04, 0.07)
# Distance between the two leg centres of a standing person (feet together to apart).
_STANCE_M = (0.12, 0.40)


@dataclass(frozen=True)
class Scene:
    """A world with the ground truth of where the people are.

    Attributes:
        world: The primitives.
        people_xy: Position of each person (midpoint of the legs) in the world frame (m), (n, 2).
        leg_ids: Object ids of each person's left and right leg, shape (n, 2).
        seed: Seed the scene was made from.
    """

    world: World
    people_xy: NDArray[np.float64]
    leg_ids: NDArray[np.int32]
    seed: int


def random_room(seed: int, n_people: int = 4, n_clutter: int = 10) -> Scene:
    """Make a rectangular room around the origin with standing people and clutter.

    The sensor is meant to sit at the origin looking along +x. People stand 0.8-6 m away in
    front of it; clutter is poles, table and chair legs (1-25 cm radius), bins and boxes.

    Args:
        seed: Seed of every random choice.
        n_people: Number of standing people.
        n_clutter: Number of clutter objects.

    Returns:
        The scene.
    """
    rng = np.random.default_rng(seed)
    half_x = rng.uniform(4.0, 7.0)
    half_y = rng.uniform(3.0, 6.0)
    parts = [
        World.polyline(
            [[-1.0, -half_y], [half_x, -half_y], [half_x, half_y], [-1.0, half_y]],
            object_id=0,
            kind=ObjectClass.WALL,
        )
    ]
    next_id = 1
    people = []
    leg_ids = []
    for _ in range(n_people):
        dist = rng.uniform(0.8, min(6.0, half_x - 0.5))
        bearing = rng.uniform(-1.2, 1.2)
        px, py = dist * math.cos(bearing), dist * math.sin(bearing)
        yaw = rng.uniform(-math.pi, math.pi)
        stance = rng.uniform(*_STANCE_M)
        ids = []
        for side in (0.5, -0.5):
            lx = px - side * stance * math.sin(yaw)
            ly = py + side * stance * math.cos(yaw)
            parts.append(
                World.circle(lx, ly, rng.uniform(*_LEG_RADIUS_M), next_id, ObjectClass.LEG)
            )
            ids.append(next_id)
            next_id += 1
        people.append((px, py))
        leg_ids.append(ids)
    for _ in range(n_clutter):
        dist = rng.uniform(0.8, half_x - 0.3)
        bearing = rng.uniform(-1.4, 1.4)
        cx, cy = dist * math.cos(bearing), dist * math.sin(bearing)
        kind = rng.choice(4)
        if kind == 0:
            parts.append(World.circle(cx, cy, rng.uniform(0.01, 0.05), next_id, ObjectClass.POLE))
        elif kind == 1:
            # A table or chair: four legs at the corners of a rectangle.
            length, width = rng.uniform(0.4, 1.6), rng.uniform(0.4, 0.9)
            yaw = rng.uniform(-math.pi, math.pi)
            radius = rng.uniform(0.015, 0.04)
            for sx, sy in ((0.5, 0.5), (-0.5, 0.5), (-0.5, -0.5), (0.5, -0.5)):
                dx, dy = sx * length, sy * width
                parts.append(
                    World.circle(
                        cx + dx * math.cos(yaw) - dy * math.sin(yaw),
                        cy + dx * math.sin(yaw) + dy * math.cos(yaw),
                        radius,
                        next_id,
                        ObjectClass.FURNITURE_LEG,
                    )
                )
        elif kind == 2:
            parts.append(World.circle(cx, cy, rng.uniform(0.1, 0.25), next_id, ObjectClass.BIN))
        else:
            parts.append(
                World.box(
                    cx,
                    cy,
                    rng.uniform(0.1, 1.2),
                    rng.uniform(0.1, 0.8),
                    rng.uniform(-math.pi, math.pi),
                    next_id,
                )
            )
        next_id += 1
    return Scene(
        world=World.merge(parts),
        people_xy=np.array(people, np.float64).reshape(-1, 2),
        leg_ids=np.array(leg_ids, np.int32).reshape(-1, 2),
        seed=seed,
    )


def simulate_scan(
    scene: Scene,
    spec: SensorSpec,
    rng: np.random.Generator,
    pose: tuple[float, float, float] = (0.0, 0.0, 0.0),
    stamp: float = 0.0,
) -> tuple[Scan, NDArray[np.int32], NDArray[np.int8]]:
    """Scan a scene with a sensor: exact ray casting plus the datasheet's Gaussian range noise.

    Args:
        scene: The scene.
        spec: The sensor.
        rng: Source of the noise.
        pose: Sensor pose in the world (x m, y m, yaw rad).
        stamp: Time of the first beam (s).

    Returns:
        The scan (no return, +inf, where nothing is within range), and per beam the object id hit
        (-1 for none) and its ObjectClass.
    """
    angles = spec.angle_min + spec.angle_increment * np.arange(spec.n_beams, dtype=np.float64)
    dist, ids, classes = cast_scan(scene.world, pose, angles, spec.range_max)
    hit = np.isfinite(dist)
    dist[hit] += rng.normal(0.0, spec.range_noise_m, int(hit.sum()))
    dist[hit & (dist > spec.range_max)] = np.inf
    return spec.make_scan(dist, stamp=stamp), ids, classes
