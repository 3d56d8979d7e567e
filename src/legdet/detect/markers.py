"""How legs, people and tracks are shown: poses and markers as plain data, for any ROS writer.

One implementation for every output that RViz or Foxglove reads: the bags of ``legdet detect``
and ``legdet track`` (:mod:`legdet.detect.output`, through rosbags) and the ROS node
(:mod:`legdet.ros.node`, through rospy). Each turns these values into its own message classes.
Plain Python and numpy only, so it is tested without ROS:

* :func:`leg_poses`, :func:`people_poses`, :func:`track_poses`: rows of x, y, yaw for
  ``geometry_msgs/PoseArray`` (positions in the scan's laser frame). Legs and people have yaw 0;
  a track's yaw is its direction of motion, or 0 below :data:`STILL_SPEED_M_S` (a standing
  person has no direction). :func:`yaw_quaternion` gives the orientations.
* :func:`markers`: the ``visualization_msgs/MarkerArray`` of a scan as :class:`Marker` values: a
  DELETEALL first (in the empty namespace, :data:`DELETEALL_NS`), then a cylinder per leg from
  blue (probability 0) to red (1), a person-sized green cylinder per person, more opaque the more
  probable, and the track ids as white text.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from legdet.results.detections import Detections
    from legdet.results.tracks import Tracks

__all__ = [
    "ADD",
    "CYLINDER",
    "DELETEALL",
    "DELETEALL_NS",
    "STILL_SPEED_M_S",
    "TEXT_VIEW_FACING",
    "Marker",
    "leg_poses",
    "markers",
    "people_poses",
    "track_poses",
    "yaw_quaternion",
]

STILL_SPEED_M_S = 0.05
"""A track slower than this has no direction of motion; its pose gets yaw 0 (m/s)."""

# visualization_msgs/Marker type and action constants (the same numbers in ROS 1 and ROS 2).
CYLINDER = 3
"""Marker type: a cylinder."""
TEXT_VIEW_FACING = 9
"""Marker type: text that faces the viewer."""
ADD = 0
"""Marker action: add or modify."""
DELETEALL = 3
"""Marker action: delete every marker shown before (in RViz 2 and Foxglove: of its namespace)."""
DELETEALL_NS = ""
"""Namespace of the DELETEALL marker. ROS 1 RViz clears every marker on a DELETEALL; RViz 2 (since
ros2/rviz#685) and Foxglove clear only the markers of the DELETEALL's own namespace, the empty
namespace meaning all of them (as rviz_visual_tools sends it). The empty namespace clears
everything under both conventions."""

# Marker sizes (m): diameter and height of leg and person cylinders, height of the id text.
_LEG_SIZE_M = (0.12, 0.2)
_PERSON_SIZE_M = (0.45, 1.7)
_TEXT_HEIGHT_M = 0.3


def yaw_quaternion(yaw: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return the quaternions (x, y, z, w) of rotations about z.

    Args:
        yaw: Angles in radians, shape (n,).

    Returns:
        Shape (n, 4).
    """
    half = 0.5 * np.asarray(yaw, dtype=np.float64)
    zeros = np.zeros_like(half)
    return np.column_stack([zeros, zeros, np.sin(half), np.cos(half)])


def _rows(
    x: NDArray[np.float64], y: NDArray[np.float64], yaw: NDArray[np.float64]
) -> NDArray[np.float64]:
    return np.column_stack([x, y, yaw]).astype(np.float64).reshape(-1, 3)


def leg_poses(detections: Detections) -> NDArray[np.float64]:
    """Return the legs as poses: rows of x, y (m, laser frame) and yaw 0, shape (n_legs, 3)."""
    legs = detections.legs
    return _rows(legs.x, legs.y, np.zeros(legs.n))


def people_poses(detections: Detections) -> NDArray[np.float64]:
    """Return the people as poses: rows of x, y (m, laser frame) and yaw 0, shape (n_people, 3)."""
    people = detections.people
    return _rows(people.x, people.y, np.zeros(people.n))


def track_poses(tracks: Tracks) -> NDArray[np.float64]:
    """Return the tracks as poses whose yaw is the direction of motion, shape (n_tracks, 3).

    A track slower than :data:`STILL_SPEED_M_S` has no direction and gets yaw 0.
    """
    speed = np.hypot(tracks.vx, tracks.vy)
    yaw = np.where(speed >= STILL_SPEED_M_S, np.arctan2(tracks.vy, tracks.vx), 0.0)
    return _rows(tracks.x, tracks.y, yaw)


@dataclass(frozen=True)
class Marker:
    """One ``visualization_msgs/Marker`` as plain values (positions in the scan's frame).

    Its orientation is always the identity.

    Attributes:
        ns: Namespace: ``legdet/legs``, ``legdet/people``, ``legdet/track_ids`` (the empty
            :data:`DELETEALL_NS` for the DELETEALL).
        marker_id: Id within the namespace: the leg's or person's index in its scan, the track id.
        type: Marker type constant (:data:`CYLINDER`, :data:`TEXT_VIEW_FACING`).
        action: :data:`ADD`, or :data:`DELETEALL` (delete every marker shown before).
        x: Position x (m).
        y: Position y (m).
        z: Position z (m): half the height for cylinders standing on the floor.
        scale: Size x, y, z (m); for text only z counts (the letter height).
        rgba: Colour red, green, blue, alpha in [0, 1].
        text: Text of a text marker (the track id), else empty.
    """

    ns: str
    marker_id: int
    type: int
    action: int
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    rgba: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    text: str = ""


def markers(detections: Detections, tracks: Tracks | None = None) -> list[Marker]:
    """Return the markers of one scan: DELETEALL, leg and person cylinders, track id texts.

    The DELETEALL (the empty namespace, :data:`DELETEALL_NS`, so that RViz 2 and Foxglove clear
    every namespace as ROS 1 RViz does) first clears what the previous scan showed, so no
    lifetime is needed. Then namespace ``legdet/legs``: a cylinder 0.12 m across and 0.2 m high
    per leg, coloured from blue at probability 0 to red at 1; ``legdet/people``: a green cylinder
    0.45 m across and 1.7 m high per person, alpha 0.25 + 0.5 p; ``legdet/track_ids``: the track
    id as white text 0.3 m high above the person (marker id = track id).

    Args:
        detections: The scan's detections.
        tracks: The tracks after the scan, or None.

    Returns:
        The markers, in that order.
    """
    out = [Marker(ns=DELETEALL_NS, marker_id=0, type=CYLINDER, action=DELETEALL)]
    legs, people = detections.legs, detections.people
    leg_d, leg_h = _LEG_SIZE_M
    out.extend(
        Marker(
            ns="legdet/legs",
            marker_id=i,
            type=CYLINDER,
            action=ADD,
            x=float(legs.x[i]),
            y=float(legs.y[i]),
            z=leg_h / 2.0,
            scale=(leg_d, leg_d, leg_h),
            rgba=(float(legs.probability[i]), 0.1, 1.0 - float(legs.probability[i]), 0.9),
        )
        for i in range(legs.n)
    )
    person_d, person_h = _PERSON_SIZE_M
    out.extend(
        Marker(
            ns="legdet/people",
            marker_id=i,
            type=CYLINDER,
            action=ADD,
            x=float(people.x[i]),
            y=float(people.y[i]),
            z=person_h / 2.0,
            scale=(person_d, person_d, person_h),
            rgba=(0.1, 0.8, 0.2, 0.25 + 0.5 * float(people.probability[i])),
        )
        for i in range(people.n)
    )
    if tracks is not None:
        out.extend(
            Marker(
                ns="legdet/track_ids",
                marker_id=int(tracks.track_id[i]),
                type=TEXT_VIEW_FACING,
                action=ADD,
                x=float(tracks.x[i]),
                y=float(tracks.y[i]),
                z=person_h + _TEXT_HEIGHT_M,
                scale=(_TEXT_HEIGHT_M, _TEXT_HEIGHT_M, _TEXT_HEIGHT_M),
                rgba=(1.0, 1.0, 1.0, 1.0),
                text=str(int(tracks.track_id[i])),
            )
            for i in range(tracks.n)
        )
    return out
