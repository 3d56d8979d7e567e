"""Point clouds of a planar scanner (``sensor_msgs/PointCloud2``, ``.ply``, ``.pcd``) as Scans.

A planar lidar recorded as a point cloud is turned back into its beam grid
(:func:`scan_from_points`): each point's beam is its angle ``atan2(y, x)`` on a grid of a fixed
step from ``angle_min`` (both from :class:`~legdet.config.PointCloudConfig` where set, else
inferred from the points), its range ``hypot(x, y)``. Nothing is ever wrapped round or moved to
the nearest beam silently: a point off the grid by more than a quarter step, outside the
configured field of view, or sharing a beam with another point is an error naming the source,
the count and the worst value. A beam without a point is a no-return beam (REP 117) of the kind
``missing_beam`` says: ``unknown`` (NaN) by default, ``free`` (+inf) for a driver that drops beams
that saw nothing. The cloud must be planar: every point within ``planar_tolerance_m`` of the plane
at the points' median height (a cloud in the laser's own frame, or one shifted up to the robot's
base), else an error names how far off it is.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from legdet.config import PointCloudConfig
from legdet.errors import DataFileError
from legdet.sensors.laser import Scan

__all__ = [
    "POINTCLOUD2",
    "points_from_pointcloud2",
    "scan_from_points",
    "scan_points_xyz",
]

POINTCLOUD2 = "sensor_msgs/msg/PointCloud2"
"""Type name of a point cloud message (rosbags uses the ROS 2 form for ROS 1 bags too)."""

# sensor_msgs/PointField datatypes and their numpy kinds.
_FIELD_TYPES = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}
# A point counts as off the grid when its angle is this many steps from the nearest beam.
_OFF_GRID_STEPS = 0.25


def _infer_step(angles: NDArray[np.float64], where: str) -> float:
    """Infer the beam step (rad) from sorted point angles: the typical gap between neighbours."""
    gaps = np.diff(angles)
    gaps = gaps[gaps > 1e-9]
    if gaps.size == 0:
        msg = (
            f"{where}: {angles.size} points at one angle; the beam step cannot be inferred "
            "(set pointcloud.angle_increment_deg)"
        )
        raise DataFileError(msg)
    first = float(np.median(gaps))
    single = gaps[gaps < 1.5 * first]
    return float(np.median(single))


def scan_from_points(
    xyz: NDArray[np.float64],
    config: PointCloudConfig,
    *,
    stamp: float,
    frame_id: str,
    where: str,
    intensities: NDArray[np.float64] | None = None,
) -> Scan:
    """Build the beam grid of a planar scanner from its points.

    Args:
        xyz: Points in the laser frame (m), shape (n, 3); rows with a NaN or inf coordinate are
            beams without a return and are left out.
        config: The grid and the planarity tolerance.
        stamp: The scan's time (s).
        frame_id: The laser frame.
        where: The source (file, topic, message), for error messages.
        intensities: Intensity per point, shape (n,), or None.

    Returns:
        The scan, one beam per grid angle.

    Raises:
        DataFileError: If the cloud is empty, not planar, or its points do not fit one grid.
    """
    xyz = np.asarray(xyz, np.float64).reshape(-1, 3)
    valid = np.isfinite(xyz).all(axis=1)
    points = xyz[valid]
    fixed = None not in (config.angle_min_deg, config.angle_max_deg, config.angle_increment_deg)
    if points.shape[0] == 0 and not fixed:
        msg = (
            f"{where}: no finite point in the cloud ({xyz.shape[0]} points); its beam grid "
            "cannot be inferred (set pointcloud.angle_min_deg, angle_max_deg and "
            "angle_increment_deg)"
        )
        raise DataFileError(msg)
    if points.shape[0] == 0:
        points = np.zeros((0, 3))
    if points.shape[0]:
        _check_planar(points[:, 2], config.planar_tolerance_m, where)
    angles = np.arctan2(points[:, 1], points[:, 0])
    ranges = np.hypot(points[:, 0], points[:, 1])
    order = np.argsort(angles, kind="stable")
    step = (
        math.radians(config.angle_increment_deg)
        if config.angle_increment_deg is not None
        else _infer_step(angles[order], where)
    )
    first = (
        math.radians(config.angle_min_deg)
        if config.angle_min_deg is not None
        else float(angles[order[0]])
    )
    last = (
        math.radians(config.angle_max_deg)
        if config.angle_max_deg is not None
        else float(angles[order[-1]])
    )
    n_beams = round((last - first) / step) + 1
    position = (angles - first) / step
    beam = np.rint(position).astype(np.int64)
    if points.shape[0]:
        _check_grid(angles, position, beam, n_beams, step, first, where)
    grid = np.full(n_beams, np.nan if config.missing_beam == "unknown" else np.inf, np.float32)
    grid[beam] = ranges
    values = None
    if intensities is not None:
        values = np.zeros(n_beams, np.float32)
        values[beam] = np.asarray(intensities, np.float64).reshape(-1)[valid]
    farthest = float(ranges.max()) if ranges.size else config.range_min_m + 1.0
    range_max = config.range_max_m if config.range_max_m is not None else farthest
    return Scan(
        ranges=grid,
        angle_min=first,
        angle_increment=step,
        range_min=config.range_min_m,
        range_max=max(range_max, config.range_min_m + 1e-6),
        stamp=stamp,
        frame_id=frame_id,
        intensities=np.zeros(0, np.float32) if values is None else values,
    )


def _check_planar(z: NDArray[np.float64], tolerance_m: float, where: str) -> None:
    height = float(np.median(z))
    off = np.abs(z - height) > tolerance_m
    if off.any():
        msg = (
            f"{where}: not a planar scan: {int(off.sum())} of {z.size} points lie more than "
            f"{tolerance_m:g} m off the plane z = {height:.3f} m (z from {z.min():.3f} to "
            f"{z.max():.3f} m); expected a planar scanner's points in its own frame "
            "(pointcloud.planar_tolerance_m)"
        )
        raise DataFileError(msg)


def _check_grid(
    angles: NDArray[np.float64],
    position: NDArray[np.float64],
    beam: NDArray[np.int64],
    n_beams: int,
    step: float,
    first: float,
    where: str,
) -> None:
    """Refuse points outside the grid, off it, or two in one beam (never wrap or snap)."""
    grid = f"grid {math.degrees(first):.3f} deg + k x {math.degrees(step):.4f} deg, {n_beams} beams"
    if n_beams < 1 or n_beams * step > 2.0 * math.pi + 1.5 * step:
        msg = f"{where}: the {grid} covers more than one turn; check pointcloud.angle_*_deg"
        raise DataFileError(msg)
    outside = (beam < 0) | (beam >= n_beams)
    if outside.any():
        worst = float(np.degrees(angles[outside][np.argmax(np.abs(position[outside]))]))
        msg = (
            f"{where}: {int(outside.sum())} of {angles.size} points lie outside the {grid} "
            f"(e.g. at {worst:.3f} deg); widen pointcloud.angle_min_deg / angle_max_deg"
        )
        raise DataFileError(msg)
    off = np.abs(position - beam)
    if off.max() > _OFF_GRID_STEPS:
        k = int(np.argmax(off))
        msg = (
            f"{where}: {int((off > _OFF_GRID_STEPS).sum())} of {angles.size} points are off the "
            f"{grid} by more than a quarter step (worst {math.degrees(float(angles[k])):.4f} "
            f"deg, {off[k]:.2f} steps); set pointcloud.angle_increment_deg to the scanner's step"
        )
        raise DataFileError(msg)
    counts = np.bincount(beam, minlength=n_beams)
    if counts.max() > 1:
        k = int(np.argmax(counts))
        msg = (
            f"{where}: {int((counts > 1).sum())} beams of the {grid} hold more than one point "
            f"(beam {k}: {int(counts[k])} points); expected one return per beam"
        )
        raise DataFileError(msg)


def scan_points_xyz(scan: Scan, height_m: float = 0.0) -> NDArray[np.float64]:
    """Return the points of a scan's beams with a return, at a height (m), shape (n, 3)."""
    x, y = scan.points()
    return np.column_stack([x, y, np.full(x.size, height_m)])


