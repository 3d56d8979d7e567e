"""The calibration file: one JSON document with a camera, its extrinsics and their errors.

The format is documented in ``docs/formats.md`` ("Camera calibration files"). Also here: the
CSV of laser-camera correspondences that ``legdet calibrate extrinsics`` reads.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any, NoReturn

import numpy as np
from numpy.typing import NDArray

from legdet.errors import ConfigError, DataFileError
from legdet.io.atomic import atomic_write
from legdet.sensors.camera import MAX_IMAGE_SIDE_PX, Calibration, Camera, Extrinsics
from legdet.version import legdet_version

__all__ = [
    "CALIBRATION_FORMAT",
    "CALIBRATION_FORMAT_VERSION",
    "CORRESPONDENCE_COLUMNS",
    "read_calibration",
    "read_correspondences",
    "write_calibration",
]

CALIBRATION_FORMAT = "legdet-calibration"
"""The value of the file's ``format`` field."""

CALIBRATION_FORMAT_VERSION = 1
"""The format version written; files of a newer version are refused."""

CORRESPONDENCE_COLUMNS = ("x", "y", "z", "u", "v")
"""Columns of a correspondence CSV: laser-frame point (m) and its pixel (px)."""

ROTATION_TOLERANCE = 1e-3
"""A file's rotation may be this far from orthonormal (max |R R^T - I|); it is then snapped to
the nearest rotation, so hand-written matrices with a few decimals load."""

_TOP = {
    "format",
    "format_version",
    "legdet_version",
    "camera",
    "extrinsics",
    "laser_height_m",
    "reprojection_error_px",
    "extrinsic_error_px",
    "comment",
}


def write_calibration(calibration: Calibration, path: Path, *, comment: str | None = None) -> Path:
    """Write a calibration file atomically (JSON).

    Args:
        calibration: The calibration.
        path: The output file (conventionally ``.json``).
        comment: Free text stored with it (for example how the extrinsics were found).

    Returns:
        The path written.

    Raises:
        DataFileError: If the file cannot be written.
    """
    camera, extrinsics = calibration.camera, calibration.extrinsics
    document: dict[str, Any] = {
        "format": CALIBRATION_FORMAT,
        "format_version": CALIBRATION_FORMAT_VERSION,
        "legdet_version": legdet_version(),
        "camera": {
            "width": camera.width,
            "height": camera.height,
            "matrix": camera.matrix.tolist(),
            "distortion": camera.distortion.tolist(),
        },
        "extrinsics": {
            "rotation": extrinsics.rotation.tolist(),
            "translation": extrinsics.translation.tolist(),
        },
        "laser_height_m": calibration.laser_height_m,
        "reprojection_error_px": calibration.reprojection_error_px,
        "extrinsic_error_px": calibration.extrinsic_error_px,
    }
    if comment is not None:
        document["comment"] = comment
    text = json.dumps(document, indent=2, allow_nan=False) + "\n"
    path = Path(path)
    with atomic_write(path) as tmp:
        try:
            tmp.write_text(text, encoding="utf-8")
        except OSError as err:
            msg = f"{path}: cannot write: {err.strerror or err}"
            raise DataFileError(msg) from err
    return path


