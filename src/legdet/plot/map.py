"""The map of a simulated scenario: static objects, the robot's path and people's trajectories.

Also holds the drawing pieces shared with :mod:`legdet.plot.scan`: the world's primitives, the
sensor's field of view and the PNG writer. Figures are plain :class:`matplotlib.figure.Figure`
objects on an Agg canvas, so no pyplot state is touched.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection, PatchCollection
from matplotlib.figure import Figure
from matplotlib.layout_engine import ConstrainedLayoutEngine
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch, Wedge
from numpy.typing import NDArray

from legdet.io.atomic import atomic_write
from legdet.sensors.laser import SensorSpec
from legdet.sim.people import Pose
from legdet.sim.recording import Recording
from legdet.sim.world import ObjectClass, World

__all__ = [
    "CLASS_COLOURS",
    "DPI",
    "add_legs",
    "add_sensor",
    "add_world",
    "draw_map",
    "marker_handle",
    "new_figure",
    "save_png",
]

DPI = 100
"""Resolution of every picture (dots per inch)."""
MAP_SIZE_IN = (10.0, 7.5)
"""Width and height of a map (inches)."""
LEG_RADIUS_M = 0.06
"""Radius of the circle that marks a ground-truth leg (m); the true sections are 4-10 cm."""

CLASS_COLOURS: dict[ObjectClass, str] = {
    ObjectClass.WALL: "0.15",
    ObjectClass.BOX: "tab:brown",
    ObjectClass.POLE: "tab:purple",
    ObjectClass.FURNITURE_LEG: "tab:olive",
    ObjectClass.BIN: "tab:cyan",
    ObjectClass.LEG: "tab:red",
    ObjectClass.LEGS_MERGED: "tab:pink",
}
"""Colour of each object class in maps and scans."""

_CLASS_NAMES: dict[ObjectClass, str] = {
    ObjectClass.WALL: "wall",
    ObjectClass.BOX: "box",
    ObjectClass.POLE: "pole",
    ObjectClass.FURNITURE_LEG: "furniture (legs)",
    ObjectClass.BIN: "bin",
    ObjectClass.LEG: "leg",
    ObjectClass.LEGS_MERGED: "legs merged (skirt)",
}
_STILL_STYLES = {
    Pose.STANDING: ("+", "standing person (pelvis)", "tab:red"),
    Pose.SITTING: ("x", "sitting person (feet)", "tab:orange"),
}
# Walkers avoid the colours of object classes, of still people and of the robot (green).
_WALKER_COLOURS = ("tab:blue", "darkviolet", "teal", "deeppink", "navy", "darkgoldenrod")
_SENSOR_RADIUS_M = 0.35  # radius of the field-of-view wedge
_LEG_COLOUR = "0.2"  # outline of ground-truth legs


def new_figure(size_in: tuple[float, float]) -> tuple[Figure, Axes]:
    """Make a figure with one equal-aspect axes on an Agg canvas (no pyplot).

    Args:
        size_in: Width and height (inches).

    Returns:
        The figure and its axes.
    """
    layout = ConstrainedLayoutEngine(compress=True, w_pad=0.08, h_pad=0.08)
    fig = Figure(figsize=size_in, dpi=DPI, layout=layout)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.set_aspect("equal", adjustable="box")
    ax.grid(visible=True, color="0.9", linewidth=0.6)
    ax.set_axisbelow(True)
    return fig, ax


def save_png(fig: Figure, out: Path) -> Path:
    """Write a figure as PNG, atomically (a temporary file renamed onto ``out``).

    Args:
        fig: The figure.
        out: Destination file; missing parent folders are created.

    Returns:
        ``out``.

    Raises:
        DataFileError: If the file cannot be written or renamed into place.
    """
    out = Path(out)
    with atomic_write(out) as tmp:
        fig.savefig(tmp, format="png", dpi=DPI)
    return out


def marker_handle(
    label: str, marker: str, colour: str, *, size: float = 6.0, is_hollow: bool = False
) -> Line2D:
    """A legend entry showing one marker and no line.

    Args:
        label: Legend text.
        marker: Matplotlib marker code.
        colour: Marker colour (its edge only, if hollow).
        size: Marker size (points).
        is_hollow: Draw only the marker's outline.

    Returns:
        The legend handle.
    """
    return Line2D(
        [],
        [],
        linestyle="none",
        marker=marker,
        markersize=size,
        color=colour,
        markerfacecolor="none" if is_hollow else colour,
        label=label,
    )


def add_world(ax: Axes, world: World, *, alpha: float = 1.0) -> list[Line2D | Patch]:
    """Draw the static primitives of a world: lines as walls, circles filled.

    Args:
        ax: Where to draw (world frame, m).
        world: The primitives.
        alpha: Opacity of everything drawn.

    Returns:
        One legend handle per object class present, in class order, with its number of objects.
    """
    handles: list[Line2D | Patch] = []
    for kind in ObjectClass:
        if kind == ObjectClass.NONE:
            continue
        colour = CLASS_COLOURS[kind]
        lines = world.lines[world.line_class == kind]
        circles = world.circles[world.circle_class == kind]
        if lines.shape[0]:
            width = 2.5 if kind == ObjectClass.WALL else 1.8
            ax.add_collection(
                LineCollection(
                    lines.reshape(-1, 2, 2),
                    colors=colour,
                    linewidths=width,
                    alpha=alpha,
                    capstyle="round",
                    zorder=2,
                )
            )
        if circles.shape[0]:
            ax.add_collection(
                PatchCollection(
                    [Circle((x, y), r) for x, y, r in circles],
                    facecolor=colour,
                    edgecolor=colour,
                    linewidth=0.8,  # thin ones (1 cm poles) stay visible
                    alpha=alpha,
                    zorder=2,
                )
            )
            # A centre dot keeps 1-2 cm poles and chair legs visible at any zoom.
            ax.scatter(
                circles[:, 0], circles[:, 1], s=4, color=colour, alpha=alpha, linewidths=0, zorder=2
            )
        if lines.shape[0] or circles.shape[0]:
            ids = np.concatenate(
                [
                    world.line_id[world.line_class == kind],
                    world.circle_id[world.circle_class == kind],
                ]
            )
            name = f"{_CLASS_NAMES[kind]} ({np.unique(ids).size})"
            if lines.shape[0] and not circles.shape[0]:
                handles.append(Line2D([], [], color=colour, linewidth=2.5, label=name))
            else:
                handles.append(Patch(facecolor=colour, edgecolor=colour, label=name))
    return handles


def add_sensor(ax: Axes, pose: NDArray[np.float64], spec: SensorSpec, *, colour: str) -> Wedge:
    """Draw the laser as a small wedge spanning its field of view.

    Args:
        ax: Where to draw.
        pose: Laser pose x, y (m), yaw (rad) in the axes' frame, shape (3,).
        spec: The sensor (first beam angle and field of view).
        colour: Fill colour.

    Returns:
        The wedge (for the legend).
    """
    start = math.degrees(float(pose[2]) + spec.angle_min)
    span = min(spec.fov_deg, 360.0) * math.copysign(1.0, spec.angle_increment)
    theta1, theta2 = sorted((start, start + span))
    wedge = Wedge(
        (float(pose[0]), float(pose[1])),
        _SENSOR_RADIUS_M,
        theta1,
        theta2,
        facecolor=colour,
        edgecolor="black",
        linewidth=0.8,
        alpha=0.7,
        zorder=5,
        label=f"laser ({spec.name}, {spec.fov_deg:.0f} deg)",
    )
    ax.add_patch(wedge)
    return wedge


def add_legs(ax: Axes, legs: NDArray[np.float64], visible: NDArray[np.bool_]) -> Line2D:
    """Draw ground-truth leg sections as circle outlines (dashed where merged into the other).

    Args:
        ax: Where to draw.
        legs: Leg centres in the axes' frame (m), shape (n, 2).
        visible: Whether each leg is its own blob, shape (n,).

    Returns:
        A legend handle.
    """
    for is_visible in (True, False):
        centres = legs[visible == is_visible]
        if centres.shape[0]:
            ax.add_collection(
                PatchCollection(
                    [Circle((x, y), LEG_RADIUS_M) for x, y in centres],
                    facecolor="none",
                    edgecolor=_LEG_COLOUR,
                    linewidth=0.9,
                    linestyle="-" if is_visible else ":",
                    zorder=2.5,
                )
            )
    return marker_handle(
        "true leg (dotted: hidden in a skirt)", "o", _LEG_COLOUR, size=8, is_hollow=True
    )


def _walker(ax: Axes, recording: Recording, rows: NDArray[np.intp], colour: str) -> None:
    """Draw one walker: pelvis path with start and end arrow, leg sections as faint footprints."""
    xy = recording.person_xy[rows]
    legs = recording.leg_xy[rows].reshape(-1, 2)
    ax.scatter(legs[:, 0], legs[:, 1], s=2, color=colour, alpha=0.25, linewidths=0, zorder=2)
    ax.plot(xy[:, 0], xy[:, 1], color=colour, linewidth=1.2, alpha=0.9, zorder=3)
    ax.plot(*xy[0], marker="o", color=colour, markersize=6, zorder=4)
    back = xy[max(len(xy) - 5, 0)]
    ax.annotate(
        "",
        xy=(float(xy[-1, 0]), float(xy[-1, 1])),
        xytext=(float(back[0]), float(back[1])),
        arrowprops={"arrowstyle": "-|>", "color": colour, "lw": 1.2},
        zorder=4,
    )
    ax.annotate(
        f"p{recording.person_id[rows[0]]}",
        (float(xy[0, 0]), float(xy[0, 1])),
        xytext=(4, 4),
        textcoords="offset points",
        fontsize=8,
        color=colour,
    )


def _people(ax: Axes, recording: Recording) -> list[Line2D]:
    """Draw each person: a walker's trajectory, or a marker and legs for one standing or sitting."""
    r = recording
    first = r.person_scan == (r.person_scan.min() if r.person_scan.size else 0)
    n_walkers = 0
    seen: set[Pose] = set()
    for pid in np.unique(r.person_id):
        rows = np.flatnonzero(r.person_id == pid)
        rows = rows[np.argsort(r.person_scan[rows], kind="stable")]
        pose = Pose(int(r.person_pose[rows[0]]))
        seen.add(pose)
        if pose == Pose.WALKING:
            _walker(ax, r, rows, _WALKER_COLOURS[n_walkers % len(_WALKER_COLOURS)])
            n_walkers += 1
    for pose, (marker, _, colour) in _STILL_STYLES.items():
        rows = np.flatnonzero(first & (r.person_pose == pose))
        if rows.size:
            xy = r.person_xy[rows]
            ax.scatter(xy[:, 0], xy[:, 1], s=18, marker=marker, color=colour, zorder=4)
            add_legs(ax, r.leg_xy[rows].reshape(-1, 2), r.leg_visible[rows].reshape(-1))
    handles: list[Line2D] = []
    if n_walkers:
        handles.append(
            Line2D(
                [],
                [],
                color=_WALKER_COLOURS[0],
                marker="o",
                markevery=[0],
                label=f"walking person: start, path ({n_walkers})",
            )
        )
        handles.append(marker_handle("walker's legs, every scan", ".", _WALKER_COLOURS[0]))
    for pose, (marker, name, colour) in _STILL_STYLES.items():
        count = int((first & (r.person_pose == pose)).sum())
        if count:
            handles.append(marker_handle(f"{name} ({count})", marker, colour))
    if seen - {Pose.WALKING}:
        handles.append(
            marker_handle("their legs at laser height", "o", _LEG_COLOUR, size=8, is_hollow=True)
        )
    return handles


