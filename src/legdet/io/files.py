"""Read and write scans as plain CSV or NPZ files (layout also in ``docs/formats.md``).

CSV (``.csv``, UTF-8, comma-separated, one row per scan after a header row)::

    stamp,angle_min,angle_increment,range_min,range_max,time_increment,frame_id,r0,r1,...,r{n-1}

Optionally followed by intensity columns ``i0,...,i{n-1}`` (all or none). Angles are in radians,
ranges in metres, stamps and ``time_increment`` in seconds. A range cell that is empty, ``nan``
or ``inf`` is a beam without a return (REP 117). Every row carries its own metadata, but all rows
have the same number of beams. Row numbers in error messages count file lines from 1 (the header
is row 1).

NPZ (``.npz``, a numpy archive, loaded with ``allow_pickle=False``), one array per name:

- ``ranges``: (n_scans, n_beams) float32, metres; NaN/inf for no return.
- ``stamp``: (n_scans,) float64, seconds.
- ``angle_min``, ``angle_increment``, ``range_min``, ``range_max``, ``time_increment``: 0-d
  float64, shared by all scans.
- ``frame_id``: 0-d unicode string, shared by all scans.
- ``intensities`` (optional): (n_scans, n_beams) float32.

Malformed files raise :class:`~legdet.errors.DataFileError` naming the file, row or array, and the
bad value; inconsistent scan fields raise :class:`~legdet.errors.ScanError`.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from legdet.errors import DataFileError, LegdetError, one_line
from legdet.io.atomic import atomic_write
from legdet.sensors.laser import Scan

__all__ = ["CSV_META_COLUMNS", "NPZ_SCALARS", "read_scan_file", "write_scan_file"]

CSV_META_COLUMNS = (
    "stamp",
    "angle_min",
    "angle_increment",
    "range_min",
    "range_max",
    "time_increment",
    "frame_id",
)
"""The leading columns of a CSV scan file, before the range columns ``r0..r{n-1}``."""

NPZ_SCALARS = ("angle_min", "angle_increment", "range_min", "range_max", "time_increment")
"""The 0-d float64 arrays of an NPZ scan file, shared by all its scans."""

_SUFFIXES = (".csv", ".npz")
# A corrupt archive raises almost anything (BadZipFile, zlib.error, EOFError, NotImplementedError
# for an unsupported compression, ValueError...): every exception while reading it is a read
# error, named by the file (a MemoryError too: a flipped length field); only legdet's own errors
# pass unchanged.
_READ_ERRORS: tuple[type[BaseException], ...] = (Exception,)
_PASS: tuple[type[BaseException], ...] = (LegdetError,)


def _suffix(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix not in _SUFFIXES:
        msg = f"{path}: unknown scan file suffix {path.suffix!r}; expected one of .csv, .npz"
        raise DataFileError(msg)
    return suffix


def read_scan_file(path: Path) -> Iterator[Scan]:
    """Yield the scans of a CSV or NPZ scan file, chosen by suffix.

    The file is opened on the first ``next()``, so errors are raised while iterating.

    Args:
        path: A ``.csv`` or ``.npz`` file in the layout of this module.

    Yields:
        The scans in file order.

    Raises:
        DataFileError: If the file is missing, has another suffix, or is malformed.
        ScanError: If a scan's fields are inconsistent.
    """
    path = Path(path)
    suffix = _suffix(path)
    if not path.is_file():
        msg = f"{path}: no such file"
        raise DataFileError(msg)
    if suffix == ".csv":
        yield from _read_csv(path)
    else:
        yield from _read_npz(path)


def write_scan_file(path: Path, scans: Iterable[Scan]) -> None:
    """Write scans to a CSV or NPZ scan file (by suffix), atomically.

    Args:
        path: The ``.csv`` or ``.npz`` file to create or replace.
        scans: At least one scan. All must have the same number of beams, and either all or none
            intensities. For NPZ they must also share angles, range limits, ``time_increment``
            and ``frame_id``.

    Raises:
        DataFileError: If the suffix is unknown, there are no scans, the scans do not fit one
            file as above, or the file cannot be written.
    """
    path = Path(path)
    suffix = _suffix(path)
    items = list(scans)
    if not items:
        msg = f"{path}: no scans to write"
        raise DataFileError(msg)
    _check_same_shape(path, items)
    if suffix == ".csv":
        _write_csv(path, items)
    else:
        _write_npz(path, items)


def _check_same_shape(path: Path, scans: Sequence[Scan]) -> None:
    """Check that all scans have the first one's beam count and intensity presence."""
    n_beams, has_intensities = scans[0].n_beams, scans[0].intensities.size > 0
    for index, scan in enumerate(scans):
        if scan.n_beams != n_beams:
            msg = f"{path}: scan {index} has {scan.n_beams} beams, scan 0 has {n_beams}"
            raise DataFileError(msg)
        if (scan.intensities.size > 0) != has_intensities:
            msg = f"{path}: scan {index} and scan 0 differ in having intensities; need all or none"
            raise DataFileError(msg)


