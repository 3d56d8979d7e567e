"""A part of the laser's view: a sector of bearings and a band of ranges, and scans cut to it.

One region serves two ends. Evaluation scores only what lies inside it
(:func:`legdet.evaluate.region.keep_in_region`), and detection can be told to look only inside
it (:func:`crop_scan`, the ``--fov`` and ``--range`` options of ``legdet detect`` and
``legdet track``). Bearings are those of the laser frame (REP 103: 0 straight ahead,
counter-clockwise positive), bounds included in the region.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from legdet.errors import ConfigError
from legdet.sensors.laser import Scan

__all__ = ["Region", "crop_scan", "region_from_text"]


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

    def beams(self, scan: Scan) -> NDArray[np.bool_]:
        """Return which beams of a scan the region keeps: bearing and range inside it.

        A beam's bearing is its angle wrapped to [-pi, pi), so 360-degree scans whose angles run
        from 0 to 2 pi are cut as well. A beam without a return is kept (it stays one).

        Args:
            scan: The scan.

        Returns:
            Shape (n_beams,).
        """
        keep = np.ones(scan.n_beams, bool)
        if self.bearing_rad is not None:
            wrapped = np.mod(scan.angles + math.pi, 2.0 * math.pi) - math.pi
            low, high = self.bearing_rad
            keep &= (wrapped >= low - 1e-9) & (wrapped <= high + 1e-9)
        if self.range_m is not None:
            r = scan.ranges.astype(np.float64)
            outside = (r < self.range_m[0]) | (r > self.range_m[1])
            keep &= ~(outside & np.isfinite(r) & (r > 0.0))
        return keep


def crop_scan(scan: Scan, region: Region) -> Scan:
    """Return the scan with every beam outside a region turned into a beam without a return.

    Such a beam is set to ``+inf`` (free space, ROS REP 117): it never becomes a point and it
    always ends a segment, so nothing outside the region is segmented, classified or reported,
    and an object cut by the region's edge keeps only its part inside. The beam count, angles,
    stamp and frame stay as they were, so the model sees the scanner it was made for.

    Args:
        scan: The scan.
        region: The part of the view to keep; the whole plane returns the scan itself.

    Returns:
        The cropped scan.
    """
    if region.is_everything:
        return scan
    keep = region.beams(scan)
    if keep.all():
        return scan
    ranges = np.where(keep, scan.ranges, np.float32(np.inf)).astype(np.float32)
    return dataclasses.replace(scan, ranges=ranges)


def _pair(text: str, name: str, example: str, unit: str) -> tuple[float, float]:
    parts = text.split(",")
    try:
        low, high = (float(p) for p in parts) if len(parts) == 2 else (math.nan, math.nan)
    except ValueError:
        low = high = math.nan
    if not (math.isfinite(low) and math.isfinite(high) and low < high):
        msg = f"{name} {text!r}: expected LOW,HIGH in {unit} with LOW < HIGH, e.g. {example}"
        raise ConfigError(msg)
    return low, high


def region_from_text(
    fov_deg: str | None, range_m: str | None, names: tuple[str, str] = ("--fov", "--range")
) -> Region:
    """Parse a field of view ``LOW,HIGH`` (degrees) and a band ``LOW,HIGH`` (metres).

    What the ``--fov`` and ``--range`` options and the ROS node's ``~fov`` and ``~range``
    parameters take; None (or an empty string) leaves that part whole.

    Args:
        fov_deg: Bearings, e.g. ``"-80,12"``.
        range_m: Distances, e.g. ``"0,8"``.
        names: The option or parameter names, for the message.

    Returns:
        The region.

    Raises:
        ConfigError: If a value is not two ordered numbers, or out of range; the message names
            the option and the value.
    """
    bearing = None if not fov_deg else _pair(fov_deg, names[0], "-80,12", "degrees")
    band = None if not range_m else _pair(range_m, names[1], "0,8", "metres")
    try:
        return Region(
            None if bearing is None else (math.radians(bearing[0]), math.radians(bearing[1])),
            band,
        )
    except ConfigError as err:
        name = names[0] if "bearings" in str(err) else names[1]
        msg = f"{name}: {err}"
        raise ConfigError(msg) from err