def points_from_pointcloud2(
    message: Any,  # noqa: ANN401 - a rosbags PointCloud2 dataclass
    where: str,
) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    """Decode the x, y, z (and intensity, where present) fields of a PointCloud2 message.

    Args:
        message: The deserialized message.
        where: File, topic and message index, for error messages.

    Returns:
        The points (m), shape (height x width, 3), and their intensities or None.

    Raises:
        DataFileError: If a coordinate field is missing or of an unknown type, or the data does
            not hold ``height x width`` points of ``point_step`` bytes.
    """
    fields = {str(f.name): f for f in message.fields}
    order = ">" if message.is_bigendian else "<"
    n_points = int(message.height) * int(message.width)
    step, row_step = int(message.point_step), int(message.row_step)
    data = np.asarray(message.data, np.uint8).reshape(-1)
    width = int(message.width)
    if step <= 0 or row_step < width * step or data.size < int(message.height) * row_step:
        msg = (
            f"{where}: PointCloud2 {message.width}x{message.height} with point_step {step} and "
            f"row_step {row_step} does not fit its {data.size} bytes of data"
        )
        raise DataFileError(msg)
    rows = data[: int(message.height) * row_step].reshape(int(message.height), row_step)
    packed = np.ascontiguousarray(rows[:, : width * step]).reshape(n_points, step)

    def column(name: str) -> NDArray[np.float64]:
        field = fields[name]
        kind = _FIELD_TYPES.get(int(field.datatype))
        offset = int(field.offset)
        if kind is None or offset + int(kind[1]) > step:
            msg = (
                f"{where}: PointCloud2 field {name!r} has datatype {field.datatype} at offset "
                f"{offset} in points of {step} bytes; expected a number inside the point"
            )
            raise DataFileError(msg)
        raw = np.ascontiguousarray(packed[:, offset : offset + int(kind[1])])
        return raw.view(order + kind).reshape(-1).astype(np.float64)

    missing = [name for name in ("x", "y", "z") if name not in fields]
    if missing:
        msg = (
            f"{where}: PointCloud2 has no field {missing[0]!r}; fields: "
            f"{', '.join(sorted(fields)) or 'none'}"
        )
        raise DataFileError(msg)
    xyz = np.column_stack([column("x"), column("y"), column("z")])
    intensities = column("intensity") if "intensity" in fields else None
    return xyz, intensities