# --- CSV -------------------------------------------------------------------------------------


def _texts(values: NDArray[np.float32]) -> list[str]:
    """Format float32 values with the shortest text that reads back to the same value."""
    texts: list[str] = values.astype(np.str_).tolist()
    return texts


def _write_csv(path: Path, scans: Sequence[Scan]) -> None:
    n_beams, has_intensities = scans[0].n_beams, scans[0].intensities.size > 0
    header = [*CSV_META_COLUMNS, *(f"r{k}" for k in range(n_beams))]
    if has_intensities:
        header += [f"i{k}" for k in range(n_beams)]
    with atomic_write(path) as tmp, tmp.open("w", encoding="utf-8", newline="") as stream:
        writer = csv.writer(stream)
        writer.writerow(header)
        for scan in scans:
            meta = [
                repr(scan.stamp),
                repr(scan.angle_min),
                repr(scan.angle_increment),
                repr(scan.range_min),
                repr(scan.range_max),
                repr(scan.time_increment),
                scan.frame_id,
            ]
            writer.writerow([*meta, *_texts(scan.ranges), *_texts(scan.intensities)])


def _parse_floats(
    path: Path, row: int, names: Sequence[str], cells: Sequence[str]
) -> NDArray[np.float64]:
    """Parse range or intensity cells; an empty cell is NaN.

    Raises:
        DataFileError: Naming the row, column and value of the first non-numeric cell.
    """
    texts = [cell.strip() or "nan" for cell in cells]
    try:
        return np.array(texts, dtype=np.str_).astype(np.float64)
    except ValueError:
        for name, text in zip(names, texts, strict=True):
            try:
                float(text)
            except ValueError:
                msg = (
                    f"{path}: non-numeric value {text!r} in row {row} column {name}; "
                    "expected a number, nan, inf or an empty cell"
                )
                raise DataFileError(msg) from None
        msg = f"{path}: row {row}: cells not readable as numbers; expected numbers, nan or inf"
        raise DataFileError(msg) from None


