"""Detections and tracks moved into another frame: a fixed frame (``odom``) or a robot's base.

Positions are moved by the pose of their frame in the new one (``(x, y, yaw)``, as
:meth:`legdet.io.transforms.FrameTree.lookup` gives it); velocities and covariances are rotated.
Leg and person indices, probabilities, stamps and scan indices stay as they were; the frame
becomes the new one's.
"""

from __future__ import annotations

import dataclasses
from typing import TypeVar

import numpy as np
from numpy.typing import NDArray

from legdet.io.transforms import compose
from legdet.results.detections import Detections, Legs, People
from legdet.results.tracks import Tracks

__all__ = ["detections_in_frame", "tracks_in_frame"]

_T = TypeVar("_T", Legs, People)


def _moved(
    x: NDArray[np.float64], y: NDArray[np.float64], pose: NDArray[np.float64]
) -> NDArray[np.float64]:
    points = np.stack([x, y, np.zeros_like(x)], axis=1)
    return compose(np.asarray(pose, np.float64).reshape(1, 3), points)


def _with_xy(items: _T, pose: NDArray[np.float64]) -> _T:
    moved = _moved(items.x, items.y, pose)
    return dataclasses.replace(items, x=moved[:, 0], y=moved[:, 1])


def detections_in_frame(
    detections: Detections, pose: NDArray[np.float64], frame: str
) -> Detections:
    """Return the detections of one scan in another frame.

    Args:
        detections: Legs and people in the scan's frame.
        pose: The scan frame's pose ``(x m, y m, yaw rad)`` in ``frame``.
        frame: The new frame's name.

    Returns:
        The same legs and people, positions in ``frame``.
    """
    return dataclasses.replace(
        detections,
        frame_id=frame,
        legs=_with_xy(detections.legs, pose),
        people=_with_xy(detections.people, pose),
    )


def tracks_in_frame(tracks: Tracks, pose: NDArray[np.float64], frame: str) -> Tracks:
    """Return tracks in another frame: positions moved, velocities and covariances rotated.

    Args:
        tracks: Tracks in the scan's frame.
        pose: The scan frame's pose ``(x m, y m, yaw rad)`` in ``frame``.
        frame: The new frame's name.

    Returns:
        The same tracks in ``frame``.
    """
    moved = _moved(tracks.x, tracks.y, pose)
    c, s = np.cos(pose[2]), np.sin(pose[2])
    rotation = np.array([[c, -s], [s, c]])
    return dataclasses.replace(
        tracks,
        frame_id=frame,
        x=moved[:, 0],
        y=moved[:, 1],
        vx=c * tracks.vx - s * tracks.vy,
        vy=s * tracks.vx + c * tracks.vy,
        covariance=rotation @ tracks.covariance @ rotation.T,
    )
