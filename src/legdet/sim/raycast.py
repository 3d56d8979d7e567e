"""Exact ray casting of all beams of a scan against all primitives of a world (compiled)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from legdet.jit import compiled
from legdet.sim.world import World

__all__ = ["cast_rays", "cast_scan"]


@compiled
def cast_rays(
    ox: float,
    oy: float,
    angles: NDArray[np.float64],
    circles: NDArray[np.float64],
    lines: NDArray[np.float64],
    max_range: float,
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Cast rays from one origin; the nearest hit of each ray wins.

    Args:
        ox: Origin x in the world frame (m).
        oy: Origin y (m).
        angles: World-frame direction of each ray (rad), shape (n_rays,).
        circles: Circles (cx, cy, r), shape (n_circles, 3).
        lines: Line segments (x0, y0, x1, y1), shape (n_lines, 4).
        max_range: Rays hit nothing beyond this distance (m).

    Returns:
        Distance to the hit (inf when none within ``max_range``) and the index of the primitive
        hit: ``i`` for circle ``i``, ``n_circles + j`` for line ``j``, -1 for none.
    """
    n = angles.size
    n_circles = circles.shape[0]
    dist = np.full(n, np.inf)
    hit = np.full(n, -1, np.int64)
    for k in range(n):
        dx = math.cos(angles[k])
        dy = math.sin(angles[k])
        best = max_range
        best_i = -1
        for i in range(n_circles):
            fx = ox - circles[i, 0]
            fy = oy - circles[i, 1]
            b = fx * dx + fy * dy
            c = fx * fx + fy * fy - circles[i, 2] * circles[i, 2]
            if c <= 0.0:
                continue  # the sensor is inside this circle: it cannot see it
            disc = b * b - c
            if disc < 0.0:
                continue
            t = -b - math.sqrt(disc)
            if 0.0 < t < best:
                best = t
                best_i = i
        for j in range(lines.shape[0]):
            ex = lines[j, 2] - lines[j, 0]
            ey = lines[j, 3] - lines[j, 1]
            denom = dx * ey - dy * ex
            if denom == 0.0:
                continue
            wx = lines[j, 0] - ox
            wy = lines[j, 1] - oy
            t = (wx * ey - wy * ex) / denom
            u = (wx * dy - wy * dx) / denom
            if 0.0 < t < best and 0.0 <= u <= 1.0:
                best = t
                best_i = n_circles + j
        if best_i >= 0:
            dist[k] = best
            hit[k] = best_i
    return dist, hit


def cast_scan(
    world: World,
    pose: tuple[float, float, float],
    angles: NDArray[np.float64],
    max_range: float,
) -> tuple[NDArray[np.float64], NDArray[np.int32], NDArray[np.int8]]:
    """Cast the beams of a laser at ``pose`` and say what each beam hit.

    Args:
        world: The world.
        pose: Laser pose in the world (x m, y m, yaw rad).
        angles: Beam angles in the laser frame (rad), shape (n_beams,).
        max_range: Largest range the laser sees (m).

    Returns:
        Range of each beam (inf when nothing within ``max_range``), the object id hit (-1 for
        none) and its ObjectClass (0 for none).
    """
    x, y, yaw = pose
    dist, hit = cast_rays(x, y, angles + yaw, world.circles, world.lines, max_range)
    ids = np.concatenate([world.circle_id, world.line_id, np.array([-1], np.int32)])
    classes = np.concatenate([world.circle_class, world.line_class, np.array([0], np.int8)])
    return dist, ids[hit], classes[hit]