def _parse_meta(path: Path, row: int, name: str, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        msg = f"{path}: non-numeric value {text!r} in row {row} column {name}; expected a number"
        raise DataFileError(msg) from None
    if not math.isfinite(value):
        msg = f"{path}: value {text!r} in row {row} column {name}; expected a finite number"
        raise DataFileError(msg)
    return value


def _csv_layout(path: Path, header: list[str]) -> tuple[int, bool]:
    """Check the header row; return the beam count and whether intensity columns follow.

    Raises:
        DataFileError: If a column is missing, misplaced or unexpected.
    """
    n_meta = len(CSV_META_COLUMNS)
    for index, name in enumerate(CSV_META_COLUMNS):
        if index >= len(header) or header[index].strip() != name:
            found = header[index].strip() if index < len(header) else "end of header"
            msg = (
                f"{path}: row 1: missing column {name!r} at position {index + 1} "
                f"(found {found!r}); expected header {','.join(CSV_META_COLUMNS)},r0,r1,..."
            )
            raise DataFileError(msg)
    rest = [name.strip() for name in header[n_meta:]]
    n_beams = sum(1 for name in rest if name.startswith("r"))
    if n_beams == 0:
        msg = f"{path}: row 1: missing range columns r0,r1,...; header has none after frame_id"
        raise DataFileError(msg)
    expected = [f"r{k}" for k in range(n_beams)]
    if len(rest) == 2 * n_beams:
        expected += [f"i{k}" for k in range(n_beams)]
    for index, (name, want) in enumerate(zip(rest, expected, strict=False)):
        if name != want:
            msg = f"{path}: row 1: column {n_meta + index + 1} is {name!r}, expected {want!r}"
            raise DataFileError(msg)
    if len(rest) != len(expected):
        msg = (
            f"{path}: row 1: {len(rest) - n_beams} columns after r{n_beams - 1}; expected none "
            f"or the intensities i0..i{n_beams - 1}"
        )
        raise DataFileError(msg)
    return n_beams, len(rest) == 2 * n_beams


def _read_csv(path: Path) -> Iterator[Scan]:
    try:
        with path.open(encoding="utf-8", newline="") as stream:
            yield from _read_csv_rows(path, csv.reader(stream))
    except _PASS:
        raise
    except _READ_ERRORS as err:
        msg = f"{path}: not a readable CSV file: {one_line(str(err)) or type(err).__name__}"
        raise DataFileError(msg) from err


def _read_csv_rows(path: Path, reader: Iterator[list[str]]) -> Iterator[Scan]:
    header = next(reader, None)
    if header is None:
        msg = f"{path}: empty file; expected a header row {','.join(CSV_META_COLUMNS)},r0,..."
        raise DataFileError(msg)
    n_beams, has_intensities = _csv_layout(path, header)
    n_meta = len(CSV_META_COLUMNS)
    width = n_meta + n_beams * (2 if has_intensities else 1)
    range_names = [f"r{k}" for k in range(n_beams)]
    for row, cells in enumerate(reader, start=2):
        if not cells:
            continue  # a blank line
        if len(cells) != width:
            got = len(cells) - n_meta
            msg = (
                f"{path}: wrong number of range cells in row {row}: {max(got, 0)}, expected "
                f"{width - n_meta} ({n_beams} beams{' and intensities' if has_intensities else ''})"
            )
            raise DataFileError(msg)
        meta = {
            name: _parse_meta(path, row, name, cells[index])
            for index, name in enumerate(CSV_META_COLUMNS[:-1])
        }
        ranges = _parse_floats(path, row, range_names, cells[n_meta : n_meta + n_beams])
        intensities = (
            _parse_floats(path, row, [f"i{k}" for k in range(n_beams)], cells[n_meta + n_beams :])
            if has_intensities
            else None
        )
        yield Scan.from_ros(
            ranges,
            angle_min=meta["angle_min"],
            angle_max=meta["angle_min"] + (n_beams - 1) * meta["angle_increment"],
            angle_increment=meta["angle_increment"],
            range_min=meta["range_min"],
            range_max=meta["range_max"],
            stamp=meta["stamp"],
            time_increment=meta["time_increment"],
            frame_id=cells[n_meta - 1],
            intensities=intensities,
            where=f"{path} row {row}",
        )


# --- NPZ -------------------------------------------------------------------------------------


def _write_npz(path: Path, scans: Sequence[Scan]) -> None:
    first = scans[0]
    for index, scan in enumerate(scans):
        for name in (*NPZ_SCALARS, "frame_id"):
            if getattr(scan, name) != getattr(first, name):
                msg = (
                    f"{path}: scan {index} has {name}={getattr(scan, name)!r}, scan 0 has "
                    f"{getattr(first, name)!r}; an NPZ file holds scans that share it"
                )
                raise DataFileError(msg)
    arrays: dict[str, Any] = {
        "ranges": np.stack([scan.ranges for scan in scans]).astype(np.float32),
        "stamp": np.array([scan.stamp for scan in scans], dtype=np.float64),
        "frame_id": np.array(first.frame_id, dtype=np.str_),
    }
    for name in NPZ_SCALARS:
        arrays[name] = np.array(getattr(first, name), dtype=np.float64)
    if first.intensities.size:
        arrays["intensities"] = np.stack([scan.intensities for scan in scans]).astype(np.float32)
    with atomic_write(path) as tmp, tmp.open("wb") as stream:
        np.savez_compressed(stream, **arrays)


def _load_npz(path: Path) -> dict[str, NDArray[Any]]:
    """Load every array of an NPZ file into memory.

    Raises:
        DataFileError: If the file is not a readable NPZ archive.
    """
    try:
        loaded = np.load(path, allow_pickle=False)
        if not isinstance(loaded, np.lib.npyio.NpzFile):
            msg = f"{path}: holds a single .npy array, expected an NPZ archive of named arrays"
            raise DataFileError(msg)
        with loaded as archive:
            return {name: archive[name] for name in archive.files}
    except _PASS:
        raise
    except _READ_ERRORS as err:
        detail = one_line(str(err)) or type(err).__name__
        msg = f"{path}: not a readable NPZ file (truncated or corrupt?): {detail}"
        if "allow_pickle" in detail:  # numpy's hint to unpickle is not for legdet's users
            msg = (
                f"{path}: not a readable NPZ file: not an archive of plain arrays (pickled "
                "Python objects, or what looks like them, are never loaded: unsafe)"
            )
        raise DataFileError(msg) from err


def _require(path: Path, arrays: dict[str, NDArray[Any]], name: str) -> NDArray[Any]:
    if name not in arrays:
        present = ", ".join(sorted(arrays)) or "none"
        msg = f"{path}: missing array {name!r}; arrays present: {present}"
        raise DataFileError(msg)
    return arrays[name]


def _scalar(path: Path, arrays: dict[str, NDArray[Any]], name: str) -> float:
    array = _require(path, arrays, name)
    if array.shape != () or array.dtype.kind not in "fiu":
        msg = (
            f"{path}: array {name!r} has shape {array.shape} dtype {array.dtype}; "
            "expected a 0-d number"
        )
        raise DataFileError(msg)
    return float(array)


def _read_npz(path: Path) -> Iterator[Scan]:
    arrays = _load_npz(path)
    ranges = _require(path, arrays, "ranges")
    if ranges.ndim != 2 or ranges.shape[1] == 0 or ranges.dtype.kind not in "fiu":
        msg = (
            f"{path}: array 'ranges' has shape {ranges.shape} dtype {ranges.dtype}; expected "
            "(n_scans, n_beams) float32 with n_beams > 0"
        )
        raise DataFileError(msg)
    stamp = _require(path, arrays, "stamp")
    if stamp.shape != (ranges.shape[0],) or stamp.dtype.kind not in "fiu":
        msg = (
            f"{path}: array 'stamp' has shape {stamp.shape} dtype {stamp.dtype}; expected "
            f"({ranges.shape[0]},) float64, one per row of 'ranges'"
        )
        raise DataFileError(msg)
    meta = {name: _scalar(path, arrays, name) for name in NPZ_SCALARS}
    frame = _require(path, arrays, "frame_id")
    if frame.shape != () or frame.dtype.kind != "U":
        msg = (
            f"{path}: array 'frame_id' has shape {frame.shape} dtype {frame.dtype}; "
            "expected a 0-d string"
        )
        raise DataFileError(msg)
    intensities = arrays.get("intensities")
    if intensities is not None and (
        intensities.shape != ranges.shape or intensities.dtype.kind not in "fiu"
    ):
        msg = (
            f"{path}: array 'intensities' has shape {intensities.shape} dtype "
            f"{intensities.dtype}; expected {ranges.shape} float32 like 'ranges'"
        )
        raise DataFileError(msg)
    n_beams = ranges.shape[1]
    for index in range(ranges.shape[0]):
        yield Scan.from_ros(
            ranges[index],
            angle_min=meta["angle_min"],
            angle_max=meta["angle_min"] + (n_beams - 1) * meta["angle_increment"],
            angle_increment=meta["angle_increment"],
            range_min=meta["range_min"],
            range_max=meta["range_max"],
            stamp=float(stamp[index]),
            time_increment=meta["time_increment"],
            frame_id=str(frame.item()),
            intensities=None if intensities is None else intensities[index],
            where=f"{path} scan {index}",
        )
