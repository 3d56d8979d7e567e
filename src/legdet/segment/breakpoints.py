"""Cutting a scan into segments at breakpoints: the compiled kernel behind ``segment_scan``.

Two rules decide where a segment ends, between two consecutive points with a return:

* **jump distance**: the points are farther apart than a fixed threshold (the paper, section 5.2);
* **adaptive breakpoint** (Borges and Aldon 2004, "Line extraction in 2D range images for mobile
  robotics"): the threshold grows with range, ``D = r * sin(dphi) / sin(lambda - dphi) + 3 sigma``,
  where ``r`` is the nearer of the two ranges and ``dphi`` the angle between the two beams. A
  floor keeps very close points from being split.

No-return beams (REP 117) never become points, and they are of two kinds:

* **free**: ``+inf`` or a range above ``range_max``: the beam saw nothing within range, which is
  evidence of free space, so it always ends a segment (it may pass between two legs);
* **unknown**: NaN, ``-inf``, zero or below ``range_min``: a dropout (dark cloth, a grazing
  surface, an invalid reading). A run of at most ``max_gap_beams`` unknown beams between two points
  does not split the segment if the two points pass the rule, so a dropout inside a leg keeps the
  leg whole; a longer run always splits.

In a 360-degree scan the last beam neighbours the first, so a segment across the seam is one
segment.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from legdet.jit import compiled

__all__ = ["METHOD_ADAPTIVE", "METHOD_JUMP", "BeamTable", "CutSettings", "cut_scan"]

METHOD_JUMP = 0
METHOD_ADAPTIVE = 1


class CutSettings(NamedTuple):
    """The segmentation settings as the kernel reads them (from a ``SegmentConfig``)."""

    method: int
    """METHOD_JUMP or METHOD_ADAPTIVE."""
    jump_m: float
    """Jump distance (m), jump method."""
    lam: float
    """Worst incidence angle lambda (rad), adaptive method."""
    noise3: float
    """Three times the range noise sigma (m), adaptive method."""
    floor_m: float
    """Smallest threshold (m), adaptive method."""
    max_gap: int
    """Longest run of no-return beams that may be bridged."""
    min_points: int
    """Segments with fewer points are dropped."""
    max_points: int
    """Segments with more points are dropped."""
    range_max_m: float
    """Segments whose centroid is farther from the sensor are dropped (m); inf: the scan's own
    ``range_max`` is the limit."""


class BeamTable(NamedTuple):
    """The directions of a sensor's beams, computed once per sensor geometry."""

    cos: NDArray[np.float64]
    """Cosine of each beam's angle, shape (n_beams,)."""
    sin: NDArray[np.float64]
    """Sine of each beam's angle, shape (n_beams,)."""
    is_full_circle: bool
    """Whether the last beam neighbours the first."""


@compiled
def _is_break(
    r0: float,
    r1: float,
    dist2: float,
    n_between: int,
    has_free: bool,
    increment: float,
    settings: CutSettings,
) -> bool:
    if has_free or n_between > settings.max_gap:
        return True
    if settings.method == METHOD_JUMP:
        return dist2 > settings.jump_m * settings.jump_m
    dphi = increment * (n_between + 1)
    lam = settings.lam
    if dphi >= lam:
        return True
    threshold = min(r0, r1) * math.sin(dphi) / math.sin(lam - dphi) + settings.noise3
    limit = max(threshold, settings.floor_m)
    return dist2 > limit * limit


@compiled
def _clear(neighbour: float, has_return: bool, end: float) -> bool:
    """Whether a neighbouring beam leaves a segment's end in view.

    It does when it returned a farther range, or no range at all (no return, out of range, or a
    driver's error code below ``range_min``); only ``-inf``, REP 117's "too close", counts as
    something in front. So a person in front of a wall beyond the scanner's range, and one whose
    background a tool blanked (as in the leg_tracker training bags), look like a person in front
    of a wall in range: not occluded.
    """
    if has_return:
        return neighbour > end
    return neighbour != -math.inf


