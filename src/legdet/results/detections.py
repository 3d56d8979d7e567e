"""What detection returns for one scan: legs, people, and where they came from.

Positions are in the laser frame (REP 103, metres), probabilities in [0, 1]. Arrays are read-only.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from legdet.errors import LegdetError

_T = TypeVar("_T")

__all__ = ["LEG_DTYPE", "PERSON_DTYPE", "Detections", "Legs", "People"]

LEG_DTYPE = np.dtype([("x", "<f8"), ("y", "<f8"), ("probability", "<f4"), ("segment", "<i8")])
"""Record layout of :meth:`Legs.as_records`: the fields of :class:`Legs`."""
PERSON_DTYPE = np.dtype(
    [
        ("x", "<f8"),
        ("y", "<f8"),
        ("probability", "<f4"),
        ("left_leg", "<i8"),
        ("right_leg", "<i8"),
    ]
)
"""Record layout of :meth:`People.as_records`: the fields of :class:`People`."""


def _records(dtype: np.dtype[Any], columns: list[NDArray[Any]]) -> np.recarray[Any, Any]:
    return np.rec.fromarrays(columns, dtype=dtype)


def _dicts(records: np.recarray[Any, Any]) -> list[dict[str, Any]]:
    names = records.dtype.names or ()
    return [dict(zip(names, row, strict=True)) for row in records.tolist()]


def _frozen(
    value: object, dtype: type[np.generic], shape: tuple[int, ...], what: str
) -> NDArray[np.generic]:
    array = np.array(value, dtype=dtype, copy=True)
    if array.shape != shape:
        msg = f"{what}: expected shape {shape}, got {array.shape}"
        raise LegdetError(msg)
    if array.dtype.kind == "f" and not np.isfinite(array).all():
        msg = f"{what}: values must be finite"
        raise LegdetError(msg)
    array.setflags(write=False)
    return array


def _check_probability(p: NDArray[np.generic], what: str) -> None:
    if p.size and (p.min() < 0.0 or p.max() > 1.0):
        msg = f"{what}: probabilities must lie in [0, 1], got {p.min()}..{p.max()}"
        raise LegdetError(msg)


def _wrap(
    cls: type[_T], bases: tuple[NDArray[np.generic], ...], fields: Callable[[], dict[str, object]]
) -> _T:
    """Make an instance from fresh, valid arrays without the copies and checks of __post_init__.

    The ``bases`` are made read-only first, and only then does ``fields`` take the fields from
    them (views of a read-only array are read-only): one flag per base, not per field.
    """
    for base in bases:
        base.setflags(write=False)
    self = object.__new__(cls)
    self.__dict__.update(fields())
    return self


@dataclass(frozen=True)
class Legs:
    """The segments of one scan classified as legs (those at or above the leg threshold).

    Attributes:
        x: Segment centroid x in the laser frame (m), shape (n,).
        y: Segment centroid y (m), shape (n,).
        probability: Classifier probability of a leg, float32 in [0, 1], shape (n,).
        segment: Index of the leg's segment among the scan's segments, shape (n,).
    """

    x: NDArray[np.float64]
    y: NDArray[np.float64]
    probability: NDArray[np.float32]
    segment: NDArray[np.int64]

    def __post_init__(self) -> None:
        n = (int(np.size(self.x)),)
        object.__setattr__(self, "x", _frozen(self.x, np.float64, n, "legs.x"))
        object.__setattr__(self, "y", _frozen(self.y, np.float64, n, "legs.y"))
        p = _frozen(self.probability, np.float32, n, "legs.probability")
        _check_probability(p, "legs.probability")
        object.__setattr__(self, "probability", p)
        object.__setattr__(self, "segment", _frozen(self.segment, np.int64, n, "legs.segment"))

    @property
    def n(self) -> int:
        """Number of legs."""
        return int(self.x.size)

    def as_records(self) -> np.recarray[Any, Any]:
        """Return the legs as a numpy record array of :data:`LEG_DTYPE`, one record per leg.

        A copy (writeable): ``records.x``, ``records[0]["probability"]``, or straight into pandas.
        """
        return _records(LEG_DTYPE, [self.x, self.y, self.probability, self.segment])

    def as_dicts(self) -> list[dict[str, Any]]:
        """Return the legs as plain Python: a dict ``x, y, probability, segment`` per leg."""
        return _dicts(self.as_records())

    @classmethod
    def empty(cls) -> Legs:
        """Return no legs."""
        return cls(np.zeros(0), np.zeros(0), np.zeros(0, np.float32), np.zeros(0, np.int64))

    @classmethod
    def from_kernel(
        cls,
        xy: NDArray[np.float64],
        probability: NDArray[np.float32],
        segment: NDArray[np.int64],
    ) -> Legs:
        """Wrap fresh arrays of the detector without copying or checking them.

        The detector's arrays are new, of the right types and lengths, finite and in range by
        construction; the checks of ``__post_init__`` would cost more than detection itself
        (as with :meth:`legdet.segment.Segments.from_kernel`). The arrays are made read-only;
        ``x`` and ``y`` are the rows of ``xy``. The result equals ``Legs(xy[0], xy[1],
        probability, segment)``.

        Args:
            xy: Leg x and y (m), float64 (2, n), C order.
            probability: Leg probability, float32 (n,) in [0, 1].
            segment: Segment index, int64 (n,).

        Returns:
            The legs.
        """
        return _wrap(
            cls,
            (xy, probability, segment),
            lambda: {"x": xy[0], "y": xy[1], "probability": probability, "segment": segment},
        )


@dataclass(frozen=True)
class People:
    """People of one scan: pairs of legs, or single legs whose partner is hidden.

    Attributes:
        x: Person position x in the laser frame (m), shape (n,): the midpoint of the two legs, or
            the single leg's position.
        y: Person position y (m), shape (n,).
        probability: Probability of a person, float32 in [0, 1], shape (n,).
        left_leg: Index into the scan's :class:`Legs` of one leg, shape (n,).
        right_leg: Index of the other leg, or -1 for a person seen on one leg.
    """

    x: NDArray[np.float64]
    y: NDArray[np.float64]
    probability: NDArray[np.float32]
    left_leg: NDArray[np.int64]
    right_leg: NDArray[np.int64]

    def __post_init__(self) -> None:
        n = (int(np.size(self.x)),)
        object.__setattr__(self, "x", _frozen(self.x, np.float64, n, "people.x"))
        object.__setattr__(self, "y", _frozen(self.y, np.float64, n, "people.y"))
        p = _frozen(self.probability, np.float32, n, "people.probability")
        _check_probability(p, "people.probability")
        object.__setattr__(self, "probability", p)
        for name in ("left_leg", "right_leg"):
            object.__setattr__(
                self, name, _frozen(getattr(self, name), np.int64, n, f"people.{name}")
            )

    @property
    def n(self) -> int:
        """Number of people."""
        return int(self.x.size)

    def as_records(self) -> np.recarray[Any, Any]:
        """Return the people as a numpy record array of :data:`PERSON_DTYPE`, one per person.

        A copy (writeable); ``right_leg`` is -1 for a person seen on one leg.
        """
        columns: list[NDArray[Any]] = [
            self.x,
            self.y,
            self.probability,
            self.left_leg,
            self.right_leg,
        ]
        return _records(PERSON_DTYPE, columns)

    def as_dicts(self) -> list[dict[str, Any]]:
        """Return the people as plain Python: ``x, y, probability, left_leg, right_leg`` each."""
        return _dicts(self.as_records())

    @classmethod
    def empty(cls) -> People:
        """Return nobody."""
        z = np.zeros(0, np.int64)
        return cls(np.zeros(0), np.zeros(0), np.zeros(0, np.float32), z, z)

    @classmethod
    def from_kernel(
        cls,
        xy: NDArray[np.float64],
        probability: NDArray[np.float32],
        legs: NDArray[np.int64],
    ) -> People:
        """Wrap fresh arrays of the leg pairing without copying or checking them.

        As :meth:`Legs.from_kernel`: the arrays must be new, of the field types and one length,
        finite, with probabilities in [0, 1]. They are made read-only. The result equals
        ``People(xy[0], xy[1], probability, legs[0], legs[1])``.

        Args:
            xy: Person x and y (m), float64 (2, n), C order.
            probability: Person probability, float32 (n,) in [0, 1].
            legs: One leg's index, and the other leg's index or -1, int64 (2, n), C order.

        Returns:
            The people.
        """
        return _wrap(
            cls,
            (xy, probability, legs),
            lambda: {
                "x": xy[0],
                "y": xy[1],
                "probability": probability,
                "left_leg": legs[0],
                "right_leg": legs[1],
            },
        )


@dataclass(frozen=True)
class Detections:
    """Everything detected in one scan.

    Attributes:
        stamp: Scan time (s).
        frame_id: Laser frame of the positions.
        scan_index: Index of the scan in its recording or stream.
        n_segments: Number of segments the scan was cut into.
        legs: The legs.
        people: The people.
    """

    stamp: float
    frame_id: str
    scan_index: int
    n_segments: int
    legs: Legs
    people: People

    def as_dict(self) -> dict[str, Any]:
        """Return everything as plain Python (str, int, float, lists, dicts), e.g. for JSON.

        Keys: ``stamp``, ``frame_id``, ``scan_index``, ``n_segments``, ``legs`` (a list of
        :meth:`Legs.as_dicts`) and ``people`` (:meth:`People.as_dicts`). Probabilities are the
        float32 values as Python floats.
        """
        return {
            "stamp": float(self.stamp),
            "frame_id": str(self.frame_id),
            "scan_index": int(self.scan_index),
            "n_segments": int(self.n_segments),
            "legs": self.legs.as_dicts(),
            "people": self.people.as_dicts(),
        }
