"""What the tracker returns after each scan: the people it follows, with ids.

Positions and velocities are in the laser frame of the latest scan (REP 103, metres, m/s).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from legdet.errors import LegdetError

__all__ = ["Tracks"]


@dataclass(frozen=True)
class Tracks:
    """The confirmed tracks after one scan.

    Attributes:
        stamp: Scan time (s).
        frame_id: Laser frame of the positions.
        scan_index: Index of the scan.
        track_id: Id of each track, unique over the tracker's life, shape (n,).
        x: Position x (m), shape (n,).
        y: Position y (m), shape (n,).
        vx: Velocity x (m/s), shape (n,).
        vy: Velocity y (m/s), shape (n,).
        probability: Confidence that the track is a person, float32 in [0, 1], shape (n,).
        covariance: Position covariance (m^2), shape (n, 2, 2).
        age: Scans since the track was started, shape (n,).
        misses: Consecutive scans without a matching detection, shape (n,).
    """

    stamp: float
    frame_id: str
    scan_index: int
    track_id: NDArray[np.int64]
    x: NDArray[np.float64]
    y: NDArray[np.float64]
    vx: NDArray[np.float64]
    vy: NDArray[np.float64]
    probability: NDArray[np.float32]
    covariance: NDArray[np.float64]
    age: NDArray[np.int64]
    misses: NDArray[np.int64]

    def __post_init__(self) -> None:
        n = int(np.size(self.track_id))
        kinds: dict[str, tuple[type[np.generic], tuple[int, ...]]] = {
            "track_id": (np.int64, (n,)),
            "x": (np.float64, (n,)),
            "y": (np.float64, (n,)),
            "vx": (np.float64, (n,)),
            "vy": (np.float64, (n,)),
            "probability": (np.float32, (n,)),
            "covariance": (np.float64, (n, 2, 2)),
            "age": (np.int64, (n,)),
            "misses": (np.int64, (n,)),
        }
        for name, (dtype, shape) in kinds.items():
            array = np.array(getattr(self, name), dtype=dtype, copy=True).reshape(shape)
            if array.dtype.kind == "f" and not np.isfinite(array).all():
                msg = f"tracks.{name}: values must be finite"
                raise LegdetError(msg)
            array.setflags(write=False)
            object.__setattr__(self, name, array)
        p = self.probability
        if p.size and (p.min() < 0.0 or p.max() > 1.0):
            msg = f"tracks.probability: must lie in [0, 1], got {p.min()}..{p.max()}"
            raise LegdetError(msg)
        if np.unique(self.track_id).size != n:
            msg = f"tracks.track_id: ids repeat: {self.track_id.tolist()}"
            raise LegdetError(msg)

    @property
    def n(self) -> int:
        """Number of tracks."""
        return int(self.track_id.size)

    @classmethod
    def from_kernel(
        cls,
        stamp: float,
        frame_id: str,
        scan_index: int,
        state: NDArray[np.float64],
        probability: NDArray[np.float32],
        covariance: NDArray[np.float64],
        counts: NDArray[np.int64],
    ) -> Tracks:
        """Wrap the fresh arrays of the tracker's kernel without copying or checking them.

        The tracker's arrays (:func:`legdet.track.state.report`) are new, of the field types and
        one length, finite, with probabilities in [0, 1] and unique ids, by construction; the
        checks of ``__post_init__`` would cost more than the tracking itself. The arrays are
        made read-only first, then the fields are taken as their rows: the result equals
        ``Tracks(stamp, frame_id, scan_index, counts[0], *state, probability, covariance,
        counts[1], counts[2])``.

        Args:
            stamp: Scan time (s).
            frame_id: Laser frame.
            scan_index: Index of the scan.
            state: x, y (m), vx, vy (m/s), float64 (4, n), C order.
            probability: Track probabilities, float32 (n,) in [0, 1].
            covariance: Position covariances (m^2), float64 (n, 2, 2).
            counts: Track ids, ages and misses, int64 (3, n), C order.

        Returns:
            The tracks.
        """
        for array in (state, probability, covariance, counts):
            array.setflags(write=False)
        self = object.__new__(cls)
        self.__dict__.update(
            stamp=stamp,
            frame_id=frame_id,
            scan_index=scan_index,
            track_id=counts[0],
            x=state[0],
            y=state[1],
            vx=state[2],
            vy=state[3],
            probability=probability,
            covariance=covariance,
            age=counts[1],
            misses=counts[2],
        )
        return self
