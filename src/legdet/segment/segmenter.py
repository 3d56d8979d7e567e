"""Segmentation of scans: the public entry points over the breakpoint kernel."""

from __future__ import annotations

import math
from collections.abc import Iterable
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from legdet.config import SegmentConfig
from legdet.segment.breakpoints import METHOD_ADAPTIVE, METHOD_JUMP, cut_scan
from legdet.segment.segments import Segments
from legdet.sensors.laser import Scan

__all__ = ["segment_scan", "segment_scans"]

_METHODS = {"jump": METHOD_JUMP, "adaptive": METHOD_ADAPTIVE}


@lru_cache(maxsize=64)
def _beam_directions(
    angle_min: float, angle_increment: float, n_beams: int
) -> tuple[NDArray[np.float64], NDArray[np.float64], bool]:
    """Cosine and sine of every beam angle and whether the beams close a full turn.

    Computed once per sensor geometry (the same test as :attr:`Scan.is_full_circle`).
    """
    angles = angle_min + angle_increment * np.arange(n_beams, dtype=np.float64)
    cos_table, sin_table = np.cos(angles), np.sin(angles)
    cos_table.flags.writeable = False
    sin_table.flags.writeable = False
    fov = abs(angle_increment) * n_beams
    return cos_table, sin_table, fov >= 2.0 * math.pi - 0.5 * abs(angle_increment)


_KernelSettings = tuple[int, float, float, float, float, int, int, int]
_SETTINGS: dict[int, tuple[SegmentConfig, _KernelSettings]] = {}
_MAX_SETTINGS = 64


def _kernel_settings(config: SegmentConfig) -> _KernelSettings:
    """The kernel's arguments for a segmentation config, in its order (from method to sizes).

    Cached by the config object itself (a config is frozen): hashing and comparing a pydantic
    model would cost more than cutting a scan. The cache holds the config, so its id stays its.
    """
    entry = _SETTINGS.get(id(config))
    if entry is None or entry[0] is not config:
        if len(_SETTINGS) >= _MAX_SETTINGS:
            _SETTINGS.clear()
        settings = (
            _METHODS[config.method],
            config.jump_distance_m,
            math.radians(config.adaptive_lambda_deg),
            3.0 * config.adaptive_noise_m,
            config.adaptive_min_m,
            config.max_gap_beams,
            config.min_points,
            config.max_points,
        )
        entry = _SETTINGS[id(config)] = (config, settings)
    return entry[1]


def segment_scan(scan: Scan, config: SegmentConfig) -> Segments:
    """Cut one scan into segments of neighbouring points.

    Args:
        scan: The scan.
        config: Segmentation settings (method, thresholds, size and range limits; without a
            ``range_max_m``, the scan's ``range_max`` is the range limit).

    Returns:
        Its segments, all with ``scan_index`` 0.
    """
    ranges = scan.ranges
    cos_table, sin_table, is_full_circle = _beam_directions(
        scan.angle_min, scan.angle_increment, ranges.size
    )
    beam, xy, offsets, occluded = cut_scan(
        ranges,
        cos_table,
        sin_table,
        scan.range_min,
        scan.range_max,
        scan.angle_increment,
        is_full_circle,
        *_kernel_settings(config),
        scan.range_max if config.range_max_m is None else config.range_max_m,
    )
    return Segments.from_kernel(beam, xy, offsets, occluded)


def segment_scans(scans: Iterable[Scan], config: SegmentConfig) -> Segments:
    """Cut a batch of scans into segments, concatenated in scan order.

    Args:
        scans: The scans; they may come from different sensors.
        config: Segmentation settings.

    Returns:
        All segments; ``scan_index`` says which scan (0-based, in input order) each belongs to.
    """
    parts = [segment_scan(scan, config) for scan in scans]
    return Segments.concatenate(parts, list(range(len(parts))))
