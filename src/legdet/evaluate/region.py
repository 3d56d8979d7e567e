"""The part of the laser's view that is scored: a sector of bearings and a band of ranges.

A benchmark often annotates only part of what the laser sees (Leigh et al. 2015 score the sector
from -80 to 12 degrees); detections and people outside it are then neither hits nor false alarms.
:func:`keep_in_region` drops, from predictions and ground truth alike, every position whose
bearing ``atan2(y, x)`` (laser frame, REP 103: 0 straight ahead, counter-clockwise positive) or
whose distance from the laser lies outside the region, bounds included in it. Every scan stays
listed, so a scan left with nobody in it still counts its remaining detections as false positives.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from legdet.errors import ConfigError
from legdet.results.positions import ScanPositions

__all__ = ["Region", "keep_in_region"]


@dataclass(frozen=True)
class Region:
    """A sector of bearings and a band of ranges in the laser frame.

    Raises ConfigError on bounds out of order or out of range.

    Attributes:
        bearing_rad: Smallest and largest bearing (rad), ``-pi <= low < high <= pi``; None
            for every bearing.
        range_m: Smallest and largest distance from the laser (m), ``0 <= low < high``; None
            for every distance.
    """

    bearing_rad: tuple[float, float] | None = None
    range_m: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        if self.bearing_rad is not None:
            low, high = self.bearing_rad
            if not -math.pi - 1e-12 <= low < high <= math.pi + 1e-12:
                msg = (
                    f"region: bearings {math.degrees(low):g}..{math.degrees(high):g} deg; "
                    "expected -180 <= low < high <= 180"
                )
                raise ConfigError(msg)
        if self.range_m is not None:
            low, high = self.range_m
            if not (math.isfinite(low) and 0.0 <= low < high):
                msg = f"region: ranges {low:g}..{high:g} m; expected 0 <= low < high"
                raise ConfigError(msg)

    @property
    def is_everything(self) -> bool:
        """Whether the region is the whole plane."""
        return self.bearing_rad is None and self.range_m is None

    def contains(self, xy: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Return which positions lie in the region, bounds included.

        Args:
            xy: Positions in the laser frame (m), shape (n, 2).

        Returns:
            Shape (n,).
        """
        points = np.asarray(xy, np.float64).reshape(-1, 2)
        inside = np.ones(points.shape[0], bool)
        if self.bearing_rad is not None:
            bearing = np.arctan2(points[:, 1], points[:, 0])
            inside &= (bearing >= self.bearing_rad[0]) & (bearing <= self.bearing_rad[1])
        if self.range_m is not None:
            distance = np.hypot(points[:, 0], points[:, 1])
            inside &= (distance >= self.range_m[0]) & (distance <= self.range_m[1])
        return inside


def keep_in_region(positions: ScanPositions, region: Region) -> ScanPositions:
    """Drop the positions outside a region; every scan stays listed.

    Args:
        positions: Predictions or ground truth in the laser frame.
        region: The scored region.

    Returns:
        The positions inside, with the same scans.
    """
    if region.is_everything:
        return positions
    return positions.keep(region.contains(positions.xy))