class _Reader:
    """Checks the fields of one calibration document, naming the file in every error."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def fail(self, field: str, problem: str) -> NoReturn:
        msg = f"{self.path}: field {field}: {problem}"
        raise DataFileError(msg)

    def table(
        self, value: object, field: str, keys: set[str], required: set[str]
    ) -> dict[str, Any]:
        if not isinstance(value, dict):
            self.fail(field, f"expected an object, got {value!r}")
        unknown = sorted(set(value) - keys)
        if unknown:
            self.fail(field, f"unknown keys {unknown}; expected {sorted(keys)}")
        missing = sorted(required - set(value))
        if missing:
            self.fail(field, f"missing {', '.join(missing)}")
        return value

    def array(
        self, value: object, field: str, shape: tuple[int, ...] | None
    ) -> NDArray[np.float64]:
        ok = _is_numbers(value)
        array = np.array(value, dtype=np.float64) if ok else None
        if array is None or (shape is not None and array.shape != shape) or array.ndim == 0:
            expected = f"shape {shape}" if shape else "a list"
            self.fail(field, f"expected finite numbers of {expected}, got {value!r}")
        if not np.isfinite(array).all():
            self.fail(field, f"non-finite value in {value!r}")
        return array

    def number(self, value: object, field: str) -> float:
        if (
            isinstance(value, bool)
            or not isinstance(value, int | float)
            or not math.isfinite(value)
        ):
            self.fail(field, f"expected a finite number, got {value!r}")
        if value < 0:
            self.fail(field, f"expected a value >= 0, got {value!r}")
        return float(value)

    def size(self, value: object, field: str) -> int:
        number = value if isinstance(value, int) and not isinstance(value, bool) else 0
        if not 0 < number <= MAX_IMAGE_SIDE_PX:
            expected = f"a whole number of pixels from 1 to {MAX_IMAGE_SIDE_PX:,}"
            self.fail(field, f"expected {expected}, got {value!r}")
        return number


def _is_numbers(value: object) -> bool:
    """Whether a JSON value is a number or a (nested) list of numbers (not booleans)."""
    if isinstance(value, list):
        return all(_is_numbers(v) for v in value)
    return isinstance(value, int | float) and not isinstance(value, bool)


def _rotation(reader: _Reader, value: object) -> NDArray[np.float64]:
    r = reader.array(value, "extrinsics.rotation", (3, 3))
    error = float(np.abs(r @ r.T - np.eye(3)).max())
    det = float(np.linalg.det(r))
    if error > ROTATION_TOLERANCE or det <= 0.0:
        reader.fail(
            "extrinsics.rotation",
            f"not a rotation (max |R R^T - I| = {error:.3g}, det = {det:.3g}): {r.tolist()}",
        )
    if error <= 1e-9:
        return r  # as written (exact round trips)
    u, _, vt = np.linalg.svd(r)
    nearest: NDArray[np.float64] = u @ vt
    return nearest


def read_calibration(path: Path) -> Calibration:
    """Read a calibration file written by :func:`write_calibration` (or by hand).

    Args:
        path: The JSON file.

    Returns:
        The calibration.

    Raises:
        DataFileError: If the file is missing, not JSON, of another format or a newer version,
            or a field is missing, unknown, of the wrong shape, non-finite, negative, or (for
            the rotation) not a rotation; the message names the file, the field and the value.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        msg = f"{path}: cannot read the calibration file: {getattr(err, 'strerror', None) or err}"
        raise DataFileError(msg) from err
    try:
        document = json.loads(text)
    except json.JSONDecodeError as err:
        msg = f"{path}: not JSON (line {err.lineno} column {err.colno}: {err.msg})"
        raise DataFileError(msg) from err
    reader = _Reader(path)
    required = {"format", "format_version", "camera", "extrinsics", "laser_height_m"}
    top = reader.table(document, "(top level)", _TOP, required)
    if top["format"] != CALIBRATION_FORMAT:
        reader.fail("format", f"expected {CALIBRATION_FORMAT!r}, got {top['format']!r}")
    version = top["format_version"]
    if isinstance(version, bool) or not isinstance(version, int) or version < 1:
        reader.fail("format_version", f"expected a whole number >= 1, got {version!r}")
    if version > CALIBRATION_FORMAT_VERSION:
        reader.fail(
            "format_version",
            f"{version} is newer than this legdet ({legdet_version()}) reads "
            f"(<= {CALIBRATION_FORMAT_VERSION})",
        )
    keys = {"width", "height", "matrix", "distortion"}
    cam = reader.table(top["camera"], "camera", keys, keys)
    width = reader.size(cam["width"], "camera.width")
    height = reader.size(cam["height"], "camera.height")
    matrix = reader.array(cam["matrix"], "camera.matrix", (3, 3))
    distortion = reader.array(cam["distortion"], "camera.distortion", None)
    keys = {"rotation", "translation"}
    ext = reader.table(top["extrinsics"], "extrinsics", keys, keys)
    rotation = _rotation(reader, ext["rotation"])
    translation = reader.array(ext["translation"], "extrinsics.translation", (3,))
    laser_height = reader.number(top["laser_height_m"], "laser_height_m")
    errors = [
        None if top.get(name) is None else reader.number(top[name], name)
        for name in ("reprojection_error_px", "extrinsic_error_px")
    ]
    for name in ("legdet_version", "comment"):
        if name in top and not isinstance(top[name], str):
            reader.fail(name, f"expected text, got {top[name]!r}")
    try:
        camera = Camera(width, height, matrix, distortion)
        return Calibration(camera, Extrinsics(rotation, translation), laser_height, *errors)
    except ConfigError as err:
        msg = f"{path}: {err}"
        raise DataFileError(msg) from err


def read_correspondences(path: Path) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Read laser-camera correspondences from a CSV file.

    The file has a header row naming the columns ``x, y, z, u, v`` (any order, no others) and
    one row per pair: a laser-frame point (m) and the pixel it appears at (px). Blank lines and
    lines starting with ``#`` are skipped.

    Args:
        path: The CSV file.

    Returns:
        Laser points, shape (n, 3), and pixels, shape (n, 2).

    Raises:
        DataFileError: If the file is missing, the header is wrong, or a cell is not a finite
            number (naming the line and column).
    """
    path = Path(path)
    try:
        with path.open(encoding="utf-8", newline="") as stream:
            rows = [
                (number, row)
                for number, row in enumerate(csv.reader(stream), start=1)
                if row and any(c.strip() for c in row) and not row[0].lstrip().startswith("#")
            ]
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        msg = f"{path}: cannot read the correspondences: {getattr(err, 'strerror', None) or err}"
        raise DataFileError(msg) from err
    if not rows:
        msg = f"{path}: empty; expected a header {','.join(CORRESPONDENCE_COLUMNS)} and rows"
        raise DataFileError(msg)
    header = [c.strip().lower() for c in rows[0][1]]
    if sorted(header) != sorted(CORRESPONDENCE_COLUMNS):
        expected = ",".join(CORRESPONDENCE_COLUMNS)
        msg = f"{path}: header {','.join(header)}; expected the columns {expected}"
        raise DataFileError(msg)
    order = [header.index(c) for c in CORRESPONDENCE_COLUMNS]
    values = np.empty((len(rows) - 1, len(order)))
    for k, (number, row) in enumerate(rows[1:]):
        if len(row) != len(header):
            msg = f"{path}: line {number}: {len(row)} cells, expected {len(header)}"
            raise DataFileError(msg)
        for j, column in enumerate(order):
            cell = row[column].strip()
            try:
                value = float(cell)
            except ValueError:
                value = math.nan
            if not math.isfinite(value):
                where = f"line {number} column {header[column]}"
                msg = f"{path}: {where}: not a finite number: {cell!r}"
                raise DataFileError(msg)
            values[k, j] = value
    return values[:, :3], values[:, 3:]
