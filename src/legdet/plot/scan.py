"""A picture of one simulated scan: its points, its segments coloured by their true label, the legs.

The scan is segmented with the configured segmenter and each segment labelled from the per-beam
ground truth (:func:`legdet.sim.labels.label_segments`), so the picture shows what training sees.
The static world is drawn faintly underneath, so points can be checked against the map.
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
from legdet.plot.map import (
    add_legs,
    add_sensor,
    add_world,
    marker_handle,
    new_figure,
    save_png,
)
from legdet.segment import Segments, segment_scan
from legdet.sim.labels import label_segments
from legdet.sim.recording import Recording
from legdet.sim.world import World

__all__ = ["LABEL_STYLES", "draw_scan", "fit_view"]

SCAN_SIZE_IN = (10.0, 8.0)
"""Width and height of a scan picture (inches)."""

LABEL_STYLES: dict[int, tuple[str, str]] = {
    1: ("tab:red", "leg"),
    0: ("tab:blue", "not a leg"),
    -1: ("tab:orange", "ambiguous"),
}
"""Colour and name of each segment label (1 leg, 0 not a leg, -1 ambiguous)."""

_FREE_COLOUR = "0.6"  # points in no kept segment
_RAY_COLOUR = "0.75"  # unknown (NaN) beams
_RAY_LENGTH_M = 2.0  # an unknown beam has no range: only its direction is drawn
_WORLD_ALPHA = 0.3
_MARGIN_M = 0.5
_MIN_SPAN_M = 4.0


def _transform(xy: NDArray[np.float64], pose: NDArray[np.float64]) -> NDArray[np.float64]:
    """Map points (n, 2) given in a frame at ``pose`` (x, y, yaw) into that pose's parent frame."""
    c, s = math.cos(float(pose[2])), math.sin(float(pose[2]))
    return np.column_stack(
        [pose[0] + c * xy[:, 0] - s * xy[:, 1], pose[1] + s * xy[:, 0] + c * xy[:, 1]]
    )


def _inverse(pose: NDArray[np.float64]) -> NDArray[np.float64]:
    """The pose of the parent frame as seen from the frame at ``pose``."""
    c, s = math.cos(float(pose[2])), math.sin(float(pose[2]))
    x, y = float(pose[0]), float(pose[1])
    return np.array([-c * x - s * y, s * x - c * y, -float(pose[2])])


def _moved_world(world: World, pose: NDArray[np.float64]) -> World:
    """The world's primitives seen from a frame in which the world frame lies at ``pose``."""
    circles = np.column_stack([_transform(world.circles[:, :2], pose), world.circles[:, 2]])
    ends = _transform(world.lines.reshape(-1, 2), pose).reshape(-1, 4)
    return World(
        circles, world.circle_id, world.circle_class, ends, world.line_id, world.line_class
    )


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def _draw_segments(
    ax: Axes, segments: Segments, labels: NDArray[np.int8], xy: NDArray[np.float64]
) -> list[Line2D]:
    """Draw each segment's points, joined, in the colour of its label; return legend handles."""
    point_label = np.repeat(labels, segments.sizes)
    parts = np.split(xy, segments.offsets[1:-1])
    handles: list[Line2D] = []
    for label, (colour, name) in LABEL_STYLES.items():
        picked = labels == label
        if picked.any():
            paths = [p for p, keep in zip(parts, picked, strict=True) if keep]
            ax.add_collection(LineCollection(paths, colors=colour, linewidths=1.0, zorder=3))
            on = point_label == label
            ax.scatter(xy[on, 0], xy[on, 1], s=9, color=colour, zorder=4, linewidths=0)
        handles.append(
            Line2D(
                [],
                [],
                color=colour,
                marker="o",
                markersize=4,
                label=f"{name} ({label}): {_count(int(picked.sum()), 'segment')}",
            )
        )
    return handles


def _unknown_rays(ax: Axes, angles: NDArray[np.float64], laser: NDArray[np.float64]) -> None:
    """Draw the directions of unknown (NaN) beams as short dashed rays from the laser."""
    if angles.size == 0:
        return
    ends = _transform(_RAY_LENGTH_M * np.column_stack([np.cos(angles), np.sin(angles)]), laser)
    starts = np.broadcast_to(laser[:2], ends.shape)
    ax.add_collection(
        LineCollection(
            list(np.stack([starts, ends], axis=1)),
            colors=_RAY_COLOUR,
            linewidths=0.7,
            linestyles="--",
            zorder=1,
        )
    )


def _check_index(recording: Recording, index: int) -> None:
    if not 0 <= index < recording.n_scans:
        msg = (
            f"recording {recording.scenario!r}: no scan {index}; valid indices are "
            f"0..{recording.n_scans - 1}"
        )
        raise ScanError(msg)


