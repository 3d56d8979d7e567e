"""A plain reference of segmentation and the paper's features, as most people would write it.

Per-segment numpy in a Python loop, with an independent Taubin fit (Chernov's SVD form, not the
Newton form of :mod:`legdet.features.geometry`). It is the baseline of ``legdet bench core`` and an
oracle for the tests; it is never used by the pipeline. It follows the same definitions and the
same documented values on degenerate segments.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from legdet.config import SegmentConfig
from legdet.features.geometry import RADIUS_CAP_M
from legdet.sensors.laser import Scan

__all__ = ["reference_features", "reference_segments", "taubin_svd"]


def reference_segments(scan: Scan, config: SegmentConfig) -> list[NDArray[np.float64]]:
    """Jump-distance segmentation of a scan that is not a full circle (jump method only).

    Args:
        scan: The scan.
        config: Settings; ``method`` must be ``jump``.

    Returns:
        The points (n, 2) of each kept segment, in scan order.
    """
    beams = np.flatnonzero(scan.is_return)
    x, y = scan.points()
    points = np.column_stack([x, y])
    gaps = np.diff(beams) - 1
    with np.errstate(invalid="ignore"):
        free = np.cumsum(scan.ranges.astype(np.float64) > scan.range_max)
    free_between: NDArray[np.int64] = free[beams[1:]] - free[beams[:-1]]
    jumps = np.hypot(np.diff(x), np.diff(y))
    is_cut = (jumps > config.jump_distance_m) | (gaps > config.max_gap_beams) | (free_between > 0)
    cuts = np.flatnonzero(is_cut) + 1
    limit = scan.range_max if config.range_max_m is None else config.range_max_m
    kept = []
    for part in np.split(points, cuts):
        if not config.min_points <= len(part) <= config.max_points:
            continue
        if np.hypot(*part.mean(axis=0)) > limit:
            continue
        kept.append(part)
    return kept


def _line_fallback(p: NDArray[np.float64]) -> tuple[float, float]:
    if len(p) == 1:
        return 0.0, 0.0
    if len(p) == 2:
        return float(np.linalg.norm(p[1] - p[0]) / 2.0), 0.0
    centred = p - p.mean(axis=0)
    smallest = np.linalg.eigvalsh(centred.T @ centred / len(p))[0]
    return RADIUS_CAP_M, float(max(smallest, 0.0))


def taubin_svd(p: NDArray[np.float64]) -> tuple[float, float, float, float]:
    """Taubin circle fit by SVD (Chernov's TaubinSVD), with legdet's degenerate-set rule.

    Args:
        p: Points (n, 2).

    Returns:
        Centre x, centre y, radius and mean squared radial error; degenerate sets give
        ``nan`` centres with the documented radius and error.
    """
    if len(p) < 3:
        r, e = _line_fallback(p)
        return math.nan, math.nan, r, e
    mean = p.mean(axis=0)
    centred = p - mean
    z = (centred**2).sum(axis=1)
    zmean = z.mean()
    if zmean <= 0.0:
        return float(mean[0]), float(mean[1]), 0.0, 0.0
    z0 = (z - zmean) / (2.0 * math.sqrt(zmean))
    zxy = np.column_stack([z0, centred])
    _, _, vt = np.linalg.svd(zxy, full_matrices=False)
    a = vt[2]
    a = np.array([a[0], a[1], a[2], 0.0])
    a[0] = a[0] / (2.0 * math.sqrt(zmean))
    a[3] = -zmean * a[0]
    if abs(a[0]) < 1e-14:
        r, e = _line_fallback(p)
        return math.nan, math.nan, r, e
    centre = -a[1:3] / a[0] / 2.0 + mean
    radius = math.sqrt(a[1] ** 2 + a[2] ** 2 - 4.0 * a[0] * a[3]) / abs(a[0]) / 2.0
    if radius > RADIUS_CAP_M:
        r, e = _line_fallback(p)
        return math.nan, math.nan, r, e
    err = float(np.mean((np.hypot(*(p - centre).T) - radius) ** 2))
    return float(centre[0]), float(centre[1]), radius, err


def reference_features(p: NDArray[np.float64]) -> list[float]:
    """The paper's nine features of one segment, in the ``paper`` set's column order.

    Args:
        p: Points (n, 2) in scan order.

    Returns:
        depth, width, perimeter, radius, sigma, area, distance, n_points, angles.
    """
    n = len(p)
    chord = p[-1] - p[0]
    length = float(np.linalg.norm(chord))
    if length > 1e-12:
        u = chord / length
    else:
        c = p.mean(axis=0)
        u = np.array([-c[1], c[0]]) / max(float(np.linalg.norm(c)), 1e-300)
    along = p @ u
    across = p @ np.array([-u[1], u[0]])
    polyline = float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1)))
    centred = p - p.mean(axis=0)
    nxt = np.roll(centred, -1, axis=0)
    area = 0.5 * abs(float(np.sum(centred[:, 0] * nxt[:, 1] - nxt[:, 0] * centred[:, 1])))
    _, _, radius, sigma = taubin_svd(p)
    if n >= 3:
        a = p[0] - p[1:-1]
        b = p[-1] - p[1:-1]
        theta = np.arctan2(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], (a * b).sum(axis=1))
        angles = float(np.mean(np.where(theta < 0, theta + 2 * math.pi, theta)))
    else:
        angles = math.pi
    return [
        float(np.ptp(across)),
        float(np.ptp(along)),
        polyline + length,
        radius,
        sigma,
        area if n >= 3 else 0.0,
        float(np.linalg.norm(p.mean(axis=0))),
        float(n),
        angles,
    ]
