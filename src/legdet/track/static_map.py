"""A local map of what stays put while the robot moves: leg-like clutter to keep out of tracks.

A chair leg, a pole or a box corner can look like a leg in one scan; seen from many viewpoints it
mostly does not, while a person's legs do. :class:`StaticMap` keeps, in the fixed (odometry)
frame, a rolling square grid of evidence per cell (Leigh et al. 2016 keep an occupancy grid of
non-human objects for the same purpose):

- **Only new viewpoints count.** The map is updated from a scan only when the laser has moved at
  least ``static_min_travel_m`` or turned ``static_min_turn_rad`` since the last update. A robot
  that stands still learns nothing, so a person standing in front of it is never absorbed.
- **Per update, once per cell**: a cell hit by a scan point farther than ``static_leg_radius_m``
  from every detected leg gains 1 (something that is not a leg is there); a cell hit by a point
  near a detected leg loses ``static_leg_weight``. Evidence stays in ``[-static_max_evidence,
  static_max_evidence]``, so a place can change its mind.
- **A detected person is static** when the cell of each of its legs holds at least
  ``static_threshold``.

The tracker (:mod:`legdet.track.tracker`) drops static detections unless a track that has moved
takes them. The grid is ``static_map_size_m`` square and follows the robot: when the laser is
more than a quarter of the size from the grid's centre, the grid is shifted to centre it again
(what falls off is forgotten).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from legdet.config import TrackConfig
from legdet.jit import compiled, packed

__all__ = [
    "EvidenceGrid",
    "MapSettings",
    "StaticMap",
    "add_evidence",
    "near_legs",
    "shift_grid",
    "static_people",
]


@compiled
def near_legs(
    px: NDArray[np.float64],
    py: NDArray[np.float64],
    lx: NDArray[np.float64],
    ly: NDArray[np.float64],
    radius: float,
) -> NDArray[np.bool_]:
    """Return which points lie within ``radius`` (m) of any leg, shape (m,)."""
    r2 = radius * radius
    out = np.zeros(px.size, np.bool_)
    for k in range(px.size):
        for j in range(lx.size):
            if (px[k] - lx[j]) ** 2 + (py[k] - ly[j]) ** 2 <= r2:
                out[k] = True
                break
    return out


class EvidenceGrid(NamedTuple):
    """The map's arrays, changed in place by the kernels."""

    grid: NDArray[np.float64]
    """Evidence per cell (n, n); cell (i, j) covers ``[(origin + (i, j)) * cell, +cell)``."""
    mark: NDArray[np.int64]
    """Update stamp that last touched each cell (n, n), scratch."""
    is_leg_cell: NDArray[np.bool_]
    """Whether a leg point touched the cell in this update (n, n), scratch."""
    origin: NDArray[np.int64]
    """Cell index of ``grid[0, 0]`` in the fixed frame (2,)."""


class MapSettings(NamedTuple):
    """The map's settings as the kernels read them (from a ``TrackConfig``)."""

    inv_cell: float
    """1 / cell size (1/m)."""
    leg_weight: float
    """Evidence removed from a cell with a leg point."""
    max_evidence: float
    """Bound of the evidence's magnitude."""
    threshold: float
    """Evidence from which a leg's cell is static."""


@compiled
def add_evidence(
    cells: EvidenceGrid,
    stamp: int,
    fx: NDArray[np.float64],
    fy: NDArray[np.float64],
    is_leg: NDArray[np.bool_],
    settings: MapSettings,
) -> None:
    """Add one viewpoint's evidence in place: +1 per cell of other points, -leg_weight near legs.

    Args:
        cells: The map's arrays (an :class:`EvidenceGrid` or its :func:`legdet.jit.packed`).
        stamp: A number not yet in ``cells.mark`` (the update's count, from 1).
        fx: Points in the fixed frame, x (m), (m,).
        fy: Their y (m).
        is_leg: Whether each point belongs to a detected leg.
        settings: The settings (a :class:`MapSettings` or its :func:`legdet.jit.packed`).
    """
    cells, settings = EvidenceGrid(*cells), MapSettings(*settings)  # named again: legdet.jit
    grid, mark, is_leg_cell, origin = cells.grid, cells.mark, cells.is_leg_cell, cells.origin
    inv_cell, leg_weight, max_evidence = (
        settings.inv_cell,
        settings.leg_weight,
        settings.max_evidence,
    )
    n = grid.shape[0]
    touched = np.empty(fx.size, np.int64)
    count = 0
    for k in range(fx.size):
        i = math.floor(fx[k] * inv_cell) - origin[0]
        j = math.floor(fy[k] * inv_cell) - origin[1]
        if i < 0 or j < 0 or i >= n or j >= n:
            continue
        if mark[i, j] != stamp:
            mark[i, j] = stamp
            is_leg_cell[i, j] = is_leg[k]
            touched[count] = i * n + j
            count += 1
        elif is_leg[k]:
            is_leg_cell[i, j] = True
    for c in range(count):
        i, j = touched[c] // n, touched[c] % n
        value = grid[i, j] + (-leg_weight if is_leg_cell[i, j] else 1.0)
        grid[i, j] = min(max(value, -max_evidence), max_evidence)


