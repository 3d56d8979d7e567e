"""Exact ray casting of all beams of a sweep against circles, ellipses and line segments (compiled).

The loop runs primitive by primitive over only the beams whose direction can reach the primitive
(its bounding circle seen from the sensor), so a scan costs about the number of beams times the
number of primitives *along each beam*, not times all primitives. Each beam has its own origin and
time within the sweep, so a moving robot and moving legs are seen where they are when the beam is
fired. The nearest hit of each beam wins.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from legdet.jit import compiled, packed
from legdet.sim.world import World

__all__ = ["Shapes", "Sweep", "cast_rays", "cast_scan", "cast_sweep"]


class Sweep(NamedTuple):
    """The beams of one sweep as the ray caster reads them."""

    ox: NDArray[np.float64]
    """World x of the sensor when each beam fires (m), shape (n_beams,)."""
    oy: NDArray[np.float64]
    """World y of the sensor per beam (m)."""
    heading: NDArray[np.float64]
    """World direction of each beam (rad)."""
    frac: NDArray[np.float64]
    """Time of each beam as a fraction of the sweep, 0 to 1 (moves the ellipses)."""
    increment: float
    """Angle between beams (rad, signed), for finding the beams near a primitive."""
    is_full_circle: bool
    """Whether beam indices wrap around."""
    max_range: float
    """Beams hit nothing farther (m)."""
    motion_margin_m: float
    """How far the sensor moves during the sweep (m), widens the beam windows."""


class Shapes(NamedTuple):
    """What the beams of one sweep can hit."""

    circles: NDArray[np.float64]
    """Static circles (cx, cy, r), shape (n_c, 3)."""
    ellipses0: NDArray[np.float64]
    """Ellipses (cx, cy, a, b, yaw) at the start of the sweep, shape (n_e, 5)."""
    ellipses1: NDArray[np.float64]
    """The same ellipses at the end of the sweep (moved linearly in between)."""
    lines: NDArray[np.float64]
    """Static line segments (x0, y0, x1, y1), shape (n_l, 4)."""

    @classmethod
    def static(cls, circles: NDArray[np.float64], lines: NDArray[np.float64]) -> Shapes:
        """Shapes that do not move during the sweep: circles and lines, no ellipses."""
        return cls(
            np.asarray(circles, np.float64).reshape(-1, 3),
            _NO_ELLIPSES,
            _NO_ELLIPSES,
            np.asarray(lines, np.float64).reshape(-1, 4),
        )


_NO_ELLIPSES = np.zeros((0, 5))


@compiled
def _beam_windows(
    cx: float,
    cy: float,
    radius: float,
    ox: float,
    oy: float,
    heading0: float,
    increment: float,
    n_beams: int,
    is_full_circle: bool,
) -> NDArray[np.int64]:
    """Ranges of beam indices that can hit a bounding circle, as rows (first, last).

    A full circle gives one range whose indices are taken modulo ``n_beams``. Otherwise the window
    may wrap through the blind zone behind the sensor, so it is cut into up to three clamped
    ranges (one turn earlier, as is, one turn later); empty ranges have first > last.
    """
    out = np.empty((3, 2), np.int64)
    out[:, 0] = 1
    out[:, 1] = 0
    dx = cx - ox
    dy = cy - oy
    dist = math.sqrt(dx * dx + dy * dy)
    if dist <= radius:
        out[0, 0] = 0
        out[0, 1] = n_beams - 1
        return out
    half = math.asin(radius / dist)
    delta = math.atan2(dy, dx) - heading0
    # The bearing measured from beam 0 in the direction of the increment, in [0, one turn).
    turn = 2.0 * math.pi
    delta = delta % turn if increment > 0.0 else -((-delta) % turn)
    centre = delta / increment
    width = half / abs(increment) + 2.0
    lo = math.floor(centre - width)
    hi = math.ceil(centre + width)
    if is_full_circle:
        out[0, 0] = lo
        out[0, 1] = min(hi, lo + n_beams - 1)
        return out
    span = round(turn / abs(increment))
    for j in range(3):
        shift = (j - 1) * span
        out[j, 0] = max(lo + shift, 0)
        out[j, 1] = min(hi + shift, n_beams - 1)
    return out


@compiled
def _window_beams(windows: NDArray[np.int64]) -> NDArray[np.int64]:
    """The beam indices of the ranges of :func:`_beam_windows`, in order."""
    total = 0
    for j in range(3):
        total += max(windows[j, 1] - windows[j, 0] + 1, 0)
    out = np.empty(total, np.int64)
    i = 0
    for j in range(3):
        for kk in range(windows[j, 0], windows[j, 1] + 1):
            out[i] = kk
            i += 1
    return out


@compiled
def cast_sweep(
    sweep: Sweep, shapes: Shapes
) -> tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.float64]]:
    """Cast every beam of one sweep.

    Args:
        sweep: The beams (:class:`Sweep`, passed :func:`legdet.jit.packed`).
        shapes: What they can hit (:class:`Shapes`, packed too).

    Returns:
        Distance of each beam's hit (inf when none), index of the primitive hit (circles first,
        then ellipses, then lines; -1 for none), and the cosine of the incidence angle between the
        beam and the surface normal (1 head-on, 0 grazing).
    """
    sweep, shapes = Sweep(*sweep), Shapes(*shapes)  # named again: legdet.jit
    ox, oy, heading, frac = sweep.ox, sweep.oy, sweep.heading, sweep.frac
    increment, is_full_circle = sweep.increment, sweep.is_full_circle
    max_range, motion_margin_m = sweep.max_range, sweep.motion_margin_m
    circles, ellipses0, ellipses1, lines = (
        shapes.circles,
        shapes.ellipses0,
        shapes.ellipses1,
        shapes.lines,
    )
    n = ox.size
    n_c = circles.shape[0]
    n_e = ellipses0.shape[0]
    dist = np.full(n, np.float64(max_range))
    hit = np.full(n, -1, np.int64)
    cos_inc = np.zeros(n)
    mid = n // 2
    sx = ox[mid]
    sy = oy[mid]
    h0 = heading[0]
    dirx = np.cos(heading)
    diry = np.sin(heading)

    for i in range(n_c):
        cx, cy, r = circles[i, 0], circles[i, 1], circles[i, 2]
        windows = _beam_windows(
            cx, cy, r + motion_margin_m, sx, sy, h0, increment, n, is_full_circle
        )
        for kk in _window_beams(windows):
            k = kk % n
            fx = ox[k] - cx
            fy = oy[k] - cy
            b = fx * dirx[k] + fy * diry[k]
            c = fx * fx + fy * fy - r * r
            if c <= 0.0:
                continue  # the sensor is inside: it cannot see this circle
            disc = b * b - c
            if disc < 0.0:
                continue
            t = -b - math.sqrt(disc)
            if 0.0 < t < dist[k]:
                dist[k] = t
                hit[k] = i
                nx = (fx + t * dirx[k]) / r
                ny = (fy + t * diry[k]) / r
                cos_inc[k] = abs(nx * dirx[k] + ny * diry[k])

    for i in range(n_e):
        reach = max(ellipses0[i, 2], ellipses0[i, 3], ellipses1[i, 2], ellipses1[i, 3])
        mx = 0.5 * (ellipses0[i, 0] + ellipses1[i, 0])
        my = 0.5 * (ellipses0[i, 1] + ellipses1[i, 1])
        moved = 0.5 * math.hypot(
            ellipses1[i, 0] - ellipses0[i, 0], ellipses1[i, 1] - ellipses0[i, 1]
        )
        windows = _beam_windows(
            mx, my, reach + moved + motion_margin_m, sx, sy, h0, increment, n, is_full_circle
        )
        for kk in _window_beams(windows):
            k = kk % n
            f = frac[k]
            ecx = ellipses0[i, 0] + f * (ellipses1[i, 0] - ellipses0[i, 0])
            ecy = ellipses0[i, 1] + f * (ellipses1[i, 1] - ellipses0[i, 1])
            a = ellipses0[i, 2] + f * (ellipses1[i, 2] - ellipses0[i, 2])
            bb = ellipses0[i, 3] + f * (ellipses1[i, 3] - ellipses0[i, 3])
            yaw = ellipses0[i, 4] + f * (ellipses1[i, 4] - ellipses0[i, 4])
            cy_, sy_ = math.cos(yaw), math.sin(yaw)
            # Into the ellipse's frame, then scaled so that the ellipse is the unit circle.
            px = ox[k] - ecx
            py = oy[k] - ecy
            lx = (px * cy_ + py * sy_) / a
            ly = (-px * sy_ + py * cy_) / bb
            dx = (dirx[k] * cy_ + diry[k] * sy_) / a
            dy = (-dirx[k] * sy_ + diry[k] * cy_) / bb
            qa = dx * dx + dy * dy
            qb = lx * dx + ly * dy
            qc = lx * lx + ly * ly - 1.0
            if qc <= 0.0:
                continue
            disc = qb * qb - qa * qc
            if disc < 0.0:
                continue
            t = (-qb - math.sqrt(disc)) / qa
            if 0.0 < t < dist[k]:
                dist[k] = t
                hit[k] = n_c + i
                # Normal of the ellipse at the hit, in its frame, rotated back.
                hx = (lx + t * dx) / a
                hy = (ly + t * dy) / bb
                nx = hx * cy_ - hy * sy_
                ny = hx * sy_ + hy * cy_
                norm = math.hypot(nx, ny)
                cos_inc[k] = abs(nx * dirx[k] + ny * diry[k]) / norm

    for j in range(lines.shape[0]):
        x0, y0, x1, y1 = lines[j, 0], lines[j, 1], lines[j, 2], lines[j, 3]
        ex = x1 - x0
        ey = y1 - y0
        length = math.hypot(ex, ey)
        if length == 0.0:
            continue
        windows = _beam_windows(
            0.5 * (x0 + x1),
            0.5 * (y0 + y1),
            0.5 * length + motion_margin_m,
            sx,
            sy,
            h0,
            increment,
            n,
            is_full_circle,
        )
        for kk in _window_beams(windows):
            k = kk % n
            denom = dirx[k] * ey - diry[k] * ex
            if denom == 0.0:
                continue
            wx = x0 - ox[k]
            wy = y0 - oy[k]
            t = (wx * ey - wy * ex) / denom
            u = (wx * diry[k] - wy * dirx[k]) / denom
            if 0.0 < t < dist[k] and 0.0 <= u <= 1.0:
                dist[k] = t
                hit[k] = n_c + n_e + j
                cos_inc[k] = abs(dirx[k] * ey - diry[k] * ex) / length

    for k in range(n):
        if hit[k] < 0:
            dist[k] = math.inf
    return dist, hit, cos_inc


def cast_rays(
    ox: float,
    oy: float,
    angles: NDArray[np.float64],
    circles: NDArray[np.float64],
    lines: NDArray[np.float64],
    max_range: float,
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Cast rays from one origin against static circles and lines (a snapshot, no sweep).

    Args:
        ox: Origin x in the world frame (m).
        oy: Origin y (m).
        angles: World direction of each ray (rad), evenly spaced, shape (n_rays,).
        circles: Circles (cx, cy, r), shape (n_c, 3).
        lines: Line segments (x0, y0, x1, y1), shape (n_l, 4).
        max_range: Rays hit nothing beyond this distance (m).

    Returns:
        Distance to the hit (inf when none) and the index of the primitive hit (circles first,
        then lines; -1 for none).
    """
    n = angles.size
    increment = float(angles[1] - angles[0]) if n > 1 else 1.0
    turn = abs(increment) * n >= 2.0 * math.pi - 0.5 * abs(increment)
    sweep = Sweep(
        np.full(n, float(ox)),
        np.full(n, float(oy)),
        np.asarray(angles, np.float64),
        np.zeros(n),
        increment,
        turn,
        float(max_range),
        0.0,
    )
    dist, hit, _ = cast_sweep(packed(sweep), packed(Shapes.static(circles, lines)))
    return dist, hit


def cast_scan(
    world: World,
    pose: tuple[float, float, float],
    angles: NDArray[np.float64],
    max_range: float,
) -> tuple[NDArray[np.float64], NDArray[np.int32], NDArray[np.int8]]:
    """Cast the beams of a laser at ``pose`` into a static world and say what each beam hit.

    Args:
        world: The world.
        pose: Laser pose in the world (x m, y m, yaw rad).
        angles: Beam angles in the laser frame (rad), evenly spaced, shape (n_beams,).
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
