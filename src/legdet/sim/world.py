"""The static 2D world of the laser simulator: circles and line segments with ids and classes.

Everything that stands still at the laser's height is one of two primitives: a circle (a cylinder:
a table or chair leg, a pole, a bin) or a line segment (walls and polylines; boxes and polygons are
their edges). Moving things, people's legs, are ellipses given per scan (:mod:`legdet.sim.people`).
Each primitive carries the id of the object it belongs to and that object's class, so every beam
knows what it hit.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from legdet.errors import ScanError

__all__ = ["ObjectClass", "World"]


class ObjectClass(enum.IntEnum):
    """What a primitive belongs to; ``NONE`` marks a beam that hit nothing."""

    NONE = 0
    LEG = 1
    WALL = 2
    BOX = 3
    POLE = 4
    FURNITURE_LEG = 5
    BIN = 6
    LEGS_MERGED = 7  # a long skirt or coat: both legs of one person in one blob


def _column(values: ArrayLike, dtype: type[np.generic], n: int, name: str) -> NDArray[np.generic]:
    out = np.ascontiguousarray(np.broadcast_to(np.asarray(values, dtype=dtype), (n,)), dtype=dtype)
    out = out.copy()
    out.flags.writeable = False
    if out.shape != (n,):
        msg = f"world: {name} must have {n} values, got shape {out.shape}"
        raise ScanError(msg)
    return out


def _ids(values: list[int]) -> NDArray[np.int32]:
    return np.array(values, dtype=np.int32)


def _kinds(values: list[ObjectClass]) -> NDArray[np.int8]:
    return np.array(values, dtype=np.int8)


@dataclass(frozen=True)
class World:
    """Circles and line segments in the world frame (m), with object ids and classes.

    Attributes:
        circles: Centre x, centre y and radius of each circle, shape (n_circles, 3).
        circle_id: Object id of each circle, shape (n_circles,).
        circle_class: ObjectClass of each circle, shape (n_circles,).
        lines: Endpoints x0, y0, x1, y1 of each line segment, shape (n_lines, 4).
        line_id: Object id of each line segment, shape (n_lines,).
        line_class: ObjectClass of each line segment, shape (n_lines,).
    """

    circles: NDArray[np.float64]
    circle_id: NDArray[np.int32]
    circle_class: NDArray[np.int8]
    lines: NDArray[np.float64]
    line_id: NDArray[np.int32]
    line_class: NDArray[np.int8]

    def __post_init__(self) -> None:
        circles = np.array(self.circles, dtype=np.float64).reshape(-1, 3)
        lines = np.array(self.lines, dtype=np.float64).reshape(-1, 4)
        if not (np.isfinite(circles).all() and np.isfinite(lines).all()):
            msg = "world: circle and line coordinates must be finite"
            raise ScanError(msg)
        if np.any(circles[:, 2] <= 0.0):
            msg = f"world: circle radii must be positive, got min {circles[:, 2].min()}"
            raise ScanError(msg)
        circles.flags.writeable = False
        lines.flags.writeable = False
        object.__setattr__(self, "circles", circles)
        object.__setattr__(self, "lines", lines)
        nc, nl = circles.shape[0], lines.shape[0]
        object.__setattr__(self, "circle_id", _column(self.circle_id, np.int32, nc, "circle_id"))
        object.__setattr__(
            self, "circle_class", _column(self.circle_class, np.int8, nc, "circle_class")
        )
        object.__setattr__(self, "line_id", _column(self.line_id, np.int32, nl, "line_id"))
        object.__setattr__(self, "line_class", _column(self.line_class, np.int8, nl, "line_class"))

    @classmethod
    def empty(cls) -> World:
        """Return a world with nothing in it."""
        return cls(np.zeros((0, 3)), _ids([]), _kinds([]), np.zeros((0, 4)), _ids([]), _kinds([]))

    @classmethod
    def merge(cls, worlds: list[World]) -> World:
        """Put several worlds together (ids are kept as they are).

        Args:
            worlds: The parts.

        Returns:
            One world with all their primitives.
        """
        if not worlds:
            return cls.empty()
        return cls(
            circles=np.concatenate([w.circles for w in worlds]),
            circle_id=np.concatenate([w.circle_id for w in worlds]),
            circle_class=np.concatenate([w.circle_class for w in worlds]),
            lines=np.concatenate([w.lines for w in worlds]),
            line_id=np.concatenate([w.line_id for w in worlds]),
            line_class=np.concatenate([w.line_class for w in worlds]),
        )

    def moved(self, dx: float, dy: float) -> World:
        """Return the same primitives shifted by (dx, dy) metres."""
        circles = self.circles.copy()
        circles[:, :2] += (dx, dy)
        lines = self.lines + np.array([dx, dy, dx, dy])
        return World(
            circles, self.circle_id, self.circle_class, lines, self.line_id, self.line_class
        )

    def radius(self) -> float:
        """Radius of the smallest origin-centred disc around all primitives (m)."""
        reach = [0.0]
        if self.circles.size:
            reach.append(
                float(np.max(np.hypot(self.circles[:, 0], self.circles[:, 1]) + self.circles[:, 2]))
            )
        if self.lines.size:
            ends = self.lines.reshape(-1, 2)
            reach.append(float(np.max(np.hypot(ends[:, 0], ends[:, 1]))))
        return max(reach)

    @classmethod
    def circle(cls, x: float, y: float, radius: float, object_id: int, kind: ObjectClass) -> World:
        """A world holding one circle."""
        return cls(
            np.array([[x, y, radius]]),
            _ids([object_id]),
            _kinds([kind]),
            np.zeros((0, 4)),
            _ids([]),
            _kinds([]),
        )

    @classmethod
    def polyline(
        cls, xy: ArrayLike, object_id: int, kind: ObjectClass, *, closed: bool = False
    ) -> World:
        """A world holding the edges of a polyline (a wall) or, if closed, a polygon (a box).

        Args:
            xy: Vertices (m), shape (n, 2), n >= 2.
            object_id: Object id of every edge.
            kind: Class of the object.
            closed: Whether the last vertex joins the first.

        Returns:
            The world.
        """
        pts = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        ends = np.roll(pts, -1, axis=0) if closed else pts[1:]
        starts = pts if closed else pts[:-1]
        lines = np.hstack([starts, ends])
        n = lines.shape[0]
        return cls(
            np.zeros((0, 3)), _ids([]), _kinds([]), lines, _ids([object_id] * n), _kinds([kind] * n)
        )

    @classmethod
    def polygon(cls, xy: ArrayLike, object_id: int, kind: ObjectClass = ObjectClass.BOX) -> World:
        """A world holding the edges of a closed polygon.

        Args:
            xy: Vertices (m), shape (n, 2), n >= 3, in order.
            object_id: Object id of every edge.
            kind: Class of the object.

        Returns:
            The world.
        """
        return cls.polyline(xy, object_id, kind, closed=True)

    @classmethod
    def box(
        cls,
        x: float,
        y: float,
        length: float,
        width: float,
        yaw: float,
        object_id: int,
        kind: ObjectClass = ObjectClass.BOX,
    ) -> World:
        """A world holding a rotated rectangle centred at (x, y).

        Args:
            x: Centre x (m).
            y: Centre y (m).
            length: Side along the box's own x axis (m).
            width: Side along its y axis (m).
            yaw: Rotation (rad, counter-clockwise).
            object_id: Object id.
            kind: Class of the object.

        Returns:
            The world.
        """
        hx, hy = 0.5 * length, 0.5 * width
        corners = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
        c, s = np.cos(yaw), np.sin(yaw)
        rotated = corners @ np.array([[c, s], [-s, c]]) + np.array([x, y])
        return cls.polyline(rotated, object_id, kind, closed=True)