def fit_view(ax: Axes, xy: NDArray[np.float64]) -> None:
    """Fit the view of a plot to points, with a 0.5 m margin and a span of at least 4 m each way.

    Args:
        ax: The plot.
        xy: The points (m), shape (n, 2).
    """
    lo, hi = xy.min(axis=0) - _MARGIN_M, xy.max(axis=0) + _MARGIN_M
    grow = np.maximum(_MIN_SPAN_M - (hi - lo), 0.0) / 2.0
    lo, hi = lo - grow, hi + grow
    ax.set_xlim(float(lo[0]), float(hi[0]))
    ax.set_ylim(float(lo[1]), float(hi[1]))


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
    (1 leg, 0 not a leg, -1 ambiguous); points in no kept segment (too few or too many points,
    too far) are grey, mixed pixels are crossed, and the true leg sections of every person at that
    scan are circle outlines over the faint static world. The legend counts segments per label.

    Args:
        recording: The recording.
        index: Scan index, 0 to ``recording.n_scans - 1``.
        config: Settings; only the segmentation section is used.
        out: Destination PNG file (written atomically).
        world_frame: Draw in the world frame instead of the laser frame (x forward, y left,
            laser at the origin); the view then covers the whole map.
        show_unknown: Draw the directions of unknown (NaN) beams as short dashed rays.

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
    # Poses of the laser and of the world frame in the frame drawn.
    laser = pose if world_frame else np.zeros(3)
    world_pose = np.zeros(3) if world_frame else _inverse(pose)

    fig, ax = new_figure(SCAN_SIZE_IN)
    world = _moved_world(r.world, world_pose)
    handles: list[Line2D | Patch] = add_world(ax, world, alpha=_WORLD_ALPHA)

    beams = np.flatnonzero(scan.is_return)
    points = _transform(np.column_stack(scan.points()), laser)
    is_free = ~np.isin(beams, segments.beam)
    ax.scatter(points[is_free, 0], points[is_free, 1], s=7, color=_FREE_COLOUR, zorder=3)
    handles.append(
        marker_handle(
            f"in no kept segment: {_count(int(is_free.sum()), 'point')}", "o", _FREE_COLOUR
        )
    )
    seg_xy = _transform(np.column_stack([segments.x, segments.y]), laser)
    handles += _draw_segments(ax, segments, labels, seg_xy)
    mixed = r.mixed[index][beams]
    ax.scatter(
        points[mixed, 0],
        points[mixed, 1],
        s=30,
        marker="x",
        color="black",
        linewidths=0.8,
        zorder=5,
    )
    handles.append(marker_handle(f"mixed pixel: {_count(int(mixed.sum()), 'beam')}", "x", "black"))
    if show_unknown:
        unknown = np.isnan(scan.ranges)
        _unknown_rays(ax, scan.angles[unknown], laser)
        handles.append(
            Line2D(
                [],
                [],
                color=_RAY_COLOUR,
                linestyle="--",
                label=f"no return, unknown (NaN): {_count(int(unknown.sum()), 'beam')}",
            )
        )

    rows = np.flatnonzero(r.person_scan == index)
    legs = _transform(r.leg_xy[rows].reshape(-1, 2), world_pose)
    # The view also covers the true legs the laser could see (in range and field of view).
    seen = _transform(r.leg_xy[rows].reshape(-1, 2), _inverse(pose))
    turn = math.copysign(1.0, scan.angle_increment)  # beams may run clockwise
    bearing = np.remainder(
        turn * (np.arctan2(seen[:, 1], seen[:, 0]) - scan.angle_min), 2.0 * math.pi
    )
    in_view = (np.hypot(seen[:, 0], seen[:, 1]) <= scan.range_max) & (bearing <= scan.fov)
    extent = [points, laser[None, :2], legs[in_view]]
    if world_frame:
        extent += [world.circles[:, :2], world.lines.reshape(-1, 2)]
    fit_view(ax, np.concatenate(extent))
    if rows.size:
        handles.append(add_legs(ax, legs, r.leg_visible[rows].reshape(-1)))
        centres = _transform(r.person_xy[rows], world_pose)
        (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
        for pid, (cx, cy) in zip(r.person_id[rows], centres, strict=True):
            if x0 <= cx <= x1 and y0 <= cy <= y1:
                ax.annotate(
                    f"p{pid}",
                    (float(cx), float(cy)),
                    xytext=(7, 7),
                    textcoords="offset points",
                    fontsize=7,
                    color="0.35",
                    zorder=7,
                )
    handles.append(add_sensor(ax, laser, r.sensor, colour="gold"))

    ax.set_xlabel("x (m), world frame" if world_frame else "x (m), laser frame: forward")
    ax.set_ylabel("y (m)" if world_frame else "y (m): left")
    ax.set_title(
        f"{r.scenario} (seed {r.seed}): scan {index} of 0..{r.n_scans - 1}, "
        f"t = {r.stamp[index]:.3f} s\n{_count(segments.n_segments, 'segment')}, "
        f"{int(np.isposinf(scan.ranges).sum())} of {scan.n_beams} beams with nothing in range",
        fontsize=11,
    )
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=9)
    return save_png(fig, out)
