"""The part of the laser's view that is scored: a sector of bearings and a band of ranges.

A benchmark often annotates only part of what the laser sees (Leigh et al. 2015 score the sector
from -80 to 12 degrees); detections and people outside it are then neither hits nor false alarms.
:func:`keep_in_region` drops, from predictions and ground truth alike, every position whose
bearing ``atan2(y, x)`` (laser frame, REP 103: 0 straight ahead, counter-clockwise positive) or
whose distance from the laser lies outside the region (:class:`legdet.sensors.region.Region`),
bounds included in it. Every scan stays listed, so a scan left with nobody in it still counts its
remaining detections as false positives.
"""

from __future__ import annotations

from legdet.results.positions import ScanPositions
from legdet.sensors.region import Region

__all__ = ["Region", "keep_in_region"]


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
