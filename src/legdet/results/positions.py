"""People positions per scan, for evaluation: predictions from files, ground truth from CSV or bags.

:class:`ScanPositions` holds the positions of many scans as flat arrays plus offsets: scan ``k``
owns rows ``offsets[k]:offsets[k + 1]`` of ``xy``, ``score`` and ``ids``. Every listed scan
counts, also one with no positions (nobody there, or nothing detected). Which prediction scans a
ground truth covers is decided when the two are paired (:func:`legdet.evaluate.truth.align`: by
default every prediction scan, one the ground truth does not list having nobody in it).

Readers:

- :func:`read_predictions`: the ``.jsonl`` or ``.csv`` files of ``legdet detect`` / ``legdet
  track`` (docs/formats.md), either the people (``kind="person"``, ids are the person's index in
  its scan) or the tracks (``kind="track"``, ids are track ids); the score is the probability.
- :func:`read_truth_csv`: ground truth as CSV with the header ``scan_index,stamp,person_id,x,y``
  (laser frame, metres, seconds); one row per person and scan, and a row with ``person_id``,
  ``x`` and ``y`` empty for a scan with nobody in it.
- :func:`legdet.evaluate.truth.read_truth_bag`: ground truth from a bag topic of
  ``geometry_msgs/PoseArray``; :mod:`legdet.evaluate.truth` also pairs predictions with ground
  truth.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from legdet.errors import DataFileError

__all__ = [
    "PREDICTION_CSV_HEADER",
    "TRUTH_CSV_HEADER",
    "Kind",
    "ScanPositions",
    "read_predictions",
    "read_truth_csv",
]

Kind = Literal["person", "track"]

PREDICTION_CSV_HEADER = [
    *("scan_index", "stamp", "frame_id", "kind", "id", "x", "y", "probability", "vx", "vy")
]
TRUTH_CSV_HEADER = ["scan_index", "stamp", "person_id", "x", "y"]


@dataclass(frozen=True)
class ScanPositions:
    """Positions of people in many scans (laser frame), flat with offsets.

    Attributes:
        scan_index: Index of each scan, unique, shape (n_scans,).
        stamp: Time of each scan (s), shape (n_scans,); 0 when unknown.
        offsets: Scan ``k`` owns rows ``offsets[k]:offsets[k + 1]``, shape (n_scans + 1,).
        xy: Positions (m), shape (n, 2).
        score: Confidence of each position in [0, 1] (1 for ground truth), shape (n,).
        ids: Identity of each position: person or track id, shape (n,).
    """

    scan_index: NDArray[np.int64]
    stamp: NDArray[np.float64]
    offsets: NDArray[np.int64]
    xy: NDArray[np.float64]
    score: NDArray[np.float64]
    ids: NDArray[np.int64]

    def __post_init__(self) -> None:
        arrays: dict[str, tuple[type[np.generic], int]] = {
            "scan_index": (np.int64, 1),
            "stamp": (np.float64, 1),
            "offsets": (np.int64, 1),
            "xy": (np.float64, 2),
            "score": (np.float64, 1),
            "ids": (np.int64, 1),
        }
        for name, (dtype, ndim) in arrays.items():
            array = np.array(getattr(self, name), dtype=dtype, copy=True)
            if name == "xy":
                array = array.reshape(-1, 2)
            if array.ndim != ndim:
                msg = f"positions.{name}: expected {ndim} dimensions, got shape {array.shape}"
                raise DataFileError(msg)
            if array.dtype.kind == "f" and not np.isfinite(array).all():
                msg = f"positions.{name}: values must be finite"
                raise DataFileError(msg)
            array.setflags(write=False)
            object.__setattr__(self, name, array)
        n_scans, n = self.scan_index.size, self.xy.shape[0]
        o = self.offsets
        if (
            self.stamp.size != n_scans
            or o.size != n_scans + 1
            or o[0] != 0
            or o[-1] != n
            or (np.diff(o) < 0).any()
        ):
            msg = (
                f"positions: {n_scans} scans, {self.stamp.size} stamps, {o.size} offsets and {n} "
                "positions do not fit (offsets from 0 to n, non-decreasing, one more than scans)"
            )
            raise DataFileError(msg)
        if self.score.size != n or self.ids.size != n:
            msg = f"positions: {n} positions but {self.score.size} scores and {self.ids.size} ids"
            raise DataFileError(msg)
        if np.unique(self.scan_index).size != n_scans:
            msg = "positions: scan indices repeat; each scan must be listed once"
            raise DataFileError(msg)

    @property
    def n_scans(self) -> int:
        """Number of scans."""
        return int(self.scan_index.size)

    @property
    def n(self) -> int:
        """Number of positions in all scans."""
        return int(self.xy.shape[0])

    @property
    def counts(self) -> NDArray[np.int64]:
        """Positions per scan, shape (n_scans,)."""
        return np.diff(self.offsets)

    @property
    def scan_of(self) -> NDArray[np.int64]:
        """Scan (0..n_scans-1, not scan index) of each position, shape (n,)."""
        return np.repeat(np.arange(self.n_scans, dtype=np.int64), self.counts)

    def of(self, k: int) -> slice:
        """Rows of the ``k``-th scan (0..n_scans-1)."""
        return slice(int(self.offsets[k]), int(self.offsets[k + 1]))

    def select(self, scans: ArrayLike) -> ScanPositions:
        """Return the given scans (0..n_scans-1), in the given order."""
        rows = np.asarray(scans, np.int64).reshape(-1)
        counts = self.counts[rows]
        starts = self.offsets[rows]
        first = np.repeat(np.cumsum(counts) - counts, counts)
        take = np.repeat(starts, counts) + np.arange(int(counts.sum())) - first
        return ScanPositions(
            scan_index=self.scan_index[rows],
            stamp=self.stamp[rows],
            offsets=np.concatenate([[0], np.cumsum(counts)]),
            xy=self.xy[take],
            score=self.score[take],
            ids=self.ids[take],
        )

    def keep(self, mask: ArrayLike) -> ScanPositions:
        """Return the positions where ``mask`` (shape (n,)) is true; every scan stays listed."""
        rows = np.asarray(mask, bool).reshape(-1)
        if rows.size != self.n:
            msg = f"positions.keep: mask of {rows.size} entries for {self.n} positions"
            raise DataFileError(msg)
        counts = np.bincount(self.scan_of[rows], minlength=self.n_scans)
        return ScanPositions(
            scan_index=self.scan_index,
            stamp=self.stamp,
            offsets=np.concatenate([[0], np.cumsum(counts)]),
            xy=self.xy[rows],
            score=self.score[rows],
            ids=self.ids[rows],
        )

    @classmethod
    def from_scans(
        cls,
        scan_index: Sequence[int],
        stamp: Sequence[float],
        xy: Sequence[ArrayLike],
        score: Sequence[ArrayLike] | None = None,
        ids: Sequence[ArrayLike] | None = None,
    ) -> ScanPositions:
        """Build from one array per scan.

        Args:
            scan_index: Index of each scan.
            stamp: Time of each scan (s).
            xy: Positions of each scan, shape (k, 2) (m).
            score: Scores of each scan, shape (k,); None gives 1.
            ids: Ids of each scan, shape (k,); None gives 0..k-1 per scan.

        Returns:
            The positions.
        """
        points = [np.asarray(p, np.float64).reshape(-1, 2) for p in xy]
        counts = [p.shape[0] for p in points]
        scores = score if score is not None else [np.ones(c) for c in counts]
        names = ids if ids is not None else [np.arange(c) for c in counts]
        return cls(
            scan_index=np.asarray(scan_index, np.int64),
            stamp=np.asarray(stamp, np.float64),
            offsets=np.concatenate([[0], np.cumsum(counts, dtype=np.int64)]),
            xy=np.concatenate(points) if points else np.zeros((0, 2)),
            score=np.concatenate([np.asarray(s, np.float64).reshape(-1) for s in scores])
            if counts
            else np.zeros(0),
            ids=np.concatenate([np.asarray(i, np.int64).reshape(-1) for i in names])
            if counts
            else np.zeros(0, np.int64),
        )


class _Builder:
    """Collect positions scan by scan, in file order, then sort the scans by index."""

    def __init__(self) -> None:
        self.stamp: dict[int, float] = {}
        self.rows: dict[int, list[tuple[float, float, float, int]]] = {}

    def scan(self, index: int, stamp: float, where: str) -> None:
        known = self.stamp.setdefault(index, stamp)
        if known != stamp:
            msg = f"{where}: scan {index} has stamp {stamp}, earlier {known}"
            raise DataFileError(msg)
        self.rows.setdefault(index, [])

    def add(self, index: int, row: tuple[float, float, float, int]) -> None:
        self.rows[index].append(row)

    def build(self) -> ScanPositions:
        order = sorted(self.stamp)
        rows = [np.array(self.rows[k], np.float64).reshape(-1, 4) for k in order]
        return ScanPositions.from_scans(
            order,
            [self.stamp[k] for k in order],
            [r[:, :2] for r in rows],
            [r[:, 2] for r in rows],
            [r[:, 3].astype(np.int64) for r in rows],
        )


def _number(where: str, name: str, value: Any, kind: type[int] | type[float]) -> Any:  # noqa: ANN401
    try:
        number = kind(value)
    except (TypeError, ValueError) as err:
        msg = f"{where}: {name} {value!r} is not a {kind.__name__}"
        raise DataFileError(msg) from err
    if kind is float and not np.isfinite(number):
        msg = f"{where}: {name} {value!r} is not finite"
        raise DataFileError(msg)
    return number


def _lines(path: Path) -> Iterable[tuple[int, str]]:
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        msg = f"{path}: cannot read: {err}"
        raise DataFileError(msg) from err
    return enumerate(text.splitlines(), start=1)


def _read_jsonl(path: Path, kind: Kind) -> ScanPositions:
    builder = _Builder()
    key = "people" if kind == "person" else "tracks"
    has_key = False
    for line, text in _lines(path):
        if not text.strip():
            continue
        where = f"{path}:{line}"
        try:
            record = json.loads(text)
            index = _number(where, "scan_index", record["scan_index"], int)
            stamp = _number(where, "stamp", record["stamp"], float)
            has_key = has_key or key in record
            items = record.get(key, [])
            builder.scan(index, stamp, where)
            for i, item in enumerate(items):
                x = _number(where, f"{key}[{i}].x", item["x"], float)
                y = _number(where, f"{key}[{i}].y", item["y"], float)
                p = _number(where, f"{key}[{i}].probability", item["probability"], float)
                name = i if kind == "person" else _number(where, f"{key}[{i}].id", item["id"], int)
                builder.add(index, (x, y, p, name))
        except json.JSONDecodeError as err:
            msg = f"{where}: not JSON: {err.msg}"
            raise DataFileError(msg) from err
        except (KeyError, TypeError, AttributeError) as err:
            msg = f"{where}: expected an object with scan_index, stamp and {key} entries: {err!r}"
            raise DataFileError(msg) from err
    if kind == "track" and not has_key:
        raise _no_tracks(path)
    return builder.build()


def _no_tracks(path: Path) -> DataFileError:
    return DataFileError(
        f"{path}: no tracks in it (legdet detect writes none, legdet track does); score its "
        "people with --kind person"
    )


def _csv_rows(path: Path, header: list[str]) -> Iterable[tuple[str, dict[str, str]]]:
    rows = csv.reader(text for _, text in _lines(path))
    first = next(rows, None)
    if first is None or [c.strip() for c in first] != header:
        msg = f"{path}: header {first}; expected {','.join(header)}"
        raise DataFileError(msg)
    for line, row in enumerate(rows, start=2):
        if not row:
            continue
        if len(row) != len(header):
            msg = f"{path}:{line}: {len(row)} cells; expected {len(header)} ({','.join(header)})"
            raise DataFileError(msg)
        yield f"{path}:{line}", dict(zip(header, (c.strip() for c in row), strict=True))


def _read_csv(path: Path, kind: Kind) -> ScanPositions:
    builder = _Builder()
    n_kind = 0
    for where, row in _csv_rows(path, PREDICTION_CSV_HEADER):
        index = _number(where, "scan_index", row["scan_index"], int)
        builder.scan(index, _number(where, "stamp", row["stamp"], float), where)
        if row["kind"] == kind:
            n_kind += 1
            builder.add(
                index,
                (
                    _number(where, "x", row["x"], float),
                    _number(where, "y", row["y"], float),
                    _number(where, "probability", row["probability"], float),
                    _number(where, "id", row["id"], int),
                ),
            )
    if kind == "track" and not n_kind:
        raise _no_tracks(path)
    return builder.build()


def read_predictions(path: Path, kind: Kind = "person") -> ScanPositions:
    """Read the people or the tracks of a ``legdet detect`` / ``legdet track`` output file.

    Args:
        path: A ``.jsonl`` or ``.csv`` file (docs/formats.md).
        kind: ``person`` (the detected people; ids are their index in the scan) or ``track``
            (the confirmed tracks; ids are track ids).

    Returns:
        Every scan of the file, sorted by scan index; scores are the probabilities.

    Raises:
        DataFileError: If the file cannot be read, has another suffix, a line or row is
            malformed (the message names the line), or ``kind`` is ``track`` and the file has
            no tracks (a ``legdet detect`` output).
    """
    path = Path(path)
    if path.suffix == ".jsonl":
        positions = _read_jsonl(path, kind)
    elif path.suffix == ".csv":
        positions = _read_csv(path, kind)
    else:
        msg = f"{path}: predictions must be .jsonl or .csv (as legdet detect writes them)"
        raise DataFileError(msg)
    if positions.n and (positions.score.min() < 0.0 or positions.score.max() > 1.0):
        low, high = positions.score.min(), positions.score.max()
        msg = f"{path}: probabilities must lie in [0, 1], got {low}..{high}"
        raise DataFileError(msg)
    return positions


def read_truth_csv(path: Path) -> ScanPositions:
    """Read ground-truth people positions from CSV (``scan_index,stamp,person_id,x,y``).

    Positions are in the laser frame (m), stamps in seconds. A row with ``person_id``, ``x``
    and ``y`` all empty lists a scan with nobody in it.

    Args:
        path: The CSV file.

    Returns:
        Every scan of the file, sorted by scan index; scores are 1, ids the person ids.

    Raises:
        DataFileError: If the file cannot be read or a row is malformed.
    """
    path = Path(path)
    builder = _Builder()
    for where, row in _csv_rows(path, TRUTH_CSV_HEADER):
        index = _number(where, "scan_index", row["scan_index"], int)
        builder.scan(index, _number(where, "stamp", row["stamp"], float), where)
        if row["person_id"] == row["x"] == row["y"] == "":
            continue
        builder.add(
            index,
            (
                _number(where, "x", row["x"], float),
                _number(where, "y", row["y"], float),
                1.0,
                _number(where, "person_id", row["person_id"], int),
            ),
        )
    return builder.build()