@compiled
def static_people(
    cells: EvidenceGrid,
    leg_fx: NDArray[np.float64],
    leg_fy: NDArray[np.float64],
    left: NDArray[np.int64],
    right: NDArray[np.int64],
    settings: MapSettings,
) -> NDArray[np.bool_]:
    """Return which people are static: every leg's cell holds at least the threshold, shape (p,).

    ``cells`` and ``settings`` may be :func:`legdet.jit.packed`.
    """
    cells, settings = EvidenceGrid(*cells), MapSettings(*settings)  # named again: legdet.jit
    grid, origin, inv_cell, threshold = (
        cells.grid,
        cells.origin,
        settings.inv_cell,
        settings.threshold,
    )
    n = grid.shape[0]
    out = np.empty(left.size, np.bool_)
    for p in range(left.size):
        is_static = True
        for leg in (left[p], right[p]):
            if leg < 0:
                continue
            i = math.floor(leg_fx[leg] * inv_cell) - origin[0]
            j = math.floor(leg_fy[leg] * inv_cell) - origin[1]
            if i < 0 or j < 0 or i >= n or j >= n or grid[i, j] < threshold:
                is_static = False
        out[p] = is_static
    return out


@compiled
def shift_grid(grid: NDArray[np.float64], di: int, dj: int) -> NDArray[np.float64]:
    """Return the grid moved by (-di, -dj) cells: new cell (i, j) is old (i + di, j + dj)."""
    n = grid.shape[0]
    out = np.zeros_like(grid)
    for i in range(max(0, -di), min(n, n - di)):
        for j in range(max(0, -dj), min(n, n - dj)):
            out[i, j] = grid[i + di, j + dj]
    return out


class StaticMap:
    """Evidence of leg-like static clutter in the fixed frame (rules in the module docstring).

    Args:
        config: The ``track`` settings (the ``static_*`` fields).
    """

    def __init__(self, config: TrackConfig) -> None:
        self.config = config
        self._n = max(4, math.ceil(config.static_map_size_m / config.static_cell_m))
        self._inv_cell = 1.0 / config.static_cell_m
        self._settings = packed(
            MapSettings(
                inv_cell=self._inv_cell,
                leg_weight=config.static_leg_weight,
                max_evidence=config.static_max_evidence,
                threshold=config.static_threshold,
            )
        )
        self.reset()

    def reset(self) -> None:
        """Forget everything learned."""
        n = self._n
        self.grid = np.zeros((n, n))
        self._mark = np.zeros((n, n), np.int64)
        self._is_leg_cell = np.zeros((n, n), np.bool_)
        self._origin = np.zeros(2, np.int64)
        self._cells = packed(EvidenceGrid(self.grid, self._mark, self._is_leg_cell, self._origin))
        self._updates = 0
        self._last_pose: NDArray[np.float64] | None = None

    @property
    def n_updates(self) -> int:
        """Number of scans that added evidence (new viewpoints)."""
        return self._updates

    def is_static(
        self,
        leg_fx: NDArray[np.float64],
        leg_fy: NDArray[np.float64],
        left: NDArray[np.int64],
        right: NDArray[np.int64],
    ) -> NDArray[np.bool_]:
        """Return which detected people stand on static clutter.

        Args:
            leg_fx: The scan's legs in the fixed frame, x (m), shape (l,).
            leg_fy: Their y (m).
            left: Each person's first leg index, shape (p,).
            right: The other leg's index or -1.

        Returns:
            One flag per person.
        """
        return static_people(self._cells, leg_fx, leg_fy, left, right, self._settings)

    def is_new_viewpoint(self, pose: NDArray[np.float64]) -> bool:
        """Return whether the laser at ``pose`` has moved or turned enough since the last update.

        The first pose is no new viewpoint: it only places the grid around the laser.
        """
        cfg, last = self.config, self._last_pose
        if last is None:
            self._last_pose = pose.copy()
            self._origin[:] = np.floor(pose[:2] * self._inv_cell).astype(np.int64) - self._n // 2
            return False
        turn = abs(math.remainder(float(pose[2] - last[2]), math.tau))
        travel = math.hypot(float(pose[0] - last[0]), float(pose[1] - last[1]))
        return travel >= cfg.static_min_travel_m or turn >= cfg.static_min_turn_rad

    def update(
        self,
        pose: NDArray[np.float64],
        fx: NDArray[np.float64],
        fy: NDArray[np.float64],
        is_leg: NDArray[np.bool_],
    ) -> None:
        """Add a scan's points seen from a new viewpoint (see :meth:`is_new_viewpoint`).

        Args:
            pose: Laser pose ``(x m, y m, yaw rad)`` in the fixed frame.
            fx: The scan's points in the fixed frame, x (m), shape (m,).
            fy: Their y (m).
            is_leg: Whether each point belongs to a detected leg.
        """
        self._last_pose = pose.copy()
        self._centre(pose)
        self._updates += 1
        add_evidence(self._cells, self._updates, fx, fy, is_leg, self._settings)

    def _centre(self, pose: NDArray[np.float64]) -> None:
        """Shift the grid to centre the laser once it is a quarter of the grid off centre."""
        n = self._n
        want = np.floor(pose[:2] * self._inv_cell).astype(np.int64) - n // 2
        d = want - self._origin
        if max(abs(int(d[0])), abs(int(d[1]))) <= n // 4:
            return
        self.grid[:] = shift_grid(self.grid, int(d[0]), int(d[1]))  # in place: self._cells holds it
        self._mark[:] = 0
        self._origin[:] = want
