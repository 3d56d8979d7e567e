"""The ``Scan`` type (one sweep of a 2D laser) and sensor presets.

Conventions follow ROS: REP 103 frames (x forward, y left, angles counter-clockwise) and REP 117 for
beams without a return. A beam is a *no return* when its range is NaN, +/-inf, zero, below
``range_min`` or above ``range_max``; such a beam never becomes a point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from legdet.errors import ScanError

__all__ = ["SENSORS", "Scan", "SensorSpec", "sensor"]

# A scan may cover at most one full turn; this slack absorbs float32 rounding of angle fields.
_TURN_SLACK = 1e-4


_NO_INTENSITIES = np.zeros(0, dtype=np.float32)
_NO_INTENSITIES.setflags(write=False)


def _checked_fields(
    ranges: ArrayLike,
    angle_min: float,
    angle_increment: float,
    range_min: float,
    range_max: float,
    stamp: float,
    time_increment: float,
    frame_id: str,
    intensities: ArrayLike,
) -> dict[str, Any]:
    """Check the fields of a :class:`Scan` and return them converted (arrays copied, read-only).

    It runs once per scan read from a bag, so it is written for a low fixed cost: one copy per
    array, each float converted once.

    Raises:
        ScanError: If a field is invalid.
    """
    values = np.array(ranges, dtype=np.float32)
    if values.ndim != 1:
        msg = f"scan ranges must be 1-D, got shape {values.shape}"
        raise ScanError(msg)
    n_beams = values.size
    if n_beams == 0:
        msg = "scan has no beams (ranges is empty)"
        raise ScanError(msg)
    floats = tuple(map(float, (angle_min, angle_increment, range_min, range_max, stamp)))
    if not all(map(math.isfinite, floats)):
        names = ("angle_min", "angle_increment", "range_min", "range_max", "stamp")
        name, value = next(
            (n, v) for n, v in zip(names, floats, strict=True) if not math.isfinite(v)
        )
        msg = f"scan field {name} must be finite, got {value}"
        raise ScanError(msg)
    angle_min, angle_increment, range_min, range_max, stamp = floats
    if angle_increment == 0.0:
        msg = "scan angle_increment is 0; expected a non-zero angle between beams in radians"
        raise ScanError(msg)
    step = abs(angle_increment)
    if step * n_beams > 2.0 * math.pi * (1.0 + _TURN_SLACK) + step:
        msg = (
            f"scan covers more than one turn: {n_beams} beams x "
            f"{angle_increment:.6g} rad = {n_beams * angle_increment:.6g} rad"
        )
        raise ScanError(msg)
    if range_min < 0.0 or range_max <= range_min:
        msg = (
            f"scan range limits must satisfy 0 <= range_min < range_max, got "
            f"range_min={range_min}, range_max={range_max}"
        )
        raise ScanError(msg)
    time_increment = float(time_increment)
    if not math.isfinite(time_increment):
        msg = f"scan field time_increment must be finite, got {time_increment}"
        raise ScanError(msg)
    beam_intensities = np.asarray(intensities, dtype=np.float32)
    if beam_intensities.size == 0:
        beam_intensities = _NO_INTENSITIES
    else:
        beam_intensities = np.array(beam_intensities.reshape(-1))
        if beam_intensities.size != n_beams:
            msg = (
                f"scan intensities has {beam_intensities.size} values but ranges has "
                f"{n_beams}; expected the same length or none"
            )
            raise ScanError(msg)
        beam_intensities.setflags(write=False)
    values.setflags(write=False)
    return {
        "ranges": values,
        "angle_min": angle_min,
        "angle_increment": angle_increment,
        "range_min": range_min,
        "range_max": range_max,
        "stamp": stamp,
        "time_increment": time_increment,
        "frame_id": str(frame_id),
        "intensities": beam_intensities,
    }


@dataclass(frozen=True)
class Scan:
    """One sweep of a 2D laser range finder.

    Attributes:
        ranges: Range of each beam in metres, shape (n_beams,), float32, read-only.
        angle_min: Angle of the first beam in radians (REP 103: counter-clockwise from x).
        angle_increment: Angle between consecutive beams in radians; non-zero, may be negative.
        range_min: Smallest valid range in metres.
        range_max: Largest valid range in metres.
        stamp: Time of the first beam in seconds.
        time_increment: Time between consecutive beams in seconds (0 when unknown).
        frame_id: Name of the laser frame.
        intensities: Optional intensity per beam, same shape as ``ranges``, or empty.
    """

    ranges: NDArray[np.float32]
    angle_min: float
    angle_increment: float
    range_min: float
    range_max: float
    stamp: float = 0.0
    time_increment: float = 0.0
    frame_id: str = "laser"
    intensities: NDArray[np.float32] = field(default_factory=lambda: _NO_INTENSITIES)

    def __post_init__(self) -> None:
        self.__dict__.update(  # a frozen dataclass's fields, checked and set once
            _checked_fields(
                self.ranges,
                self.angle_min,
                self.angle_increment,
                self.range_min,
                self.range_max,
                self.stamp,
                self.time_increment,
                self.frame_id,
                self.intensities,
            )
        )

    @classmethod
    def from_ros(
        cls,
        ranges: ArrayLike,
        *,
        angle_min: float,
        angle_max: float,
        angle_increment: float,
        range_min: float,
        range_max: float,
        stamp: float = 0.0,
        time_increment: float = 0.0,
        frame_id: str = "laser",
        intensities: ArrayLike | None = None,
        where: str = "scan",
    ) -> Scan:
        """Build a scan from the fields of a ``sensor_msgs/LaserScan`` message.

        Checks what the message states twice: the number of beams against
        ``(angle_max - angle_min) / angle_increment + 1``, and the sign of the increment against the
        direction from ``angle_min`` to ``angle_max``.

        Args:
            ranges: Range per beam in metres, shape (n_beams,).
            angle_min: Angle of the first beam in radians.
            angle_max: Angle of the last beam in radians.
            angle_increment: Angle between beams in radians.
            range_min: Smallest valid range in metres.
            range_max: Largest valid range in metres.
            stamp: Time of the first beam in seconds.
            time_increment: Time between beams in seconds.
            frame_id: Laser frame name.
            intensities: Intensity per beam, or None or empty.
            where: Where the message came from, for error messages (file and topic).

        Returns:
            The validated scan.

        Raises:
            ScanError: If the fields contradict each other.
        """
        values = np.asarray(ranges, dtype=np.float32).reshape(-1)
        if not (math.isfinite(angle_min) and math.isfinite(angle_max)):
            msg = f"{where}: angle_min={angle_min}, angle_max={angle_max}; expected finite angles"
            raise ScanError(msg)
        if angle_increment == 0.0 or not math.isfinite(angle_increment):
            msg = f"{where}: angle_increment={angle_increment}; expected a non-zero finite angle"
            raise ScanError(msg)
        span = angle_max - angle_min
        if span != 0.0 and math.copysign(1.0, span) != math.copysign(1.0, angle_increment):
            msg = (
                f"{where}: angle_increment={angle_increment:.6g} has the wrong sign for "
                f"angle_min={angle_min:.6g} -> angle_max={angle_max:.6g}"
            )
            raise ScanError(msg)
        expected = round(span / angle_increment) + 1
        # Drivers differ by one beam in how they state angle_max; more is a broken message.
        if abs(values.size - expected) > 1:
            msg = (
                f"{where}: ranges has {values.size} beams but angle_min..angle_max at "
                f"angle_increment implies {expected}"
            )
            raise ScanError(msg)
        try:
            fields = _checked_fields(
                values,
                angle_min,
                angle_increment,
                range_min,
                range_max,
                stamp,
                time_increment,
                frame_id,
                _NO_INTENSITIES if intensities is None else intensities,
            )
        except ScanError as err:
            msg = f"{where}: {err}"
            raise ScanError(msg) from err
        # The fields are checked: set them without the dataclass __init__ checking them again.
        scan = object.__new__(cls)
        scan.__dict__.update(fields)
        return scan

    @classmethod
    def from_message(
        cls,
        message: Any,  # noqa: ANN401 - any LaserScan message type
        *,
        stamp: float,
        where: str = "scan",
    ) -> Scan:
        """Build a scan from a ``sensor_msgs/LaserScan`` message (rosbags, rospy or rclpy).

        Args:
            message: The message; ranges and intensities may be tuples, lists or arrays.
            stamp: The scan's time (s); the caller reads it from the header (whose time type
                differs between ROS 1 and ROS 2) or from the bag.
            where: Where it came from, for error messages.

        Returns:
            The scan, in the header's frame.

        Raises:
            ScanError: As :meth:`from_ros`.
        """
        return cls.from_ros(
            np.asarray(message.ranges, dtype=np.float32),
            angle_min=float(message.angle_min),
            angle_max=float(message.angle_max),
            angle_increment=float(message.angle_increment),
            range_min=float(message.range_min),
            range_max=float(message.range_max),
            stamp=stamp,
            time_increment=float(message.time_increment),
            frame_id=str(message.header.frame_id),
            intensities=np.asarray(message.intensities, dtype=np.float32),
            where=where,
        )

    @property
    def n_beams(self) -> int:
        """Number of beams."""
        return int(self.ranges.size)

    @property
    def angle_max(self) -> float:
        """Angle of the last beam in radians."""
        return self.angle_min + (self.n_beams - 1) * self.angle_increment

    @property
    def fov(self) -> float:
        """Angle covered by the beams in radians (beam count times the increment)."""
        return abs(self.angle_increment) * self.n_beams

    @property
    def is_full_circle(self) -> bool:
        """True when the beams cover a full turn, so the last beam neighbours the first."""
        return self.fov >= 2.0 * math.pi - 0.5 * abs(self.angle_increment)

    @property
    def angles(self) -> NDArray[np.float64]:
        """Angle of each beam in radians, shape (n_beams,)."""
        return self.angle_min + self.angle_increment * np.arange(self.n_beams, dtype=np.float64)

    @property
    def is_return(self) -> NDArray[np.bool_]:
        """Mask of beams with a valid return (REP 117), shape (n_beams,)."""
        return has_return(self.ranges, self.range_min, self.range_max)

    def decimated(self, factor: int) -> Scan:
        """The scan a coarser scanner would have made: every ``factor``-th beam of this one.

        The beams kept are measured exactly as here (ranges, intensities); the angle step and the
        time between beams grow ``factor`` times. Real scans of a fine scanner decimated this
        way stand in for a coarser scanner's (``legdet bench real``'s coarser resolutions).

        Args:
            factor: Keep beams 0, factor, 2 factor, ...; 1 returns the scan itself.

        Returns:
            The decimated scan.

        Raises:
            ScanError: If ``factor`` is not a positive integer.
        """
        if isinstance(factor, bool) or not isinstance(factor, int) or factor < 1:
            msg = f"scan: decimation factor must be a positive integer, got {factor!r}"
            raise ScanError(msg)
        if factor == 1:
            return self
        return replace(
            self,
            ranges=np.ascontiguousarray(self.ranges[::factor]),
            angle_increment=self.angle_increment * factor,
            time_increment=self.time_increment * factor,
            intensities=np.ascontiguousarray(self.intensities[::factor]),
        )

    def points(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Cartesian points of the beams with a return, in the laser frame (metres).

        Returns:
            x and y, each of shape (n_returns,), in beam order.
        """
        mask = self.is_return
        r = self.ranges[mask].astype(np.float64)
        a = self.angles[mask]
        return r * np.cos(a), r * np.sin(a)


