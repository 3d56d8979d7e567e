"""A picture of one simulated scan: its points, its segments coloured by their true label, the legs.

The scan is segmented with the configured segmenter and each segment labelled from the per-beam
ground truth (:func:`legdet.sim.labels.label_segments`), so the picture shows what training sees.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from numpy.typing import NDArray

from legdet.config import Config
from legdet.errors import ScanError
from legdet.plot.map import add_legs, add_sensor, add_world, new_figure, save_png
from legdet.scan import Scan
from legdet.segment import Segments, segment_scan
from legdet.sim.labels import label_segments
from legdet.sim.recording import Recording

__all__ = ["LABEL_STYLES", "draw_scan"]

SCAN_SIZE_IN = (10.0, 8.0)
"""Width and height of a scan picture (inches)."""

LABEL_STYLES: dict[int, tuple[str, str]] = {
    1: ("tab:red", "leg"),
    0: ("tab:blue", "not a leg"),
    -1: ("tab:orange", "ambiguous"),
}
"""Colour and name of each segment label (1 leg, 0 not a leg, -1 ambiguous)."""

_FREE_COLOUR = "0.72"  # points in no kept segment
_RAY_COLOUR = "0.80"  # unknown (NaN) beams
_MARGIN_M = 0.5


def _rotate(
    x: NDArray[np.float64], y: NDArray[np.float64], yaw: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    c, s = math.cos(yaw), math.sin(yaw)
    return c * x - s * y, s * x + c * y


def _to_frame(
    xy: NDArray[np.float64], pose: NDArray[np.float64], *, world_frame: bool
) -> NDArray[np.float64]:
    """Leg positions (n, 2) from the world to the drawing frame (the laser's, unless world)."""
    if world_frame:
        return xy
    x, y = _rotate(xy[:, 0] - pose[0], xy[:, 1] - pose[1], -float(pose[2]))
    return np.column_stack([x, y])


def _from_laser(
    x: NDArray[np.float64], y: NDArray[np.float64], pose: NDArray[np.float64], *, world_frame: bool
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Points from the laser frame to the drawing frame (the world's, if asked)."""
    if not world_frame:
        return x, y
    wx, wy = _rotate(x, y, float(pose[2]))
    return wx + pose[0], wy + pose[1]


def _segment_paths(
    segments: Segments, x: NDArray[np.float64], y: NDArray[np.float64], picked: NDArray[np.bool_]
) -> list[NDArray[np.float64]]:
    """Polylines (k, 2) through the points of the picked segments."""
    cuts = segments.offsets[1:-1]
    parts = np.split(np.column_stack([x, y]), cuts)
    return [p for p, keep in zip(parts, picked, strict=True) if keep]


def _draw_segments(
    ax: Axes,
    segments: Segments,
    labels: NDArray[np.int8],
    x: NDArray[np.float64],
    y: NDArray[np.float64],
) -> list[Line2D]:
    """Draw each segment's points, joined, in the colour of its label; return legend handles."""
    point_label = np.repeat(labels, segments.sizes)
    handles: list[Line2D] = []
    for label, (colour, name) in LABEL_STYLES.items():
        picked = labels == label
        n = int(picked.sum())
        if n:
            ax.add_collection(
                LineCollection(
                    _segment_paths(segments, x, y, picked), colors=colour, linewidths=1.0, zorder=3
                )
            )
            on = point_label == label
            ax.scatter(x[on], y[on], s=6, color=colour, zorder=4, linewidths=0)
        handles.append(
            Line2D([], [], color=colour, marker="o", markersize=4, label=f"{name} ({label}): {n}")
        )
    return handles


def _check_index(recording: Recording, index: int) -> None:
    if not 0 <= index < recording.n_scans:
        msg = (
            f"recording {recording.scenario!r}: no scan {index}; valid indices are "
            f"0..{recording.n_scans - 1}"
        )
        raise ScanError(msg)


def _limits(
    ax: Axes, x: NDArray[np.float64], y: NDArray[np.float64], centre: NDArray[np.float64]
) -> None:
    """Fit the view to the points and the laser, with a margin."""
    xs = np.concatenate([x, [centre[0]]])
    ys = np.concatenate([y, [centre[1]]])
    ax.set_xlim(float(xs.min()) - _MARGIN_M, float(xs.max()) + _MARGIN_M)
    ax.set_ylim(float(ys.min()) - _MARGIN_M, float(ys.max()) + _MARGIN_M)


def _unknown_rays(
    ax: Axes, scan: Scan, pose: NDArray[np.float64], length: float, *, world_frame: bool
) -> int:
    """Draw unknown (NaN) beams as faint rays of ``length``; return how many there are."""
    unknown = np.isnan(scan.ranges)
    angles = scan.angles[unknown]
    ox, oy = _from_laser(np.zeros(1), np.zeros(1), pose, world_frame=world_frame)
    ex, ey = _from_laser(
        length * np.cos(angles), length * np.sin(angles), pose, world_frame=world_frame
    )
    if angles.size:
        rays = np.stack(
            [
                np.column_stack([np.full(ex.size, ox[0]), np.full(ey.size, oy[0])]),
                np.column_stack([ex, ey]),
            ],
            axis=1,
        )
        ax.add_collection(
            LineCollection(
                list(rays), colors=_RAY_COLOUR, linewidths=0.6, linestyles="--", zorder=1
            )
        )
    return int(angles.size)


def draw_scan(
    recording: Recording,
    index: int,
    config: Config,
    out: Path,
    *,
    world_frame: bool = False,
    show_unknown: bool = True,
) -> Path:
    """Draw one scan with its segments coloured by their true label and write it as PNG.

    Segments come from ``config.segment`` and labels from the recording's per-beam ground truth
    (1 leg, 0 not a leg, -1 ambiguous); points in no kept segment (too small, too large, too far)
    are light grey, mixed pixels are crossed, and the true leg sections of every person at that
    scan are circle outlines. The legend counts segments per label.

    Args:
        recording: The recording.
        index: Scan index, 0 to ``recording.n_scans - 1``.
        config: Settings; only the segmentation section is used.
        out: Destination PNG file (written atomically).
        world_frame: Draw in the world frame over the static map instead of the laser frame
            (x forward, y left, laser at the origin).
        show_unknown: Draw unknown (NaN) beams as faint dashed rays.

    Returns:
        ``out``.

    Raises:
        ScanError: If ``index`` is out of range (the message names the valid range).
        DataFileError: If the file cannot be written.
    """
    _check_index(recording, index)
    r = recording
    pose = r.robot_pose[index]
    scan = r.sensor.make_scan(r.ranges[index], stamp=float(r.stamp[index]))
    segments = segment_scan(scan, config.segment)
    labels = label_segments(
        segments,
        r.hit_id[index : index + 1],
        r.hit_class[index : index + 1],
        beam_person=r.beam_person()[index : index + 1],
    )

    fig, ax = new_figure(SCAN_SIZE_IN)
    handles: list[Line2D | Patch] = []
    if world_frame:
        handles += add_world(ax, r.world, alpha=0.35)
    sensor_pose = pose if world_frame else np.zeros(3)

    # Every point with a return; those outside kept segments in light grey, underneath.
    beams = np.flatnonzero(scan.is_return)
    px, py = _from_laser(*scan.points(), pose, world_frame=world_frame)
    is_free = ~np.isin(beams, segments.beam)
    ax.scatter(px[is_free], py[is_free], s=5, color=_FREE_COLOUR, zorder=2, linewidths=0)
    handles.append(
        Line2D(
            [],
            [],
            linestyle="none",
            marker="o",
            markersize=4,
            color=_FREE_COLOUR,
            label=f"in no kept segment: {int(is_free.sum())} points",
        )
    )
    sx, sy = _from_laser(segments.x, segments.y, pose, world_frame=world_frame)
    handles += _draw_segments(ax, segments, labels, sx, sy)

    mixed = r.mixed[index][beams]
    if mixed.any():
        ax.scatter(px[mixed], py[mixed], s=22, marker="x", color="black", linewidths=0.7, zorder=5)
    handles.append(
        Line2D(
            [],
            [],
            linestyle="none",
            marker="x",
            color="black",
            label=f"mixed pixel: {int(mixed.sum())} beams",
        )
    )

    if world_frame:
        view_x = np.concatenate([px, r.world.lines[:, [0, 2]].ravel(), r.world.circles[:, 0]])
        view_y = np.concatenate([py, r.world.lines[:, [1, 3]].ravel(), r.world.circles[:, 1]])
    else:
        view_x, view_y = px, py
    _limits(ax, view_x, view_y, sensor_pose)
    if show_unknown:
        reach = float(np.hypot(px, py).max()) if px.size else scan.range_max
        n_unknown = _unknown_rays(
            ax, scan, pose, min(reach, scan.range_max), world_frame=world_frame
        )
        handles.append(
            Line2D(
                [],
                [],
                color=_RAY_COLOUR,
                linestyle="--",
                label=f"no return, unknown (NaN): {n_unknown} beams",
            )
        )
    n_free_beams = int(np.isposinf(scan.ranges).sum())

    rows = np.flatnonzero(r.person_scan == index)
    if rows.size:
        legs = _to_frame(r.leg_xy[rows].reshape(-1, 2), pose, world_frame=world_frame)
        handles.append(add_legs(ax, legs, r.leg_visible[rows].reshape(-1)))
        centres = _to_frame(r.person_xy[rows], pose, world_frame=world_frame)
        x0, x1 = ax.get_xlim()
        y0, y1 = ax.get_ylim()
        for pid, (cx, cy) in zip(r.person_id[rows], centres, strict=True):
            if x0 <= cx <= x1 and y0 <= cy <= y1:
                ax.annotate(
                    f"p{pid}",
                    (float(cx), float(cy)),
                    xytext=(6, 6),
                    textcoords="offset points",
                    fontsize=7,
                    color="0.3",
                    zorder=7,
                )
    handles.append(add_sensor(ax, sensor_pose, r.sensor, colour="gold"))

    frame = "world frame" if world_frame else "laser frame, x forward"
    ax.set_xlabel(f"x (m), {frame}")
    ax.set_ylabel("y (m)" if world_frame else "y (m), left")
    ax.set_title(
        f"{r.scenario} (seed {r.seed}): scan {index} of {r.n_scans}, t = {r.stamp[index]:.3f} s, "
        f"{segments.n_segments} segments, {n_free_beams} beams with nothing in range"
    )
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=9)
    return save_png(fig, out)