@compiled
def cut_scan(
    ranges: NDArray[np.float32],
    range_min: float,
    range_max: float,
    angle_increment: float,
    beams: BeamTable,
    settings: CutSettings,
) -> tuple[NDArray[np.int32], NDArray[np.float64], NDArray[np.int64], NDArray[np.bool_]]:
    """Cut one scan into segments.

    Args:
        ranges: Range per beam (m), shape (n_beams,).
        range_min: Smallest valid range (m); see :func:`legdet.sensors.laser.has_return`.
        range_max: Largest valid range (m).
        angle_increment: Angle between beams (rad), non-zero.
        beams: The beams' directions, as a :class:`BeamTable` or its :func:`legdet.jit.packed`.
        settings: The settings, as a :class:`CutSettings` or its :func:`legdet.jit.packed`.

    Returns:
        beam index (n_points,) and x, y (2, n_points) of every kept point, segment after
        segment; segment offsets (n_segments + 1,); and the occluded-before and occluded-after
        flags of each segment (2, n_segments). Few arrays, because returning each one costs.
    """
    beams, settings = BeamTable(*beams), CutSettings(*settings)  # named again: legdet.jit
    cos_table, sin_table, is_full_circle = beams.cos, beams.sin, beams.is_full_circle
    n_beams = ranges.size
    increment = abs(angle_increment)
    idx = np.empty(n_beams, np.int64)
    px = np.empty(n_beams, np.float64)
    py = np.empty(n_beams, np.float64)
    valid = np.empty(n_beams, np.bool_)
    # free_before[k]: a free beam lies between valid point k - 1 and valid point k.
    free_before = np.zeros(n_beams + 1, np.bool_)
    m = 0
    seen_free = False
    for i in range(n_beams):
        r = np.float64(ranges[i])
        # The same test as legdet.sensors.laser.has_return (REP 117); NaN fails every comparison.
        valid[i] = r > 0.0 and r >= range_min and r <= range_max and r < math.inf
        if valid[i]:
            idx[m] = i
            px[m] = r * cos_table[i]
            py[m] = r * sin_table[i]
            free_before[m] = seen_free
            seen_free = False
            m += 1
        elif r > range_max:  # +inf or beyond range: free space
            seen_free = True
    # Free beams after the last point, for the seam of a full circle.
    free_before[m] = seen_free

    # brk[k]: a segment ends after valid point k (k = m - 1 is the seam pair of a full circle).
    brk = np.ones(max(m, 1), np.bool_)
    for k in range(m - 1):
        dx = px[k + 1] - px[k]
        dy = py[k + 1] - py[k]
        brk[k] = _is_break(
            np.float64(ranges[idx[k]]),
            np.float64(ranges[idx[k + 1]]),
            dx * dx + dy * dy,
            int(idx[k + 1] - idx[k] - 1),
            free_before[k + 1],
            increment,
            settings,
        )
    n_breaks = 0
    for k in range(m - 1):
        if brk[k]:
            n_breaks += 1
    if m >= 2 and is_full_circle and n_breaks > 0:
        dx = px[0] - px[m - 1]
        dy = py[0] - py[m - 1]
        brk[m - 1] = _is_break(
            np.float64(ranges[idx[m - 1]]),
            np.float64(ranges[idx[0]]),
            dx * dx + dy * dy,
            int(n_beams - 1 - idx[m - 1] + idx[0]),
            free_before[m] or free_before[0],
            increment,
            settings,
        )

    # Walk the points from just after a break, so a segment across the seam stays whole.
    first = 0
    if m >= 2 and is_full_circle and not brk[m - 1]:
        for k in range(m - 1):
            if brk[k]:
                first = k + 1
                break

    out_beam = np.empty(m, np.int32)
    out_xy = np.empty((2, m), np.float64)
    offsets = np.zeros(m + 1, np.int64)
    occluded = np.empty((2, m), np.bool_)
    n_seg = 0
    n_out = 0
    # the scan's own range_max bounds every centroid: a config above it is the same
    limit = min(settings.range_max_m, range_max)
    start = 0  # position (0..m-1, relative to first) where the current run starts
    for step in range(m):
        k = (first + step) % m
        if not brk[k] and step != m - 1:
            continue
        length = step - start + 1
        if settings.min_points <= length <= settings.max_points:
            sx = 0.0
            sy = 0.0
            for j in range(start, step + 1):
                kk = (first + j) % m
                sx += px[kk]
                sy += py[kk]
            cx = sx / length
            cy = sy / length
            if math.sqrt(cx * cx + cy * cy) <= limit:
                for j in range(start, step + 1):
                    kk = (first + j) % m
                    out_beam[n_out] = idx[kk]
                    out_xy[0, n_out] = px[kk]
                    out_xy[1, n_out] = py[kk]
                    n_out += 1
                offsets[n_seg + 1] = n_out
                # Occlusion at each end: unless the neighbouring beam returned something farther
                # away or nothing at all, something may hide the object's continuation.
                k_first = (first + start) % m
                b0 = idx[k_first]
                b1 = idx[k]
                before = b0 - 1
                after = b1 + 1
                if is_full_circle:
                    before = (before + n_beams) % n_beams
                    after = after % n_beams
                occluded[0, n_seg] = not (
                    0 <= before < n_beams and _clear(ranges[before], valid[before], ranges[b0])
                )
                occluded[1, n_seg] = not (
                    0 <= after < n_beams and _clear(ranges[after], valid[after], ranges[b1])
                )
                n_seg += 1
        start = step + 1
    return out_beam[:n_out], out_xy[:, :n_out], offsets[: n_seg + 1], occluded[:, :n_seg]