def _robot(ax: Axes, recording: Recording) -> list[Line2D | Patch]:
    """Draw the robot's path with direction arrows, its start and the laser's view at the start."""
    pose = recording.robot_pose
    xy = pose[:, :2]
    colour = "tab:green"
    handles: list[Line2D | Patch] = [
        add_sensor(ax, pose[0], recording.sensor, colour="gold"),
    ]
    steps = np.hypot(*np.diff(xy, axis=0).T) if len(xy) > 1 else np.zeros(0)
    if steps.sum() > 0.05:
        ax.plot(xy[:, 0], xy[:, 1], color=colour, linewidth=1.5, zorder=3)
        travelled = np.concatenate([[0.0], np.cumsum(steps)])
        marks = np.searchsorted(travelled, np.arange(0.5, travelled[-1], 1.5))
        marks = marks[(marks > 0) & (marks < len(xy) - 1)]
        heading = pose[marks, 2]
        ax.quiver(
            xy[marks, 0],
            xy[marks, 1],
            np.cos(heading),
            np.sin(heading),
            color=colour,
            angles="xy",
            scale_units="inches",
            scale=4.0,
            width=0.004,
            zorder=4,
        )
        handles.append(Line2D([], [], color=colour, linewidth=1.5, label="robot path (arrows)"))
    ax.plot(*xy[0], marker="*", color=colour, markersize=14, markeredgecolor="black", zorder=6)
    handles.append(marker_handle("robot start", "*", colour, size=12))
    return handles


def draw_map(recording: Recording, out: Path) -> Path:
    """Draw a recording's scenario in the world frame and write it as PNG.

    Shows the static objects coloured by class, the robot's path with its direction and start
    (and the laser's field of view there), walkers' trajectories, and standing or sitting people
    as a dot with their legs.

    Args:
        recording: The recording.
        out: Destination PNG file (written atomically).

    Returns:
        ``out``.

    Raises:
        DataFileError: If the file cannot be written.
    """
    fig, ax = new_figure(MAP_SIZE_IN)
    handles: list[Line2D | Patch] = add_world(ax, recording.world)
    handles += _robot(ax, recording)
    handles += _people(ax, recording)
    ax.autoscale_view()
    n_people = int(np.unique(recording.person_id).size)
    duration = float(recording.stamp[-1] - recording.stamp[0]) if recording.n_scans else 0.0
    ax.set_title(
        f"{recording.scenario} (seed {recording.seed}): {recording.n_scans} scans "
        f"over {duration:.1f} s, {n_people} {'person' if n_people == 1 else 'people'}"
    )
    ax.set_xlabel("x (m), world frame")
    ax.set_ylabel("y (m)")
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=9)
    return save_png(fig, out)
