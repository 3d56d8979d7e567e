"""Segmentation of scans: the public entry points over the breakpoint kernel."""

from __future__ import annotations

import math
from collections.abc import Iterable
from functools import lru_cache

import numpy as np

from legdet.config import SegmentConfig
from legdet.jit import packed
from legdet.segment.breakpoints import (
    METHOD_ADAPTIVE,
    METHOD_JUMP,
    BeamTable,
    CutSettings,
    cut_scan,
)
from legdet.segment.segments import Segments
from legdet.sensors.laser import Scan

__all__ = ["Segmenter", "cut_settings", "segment_scan", "segment_scans"]

_METHODS = {"jump": METHOD_JUMP, "adaptive": METHOD_ADAPTIVE}


@lru_cache(maxsize=64)
def _beam_table(angle_min: float, angle_increment: float, n_beams: int) -> BeamTable:
    """Cosine and sine of every beam angle and whether the beams close a full turn.

    Computed once per sensor geometry (the same test as :attr:`Scan.is_full_circle`), and kept
    as the plain tuple the kernel reads (:func:`legdet.jit.packed`).
    """
    angles = angle_min + angle_increment * np.arange(n_beams, dtype=np.float64)
    cos_table, sin_table = np.cos(angles), np.sin(angles)
    cos_table.flags.writeable = False
    sin_table.flags.writeable = False
    fov = abs(angle_increment) * n_beams
    is_full_circle = fov >= 2.0 * math.pi - 0.5 * abs(angle_increment)
    return packed(BeamTable(cos_table, sin_table, is_full_circle))


def cut_settings(config: SegmentConfig) -> CutSettings:
    """The kernel's settings for a segmentation config.

    Args:
        config: Segmentation settings.

    Returns:
        The same settings in the kernel's units (radians, three sigma).
    """
    return CutSettings(
        method=_METHODS[config.method],
        jump_m=config.jump_distance_m,
        lam=math.radians(config.adaptive_lambda_deg),
        noise3=3.0 * config.adaptive_noise_m,
        floor_m=config.adaptive_min_m,
        max_gap=config.max_gap_beams,
        min_points=config.min_points,
        max_points=config.max_points,
        range_max_m=config.range_max_m,
    )


class Segmenter:
    """Cuts scans into segments with one config, whose kernel settings it builds once.

    Args:
        config: Segmentation settings (method, thresholds, size and range limits).
    """

    def __init__(self, config: SegmentConfig) -> None:
        self.config = config
        self._settings = packed(cut_settings(config))

    def segment(self, scan: Scan) -> Segments:
        """Cut one scan into segments of neighbouring points.

        Args:
            scan: The scan.

        Returns:
            Its segments, all with ``scan_index`` 0.
        """
        ranges = scan.ranges
        beam, xy, offsets, occluded = cut_scan(
            ranges,
            scan.range_min,
            scan.range_max,
            scan.angle_increment,
            _beam_table(scan.angle_min, scan.angle_increment, ranges.size),
            self._settings,
        )
        return Segments.from_kernel(beam, xy, offsets, occluded)


def segment_scan(scan: Scan, config: SegmentConfig) -> Segments:
    """Cut one scan into segments of neighbouring points.

    For many scans with one config, a :class:`Segmenter` builds the kernel's settings once.

    Args:
        scan: The scan.
        config: Segmentation settings (method, thresholds, size and range limits).

    Returns:
        Its segments, all with ``scan_index`` 0.
    """
    return Segmenter(config).segment(scan)


def segment_scans(scans: Iterable[Scan], config: SegmentConfig) -> Segments:
    """Cut a batch of scans into segments, concatenated in scan order.

    Args:
        scans: The scans; they may come from different sensors.
        config: Segmentation settings.

    Returns:
        All segments; ``scan_index`` says which scan (0-based, in input order) each belongs to.
    """
    segmenter = Segmenter(config)
    parts = [segmenter.segment(scan) for scan in scans]
    return Segments.concatenate(parts, list(range(len(parts))))
