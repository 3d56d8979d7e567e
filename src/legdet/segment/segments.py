"""The ``Segments`` type: the segments of one scan or of a batch of scans, as flat arrays.

Points of all segments are concatenated in segment order; ``offsets`` (CSR style) says where each
segment starts, so segment ``i`` owns points ``offsets[i]:offsets[i + 1]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from legdet.errors import ScanError
from legdet.jit import compiled

__all__ = ["Segments"]


def _frozen(array: NDArray[np.generic], dtype: type[np.generic]) -> NDArray[np.generic]:
    out = np.array(array, dtype=dtype, copy=True)
    out.flags.writeable = False
    return out


@compiled
def _offsets_ok(offsets: NDArray[np.int64], n_points: int) -> bool:
    if offsets.size < 1 or offsets[0] != 0 or offsets[-1] != n_points:
        return False
    for i in range(offsets.size - 1):  # noqa: SIM110 - numba compiles loops, not all()
        if offsets[i + 1] <= offsets[i]:
            return False
    return True


@compiled
def _centroids(
    x: NDArray[np.float64], y: NDArray[np.float64], offsets: NDArray[np.int64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Mean point of each segment (points segment after segment, ``offsets`` their starts)."""
    n = offsets.size - 1
    cx, cy = np.zeros(max(n, 0)), np.zeros(max(n, 0))
    for i in range(n):
        a, b = offsets[i], offsets[i + 1]
        for k in range(a, b):
            cx[i] += x[k]
            cy[i] += y[k]
        cx[i] /= b - a
        cy[i] /= b - a
    return cx, cy


@dataclass(frozen=True)
class Segments:
    """Segments of one or more scans.

    Attributes:
        x: x of every point in the laser frame (m), shape (n_points,), segment after segment.
        y: y of every point (m), shape (n_points,).
        beam: Beam index of every point in its scan, shape (n_points,). Within a segment the
            points follow the scan direction; a segment across the seam of a 360-degree scan runs
            from the last beams to the first.
        offsets: Start of each segment in the point arrays, shape (n_segments + 1,).
        scan_index: Index of the scan (in the batch) that each segment belongs to, (n_segments,).
        occluded_before: Per segment, True unless the beam just before its first point returned a
            range farther than that point (so the object may go on, hidden or past the scan edge).
        occluded_after: The same for the beam just after its last point.
    """

    x: NDArray[np.float64]
    y: NDArray[np.float64]
    beam: NDArray[np.int32]
    offsets: NDArray[np.int64]
    scan_index: NDArray[np.int64]
    occluded_before: NDArray[np.bool_]
    occluded_after: NDArray[np.bool_]

    def __post_init__(self) -> None:
        for name, dtype in (
            ("x", np.float64),
            ("y", np.float64),
            ("beam", np.int32),
            ("offsets", np.int64),
            ("scan_index", np.int64),
            ("occluded_before", np.bool_),
            ("occluded_after", np.bool_),
        ):
            object.__setattr__(self, name, _frozen(getattr(self, name), dtype))
        n_points = self.x.size
        if self.y.size != n_points or self.beam.size != n_points:
            msg = (
                f"segments: x, y, beam differ in length "
                f"({n_points}, {self.y.size}, {self.beam.size})"
            )
            raise ScanError(msg)
        if not _offsets_ok(self.offsets, n_points):
            msg = (
                f"segments: offsets must rise strictly from 0 to {n_points} (every segment "
                f"has a point), got {self.offsets[:4]}...{self.offsets[-2:]}"
            )
            raise ScanError(msg)
        n = self.offsets.size - 1
        for name in ("scan_index", "occluded_before", "occluded_after"):
            if getattr(self, name).size != n:
                msg = f"segments: {name} has {getattr(self, name).size} values for {n} segments"
                raise ScanError(msg)

    @classmethod
    def from_kernel(
        cls,
        beam: NDArray[np.int32],
        xy: NDArray[np.float64],
        offsets: NDArray[np.int64],
        occluded: NDArray[np.bool_],
    ) -> Segments:
        """Wrap the fresh arrays of the segmentation kernel without copying them.

        The kernel's arrays are new, of the right types and consistent by construction, so the
        checks and copies of ``__post_init__`` (which cost more than the kernel itself) are
        skipped; the arrays are made read-only.

        Args:
            beam: Beam index per point (n_points,).
            xy: x and y per point (2, n_points).
            offsets: Segment starts (n_segments + 1,).
            occluded: Occluded-before and occluded-after flags (2, n_segments).

        Returns:
            The segments of one scan (``scan_index`` 0).
        """
        scan_index = np.zeros(offsets.size - 1, np.int64)
        for array in (beam, xy, offsets, occluded, scan_index):
            array.setflags(write=False)
        self = object.__new__(cls)
        self.__dict__.update(
            x=xy[0],
            y=xy[1],
            beam=beam,
            offsets=offsets,
            scan_index=scan_index,
            occluded_before=occluded[0],
            occluded_after=occluded[1],
        )
        return self

    @classmethod
    def empty(cls) -> Segments:
        """Return a batch with no segment."""
        return cls(
            x=np.zeros(0),
            y=np.zeros(0),
            beam=np.zeros(0, np.int32),
            offsets=np.zeros(1, np.int64),
            scan_index=np.zeros(0, np.int64),
            occluded_before=np.zeros(0, bool),
            occluded_after=np.zeros(0, bool),
        )

    @classmethod
    def concatenate(cls, parts: list[Segments], scan_indices: list[int]) -> Segments:
        """Join the segments of several scans into one batch.

        Args:
            parts: Segments of each scan (each with scan_index 0).
            scan_indices: Index in the batch of the scan of each part.

        Returns:
            One batch whose ``scan_index`` holds ``scan_indices``.
        """
        if not parts:
            return cls.empty()
        sizes = np.array([p.x.size for p in parts], np.int64)
        starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
        offsets = np.concatenate(
            [[0]] + [p.offsets[1:] + s for p, s in zip(parts, starts, strict=True)]
        )
        return cls(
            x=np.concatenate([p.x for p in parts]),
            y=np.concatenate([p.y for p in parts]),
            beam=np.concatenate([p.beam for p in parts]),
            offsets=offsets,
            scan_index=np.concatenate(
                [p.scan_index + i for p, i in zip(parts, scan_indices, strict=True)]
            ),
            occluded_before=np.concatenate([p.occluded_before for p in parts]),
            occluded_after=np.concatenate([p.occluded_after for p in parts]),
        )

    @property
    def n_segments(self) -> int:
        """Number of segments."""
        return int(self.offsets.size - 1)

    @property
    def sizes(self) -> NDArray[np.int64]:
        """Number of points of each segment, shape (n_segments,)."""
        return np.diff(self.offsets)

    def centroids(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Mean point of each segment in the laser frame (m).

        Returns:
            x and y of the centroids, each of shape (n_segments,).
        """
        return _centroids(self.x, self.y, self.offsets)

    def points_of(self, i: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Points of segment ``i`` (for plots and tests; hot paths use the flat arrays).

        Args:
            i: Segment index.

        Returns:
            x and y of its points.
        """
        a, b = int(self.offsets[i]), int(self.offsets[i + 1])
        return self.x[a:b], self.y[a:b]