def has_return(
    ranges: NDArray[np.float32], range_min: float, range_max: float
) -> NDArray[np.bool_]:
    """Mask of beams with a valid return under REP 117.

    Args:
        ranges: Ranges in metres, any shape.
        range_min: Smallest valid range in metres; zero ranges are no return even when it is 0.
        range_max: Largest valid range in metres.

    Returns:
        Boolean mask of the same shape: finite, positive and within [range_min, range_max].
    """
    r = np.asarray(ranges, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        return np.isfinite(r) & (r > 0.0) & (r >= range_min) & (r <= range_max)


@dataclass(frozen=True)
class SensorSpec:
    """A laser scanner model: geometry of its beams and its datasheet noise.

    Attributes:
        name: Preset name.
        description: Maker, model and where the figures come from.
        angle_min: Angle of the first beam in radians.
        angle_increment: Angle between beams in radians.
        n_beams: Number of beams.
        range_min: Smallest valid range in metres.
        range_max: Largest valid range in metres.
        scan_time: Time of one sweep in seconds.
        range_noise_m: One-sigma range noise in metres, from the datasheet.
    """

    name: str
    description: str
    angle_min: float
    angle_increment: float
    n_beams: int
    range_min: float
    range_max: float
    scan_time: float
    range_noise_m: float

    @property
    def fov_deg(self) -> float:
        """Field of view in degrees (beam count times the increment)."""
        return math.degrees(abs(self.angle_increment) * self.n_beams)

    @property
    def time_increment(self) -> float:
        """Time between two beams in seconds, for a sweep of the full turn in ``scan_time``."""
        return self.scan_time * abs(self.angle_increment) / (2.0 * math.pi)

    def make_scan(self, ranges: ArrayLike, stamp: float = 0.0, frame_id: str = "laser") -> Scan:
        """Wrap ranges measured by this sensor into a :class:`Scan`.

        Args:
            ranges: Range per beam in metres, shape (n_beams,).
            stamp: Time of the first beam in seconds.
            frame_id: Laser frame name.

        Returns:
            The scan.

        Raises:
            ScanError: If the number of ranges is not ``n_beams``.
        """
        values = np.asarray(ranges, dtype=np.float32).reshape(-1)
        if values.size != self.n_beams:
            msg = f"sensor {self.name} has {self.n_beams} beams, got {values.size} ranges"
            raise ScanError(msg)
        return Scan(
            ranges=values,
            angle_min=self.angle_min,
            angle_increment=self.angle_increment,
            range_min=self.range_min,
            range_max=self.range_max,
            stamp=stamp,
            time_increment=self.time_increment,
            frame_id=frame_id,
        )


SENSORS: dict[str, SensorSpec] = {
    spec.name: spec
    for spec in (
        SensorSpec(
            name="sick_lms200",
            description=(
                "SICK LMS200: 180 deg at 0.5 deg (361 beams), 0-8 m (mm mode); datasheet: "
                "statistical error 5 mm (1 sigma) up to 8 m; mirror turns at 75 Hz"
            ),
            angle_min=-math.pi / 2.0,
            angle_increment=math.radians(0.5),
            n_beams=361,
            range_min=0.0,
            range_max=8.0,
            scan_time=1.0 / 75.0,
            range_noise_m=0.005,
        ),
        SensorSpec(
            name="hokuyo_utm30lx",
            description=(
                "Hokuyo UTM-30LX: 270 deg at 0.25 deg (1081 beams), 0.1-30 m, 40 Hz; datasheet: "
                "repeated accuracy sigma < 10 mm up to 10 m"
            ),
            angle_min=-math.radians(135.0),
            angle_increment=math.radians(0.25),
            n_beams=1081,
            range_min=0.1,
            range_max=30.0,
            scan_time=0.025,
            range_noise_m=0.01,
        ),
        SensorSpec(
            name="rplidar_a2",
            description=(
                "Slamtec RPLIDAR A2M8: 360 deg at 0.9 deg (400 beams), 0.15-12 m, 10 Hz; "
                "datasheet: "
                "accuracy 1% of range below 3 m (sigma taken as 10 mm)"
            ),
            angle_min=-math.pi,
            angle_increment=math.radians(0.9),
            n_beams=400,
            range_min=0.15,
            range_max=12.0,
            scan_time=0.1,
            range_noise_m=0.01,
        ),
        SensorSpec(
            name="leg_tracker",
            description=(
                "the scanner of the angusleigh/leg_tracker bags: 270 deg at 0.3516 deg (768 "
                "beams), 0.03-11 m, 7.5 Hz, near shin height (sigma taken as 10 mm)"
            ),
            angle_min=-math.radians(135.0),
            angle_increment=math.radians(270.0 / 768.0),
            n_beams=768,
            range_min=0.03,
            range_max=11.0,
            scan_time=0.133,
            range_noise_m=0.01,
        ),
        SensorSpec(
            name="rplidar_a1",
            description=(
                "Slamtec RPLIDAR A1 class (cheap 360-degree lidar): 360 deg at 1 deg (360 beams), "
                "0.15-12 m, 5.5 Hz; datasheet: accuracy 1% of range below 3 m (sigma 15 mm)"
            ),
            angle_min=-math.pi,
            angle_increment=math.radians(1.0),
            n_beams=360,
            range_min=0.15,
            range_max=12.0,
            scan_time=1.0 / 5.5,
            range_noise_m=0.015,
        ),
    )
}


def sensor(name: str) -> SensorSpec:
    """Look up a sensor preset by name.

    Args:
        name: One of the keys of :data:`SENSORS`.

    Returns:
        The preset.

    Raises:
        ScanError: If there is no such preset (the message lists the presets).
    """
    try:
        return SENSORS[name]
    except KeyError:
        msg = f"no sensor preset {name!r}; presets: {', '.join(sorted(SENSORS))}"
        raise ScanError(msg) from None
