"""Point-cloud files of a planar scanner: ``.ply`` and ``.pcd`` (one scan a file) and folders.

- **PLY**: ``ascii``, ``binary_little_endian`` or ``binary_big_endian``; the first element must be
  ``vertex`` with scalar properties ``x``, ``y``, ``z`` (any numeric type) and optionally
  ``intensity``; later elements (faces) are ignored. Optional header comments
  ``comment stamp SECONDS`` and ``comment frame_id NAME``.
- **PCD** (v0.7): ``DATA ascii`` or ``DATA binary`` (``binary_compressed`` is refused), fields
  ``x y z`` and optionally ``intensity``, each of ``COUNT 1``; optional comments
  ``# stamp SECONDS`` and ``# frame_id NAME`` before the header.

Each file becomes one scan (:func:`~legdet.io.pointcloud.scan_from_points`). A file without a
stamp has stamp 0: its order is the **frame number**, the last run of digits in its name
(``000123.ply``, ``frame_12.pcd``); a folder of such files is read in frame-number order, and
a camera image named by the same number is its frame (:mod:`legdet.autolabel.recording`).
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Literal, NamedTuple

import numpy as np
from numpy.typing import NDArray

from legdet.config import PointCloudConfig
from legdet.errors import DataFileError
from legdet.io.atomic import atomic_write
from legdet.io.pointcloud import scan_from_points, scan_points_xyz
from legdet.sensors.laser import Scan

__all__ = [
    "CLOUD_SUFFIXES",
    "CloudFile",
    "cloud_files",
    "frame_number",
    "read_cloud_file",
    "read_cloud_folder",
    "write_cloud_file",
]

CLOUD_SUFFIXES = (".ply", ".pcd")
"""Point-cloud file suffixes, one scan per file."""

_PLY_TYPES = {
    "char": "i1",
    "int8": "i1",
    "uchar": "u1",
    "uint8": "u1",
    "short": "i2",
    "int16": "i2",
    "ushort": "u2",
    "uint16": "u2",
    "int": "i4",
    "int32": "i4",
    "uint": "u4",
    "uint32": "u4",
    "float": "f4",
    "float32": "f4",
    "double": "f8",
    "float64": "f8",
}
_PCD_TYPES = {("F", 4): "f4", ("F", 8): "f8", ("I", 1): "i1", ("I", 2): "i2", ("I", 4): "i4"}
_PCD_TYPES |= {("U", 1): "u1", ("U", 2): "u2", ("U", 4): "u4", ("I", 8): "i8", ("U", 8): "u8"}
_DIGITS = re.compile(r"(\d+)(?!.*\d)")


class CloudFile(NamedTuple):
    """One point-cloud file of a folder: its frame number, path and scan."""

    frame: int
    path: Path
    scan: Scan


class _Cloud(NamedTuple):
    xyz: NDArray[np.float64]
    intensity: NDArray[np.float64] | None
    stamp: float
    frame_id: str


def frame_number(path: Path) -> int:
    """Return the frame number of a file: the last run of digits in its name (``frame_12.ply``).

    Raises:
        DataFileError: If the name has no digits.
    """
    match = _DIGITS.search(path.stem)
    if match is None:
        msg = (
            f"{path}: no frame number in the name {path.name!r}; name files by "
            "frame number (000123.ply, 000123.png)"
        )
        raise DataFileError(msg)
    return int(match.group(1))


def cloud_files(folder: Path) -> list[tuple[int, Path]]:
    """List a folder's ``.ply`` / ``.pcd`` files with their frame numbers, in frame order.

    Raises:
        DataFileError: If the folder has none, a name has no number, or two share one.
    """
    folder = Path(folder)
    files = sorted(p for p in folder.iterdir() if p.suffix.lower() in CLOUD_SUFFIXES)
    if not files:
        msg = f"{folder}: no point-cloud files ({', '.join(CLOUD_SUFFIXES)})"
        raise DataFileError(msg)
    numbered = sorted((frame_number(p), p) for p in files)
    for (a, pa), (b, pb) in itertools.pairwise(numbered):
        if a == b:
            msg = f"{folder}: {pa.name} and {pb.name} have the same frame number {a}"
            raise DataFileError(msg)
    return numbered


def read_cloud_folder(folder: Path, config: PointCloudConfig | None = None) -> Iterator[CloudFile]:
    """Yield the scans of a folder of point-cloud files, in frame-number order.

    Args:
        folder: A folder of ``.ply`` / ``.pcd`` files named by frame number.
        config: How each cloud becomes a beam grid (default ``PointCloudConfig()``).

    Yields:
        Each file's frame number, path and scan.

    Raises:
        DataFileError: As :func:`cloud_files` and :func:`read_cloud_file`.
    """
    for frame, path in cloud_files(folder):
        yield CloudFile(frame, path, read_cloud_file(path, config))


def read_cloud_file(path: Path, config: PointCloudConfig | None = None) -> Scan:
    """Read one ``.ply`` or ``.pcd`` file of a planar scanner as a scan.

    Args:
        path: The file.
        config: How the cloud becomes a beam grid (default ``PointCloudConfig()``).

    Returns:
        The scan (stamp from the file's ``stamp`` comment, else 0).

    Raises:
        DataFileError: If the file is missing, malformed, or not a planar beam grid.
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as err:
        msg = f"{path}: cannot read point-cloud file: {err.strerror or err}"
        raise DataFileError(msg) from err
    suffix = path.suffix.lower()
    if suffix == ".ply":
        cloud = _parse_ply(path, data)
    elif suffix == ".pcd":
        cloud = _parse_pcd(path, data)
    else:
        msg = f"{path}: unknown point-cloud suffix {path.suffix!r}; expected .ply or .pcd"
        raise DataFileError(msg)
    return scan_from_points(
        cloud.xyz,
        config or PointCloudConfig(),
        stamp=cloud.stamp,
        frame_id=cloud.frame_id,
        where=str(path),
        intensities=cloud.intensity,
    )


def _header(path: Path, data: bytes, end: bytes) -> tuple[list[str], int]:
    """Split the text header (up to and including the line starting with ``end``)."""
    lines: list[str] = []
    offset = 0
    while offset < len(data):
        stop = data.find(b"\n", offset)
        stop = len(data) if stop < 0 else stop + 1
        line = data[offset:stop].decode("ascii", errors="replace").strip()
        lines.append(line)
        offset = stop
        if line.split(" ", 1)[0] == end.decode():
            return lines, offset
        if len(lines) > 200:
            break
    msg = f"{path}: no {end.decode()!r} line in the header; not a point-cloud file"
    raise DataFileError(msg)


def _comments(lines: list[str], prefix: str) -> tuple[float, str]:
    stamp, frame_id = 0.0, "laser"
    for line in lines:
        words = line.split()
        if len(words) == 3 and words[0] == prefix and words[1] in ("stamp", "frame_id"):
            if words[1] == "frame_id":
                frame_id = words[2]
            else:
                try:
                    stamp = float(words[2])
                except ValueError:
                    stamp = float("nan")
    return stamp, frame_id


def _columns(
    path: Path, names: list[str], table: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    missing = [n for n in ("x", "y", "z") if n not in names]
    if missing:
        msg = f"{path}: no {missing[0]!r} field; fields: {', '.join(names) or 'none'}"
        raise DataFileError(msg)
    xyz = table[:, [names.index(n) for n in ("x", "y", "z")]]
    intensity = table[:, names.index("intensity")] if "intensity" in names else None
    return xyz, intensity


def _table(
    path: Path, body: bytes, fmt: str, dtype: np.dtype[np.void], count: int
) -> NDArray[np.float64]:
    """Read ``count`` records of ``dtype`` from ASCII or binary ``body`` as float64 columns."""
    names = list(dtype.names or ())
    if fmt == "ascii":
        rows = body.decode("ascii", errors="replace").split("\n")
        cells = [row.split() for row in rows if row.strip()][:count]
        if len(cells) < count or any(len(c) < len(names) for c in cells):
            msg = f"{path}: {len(cells)} readable ASCII points, the header says {count}"
            raise DataFileError(msg)
        try:
            table = np.array([c[: len(names)] for c in cells], np.float64)
            return table.reshape(count, len(names))
        except ValueError as err:
            msg = f"{path}: non-numeric ASCII point value ({err})"
            raise DataFileError(msg) from err
    if len(body) < count * dtype.itemsize:
        msg = (
            f"{path}: truncated: {len(body)} bytes of binary points, the header says {count} "
            f"points of {dtype.itemsize} bytes"
        )
        raise DataFileError(msg)
    records = np.frombuffer(body, dtype, count=count)
    columns = [records[n].astype(np.float64) for n in names]
    return np.column_stack(columns).reshape(count, len(names))


def _parse_ply(path: Path, data: bytes) -> _Cloud:
    if not data.startswith(b"ply"):
        msg = f"{path}: does not start with 'ply'; not a PLY file"
        raise DataFileError(msg)
    lines, offset = _header(path, data, b"end_header")
    fmt = next((line.split()[1] for line in lines if line.startswith("format ")), "")
    order = {"ascii": "", "binary_little_endian": "<", "binary_big_endian": ">"}.get(fmt)
    if order is None:
        msg = f"{path}: PLY format {fmt!r}; expected ascii, binary_little_endian or big_endian"
        raise DataFileError(msg)
    elements = [line.split() for line in lines if line.startswith("element ")]
    if not elements or elements[0][1] != "vertex" or len(elements[0]) != 3:
        msg = f"{path}: the first PLY element is not 'vertex N'; header elements: {elements}"
        raise DataFileError(msg)
    count = int(elements[0][2])
    properties: list[tuple[str, str]] = []
    in_vertex = False
    for line in lines:
        words = line.split()
        if words[:1] == ["element"]:
            in_vertex = words[1] == "vertex"
        elif words[:1] == ["property"] and in_vertex:
            if words[1] == "list" or words[1] not in _PLY_TYPES:
                msg = f"{path}: vertex property {line!r}; expected scalar numeric properties"
                raise DataFileError(msg)
            properties.append((words[2], (order or "<") + _PLY_TYPES[words[1]]))
    dtype = np.dtype(properties)
    table = _table(path, data[offset:], "ascii" if not order else "binary", dtype, count)
    stamp, frame_id = _comments(lines, "comment")
    xyz, intensity = _columns(path, [n for n, _ in properties], table)
    return _Cloud(xyz, intensity, _finite_stamp(path, stamp), frame_id)


def _finite_stamp(path: Path, stamp: float) -> float:
    if not np.isfinite(stamp):
        msg = f"{path}: the 'stamp' comment is not a number of seconds"
        raise DataFileError(msg)
    return stamp


def _parse_pcd(path: Path, data: bytes) -> _Cloud:
    lines, offset = _header(path, data, b"DATA")
    fields: dict[str, list[str]] = {}
    for line in lines:
        words = line.split()
        if words and not words[0].startswith("#"):
            fields[words[0].upper()] = words[1:]
    names = fields.get("FIELDS", [])
    sizes, kinds = fields.get("SIZE", []), fields.get("TYPE", [])
    counts = fields.get("COUNT", ["1"] * len(names))
    if not names or len(sizes) != len(names) or len(kinds) != len(names):
        msg = f"{path}: PCD header FIELDS/SIZE/TYPE do not match: {names}, {sizes}, {kinds}"
        raise DataFileError(msg)
    if any(c != "1" for c in counts):
        msg = f"{path}: PCD COUNT {counts}; expected 1 for every field"
        raise DataFileError(msg)
    fmt = fields["DATA"][0] if fields.get("DATA") else ""
    if fmt not in ("ascii", "binary"):
        msg = f"{path}: PCD DATA {fmt!r}; expected ascii or binary (binary_compressed is not read)"
        raise DataFileError(msg)
    try:
        types = [_PCD_TYPES[(k, int(s))] for s, k in zip(sizes, kinds, strict=True)]
        dtype = np.dtype([(n, "<" + t) for n, t in zip(names, types, strict=True)])
        count = int(fields.get("POINTS", ["0"])[0])
    except (KeyError, ValueError) as err:
        msg = f"{path}: PCD field types {list(zip(names, kinds, sizes, strict=True))} not read"
        raise DataFileError(msg) from err
    table = _table(path, data[offset:], fmt, dtype, count)
    stamp, frame_id = _comments(lines, "#")
    xyz, intensity = _columns(path, names, table)
    return _Cloud(xyz, intensity, _finite_stamp(path, stamp), frame_id)


def write_cloud_file(
    path: Path,
    scan: Scan,
    *,
    fmt: Literal["ascii", "binary"] = "binary",
    height_m: float = 0.0,
    stamp: bool = False,
) -> None:
    """Write a scan's returns as a ``.ply`` or ``.pcd`` point cloud (float32 x y z), atomically.

    Args:
        path: The file; its suffix picks PLY or PCD.
        scan: The scan.
        fmt: ASCII or binary (little-endian) data.
        height_m: The points' z (m).
        stamp: Write the scan's stamp as a ``stamp`` comment (else the file has no stamp).

    Raises:
        DataFileError: If the suffix is neither.
    """
    path = Path(path)
    xyz = scan_points_xyz(scan, height_m).astype("<f4")
    suffix = path.suffix.lower()
    if suffix not in CLOUD_SUFFIXES:
        msg = f"{path}: unknown point-cloud suffix {path.suffix!r}; expected .ply or .pcd"
        raise DataFileError(msg)
    comment = "comment" if suffix == ".ply" else "#"
    head = [f"{comment} frame_id {scan.frame_id}"]
    if stamp:
        head.append(f"{comment} stamp {scan.stamp!r}")
    n = xyz.shape[0]
    if suffix == ".ply":
        kind = "ascii" if fmt == "ascii" else "binary_little_endian"
        lines = ["ply", f"format {kind} 1.0", *head, f"element vertex {n}"]
        lines += [f"property float {c}" for c in "xyz"] + ["end_header"]
    else:
        lines = [*head, "VERSION 0.7", "FIELDS x y z", "SIZE 4 4 4", "TYPE F F F", "COUNT 1 1 1"]
        lines += [f"WIDTH {n}", "HEIGHT 1", "VIEWPOINT 0 0 0 1 0 0 0", f"POINTS {n}"]
        lines += [f"DATA {fmt}"]
    header = ("\n".join(lines) + "\n").encode("ascii")
    if fmt == "ascii":
        body = "".join(f"{x!r} {y!r} {z!r}\n" for x, y, z in xyz.tolist()).encode("ascii")
    else:
        body = xyz.tobytes()
    with atomic_write(path) as tmp:
        tmp.write_bytes(header + body)
