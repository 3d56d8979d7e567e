"""Writing detections (and tracks) per scan: JSON lines, CSV, or a bag that RViz and Foxglove show.

The format follows the output's suffix; every file is written atomically (a temporary name renamed
into place), so a failed run leaves no half-written output.

* ``.jsonl``: one JSON object per scan: ``scan_index``, ``stamp`` (s), ``frame_id``,
  ``n_segments``, ``legs`` (``x``, ``y``, ``probability``, ``segment``), ``people`` (``x``, ``y``,
  ``probability``, ``legs``: the indices of its one or two legs) and, only when tracking,
  ``tracks`` (``id``, ``x``, ``y``, ``vx``, ``vy``, ``probability``). Positions in metres in the
  laser frame, velocities in m/s.
* ``.csv``: header ``scan_index,stamp,frame_id,kind,id,x,y,probability,vx,vy``, one row per leg,
  person or track (``kind`` ``leg``, ``person`` or ``track``; ``id`` the leg's or person's index
  in its scan, or the track id; ``vx``, ``vy`` empty except for tracks). A scan with nothing in it
  still has one row of kind ``scan`` (id -1, x, y and probability empty), so empty scans count.
* ``.bag`` (ROS 1), or any other suffix (a ROS 2 bag folder: MCAP storage for ``.mcap``, SQLite 3
  otherwise): the original scans on the scan topic, ``/legdet/legs`` and ``/legdet/people``
  (``geometry_msgs/PoseArray``), ``/legdet/tracks`` (PoseArray, orientation the direction of
  motion) when tracking, and ``/legdet/markers`` (``visualization_msgs/MarkerArray``: a
  ``DELETEALL`` marker, then a cylinder per leg coloured from blue at probability 0 to red at 1,
  a taller, wider green cylinder per person, and the track ids as text). Frames and stamps are the
  scans'. A bag's topics are written one after the other, so its records are held in memory;
  JSON lines and CSV stream them.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, fields
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from legdet.detect.detections import Detections
from legdet.errors import DataFileError
from legdet.io.atomic import atomic_write
from legdet.io.bags import LASERSCAN, BagFormat, BagTopic, MessageBuilder, _stamp_ns, write_bag
from legdet.io.bags import _message as _scan_message
from legdet.scan import Scan

if TYPE_CHECKING:
    from legdet.track.tracks import Tracks

__all__ = [
    "CSV_HEADER",
    "LEGS_TOPIC",
    "MARKERS_TOPIC",
    "PEOPLE_TOPIC",
    "TRACKS_TOPIC",
    "DetectionRecord",
    "write_detections",
]

CSV_HEADER = ("scan_index", "stamp", "frame_id", "kind", "id", "x", "y", "probability", "vx", "vy")
"""Columns of the CSV output."""
LEGS_TOPIC = "/legdet/legs"
PEOPLE_TOPIC = "/legdet/people"
TRACKS_TOPIC = "/legdet/tracks"
MARKERS_TOPIC = "/legdet/markers"
_POSE_ARRAY = "geometry_msgs/msg/PoseArray"
_MARKER = "visualization_msgs/msg/Marker"
_MARKER_ARRAY = "visualization_msgs/msg/MarkerArray"
_DIGITS = 6  # decimals of positions, velocities and probabilities in JSON and CSV

# Marker sizes (m): diameter and height of leg and person cylinders, height of the id text.
_LEG_SIZE = (0.12, 0.2)
_PERSON_SIZE = (0.45, 1.7)
_TEXT_SIZE = 0.3


@dataclass(frozen=True)
class DetectionRecord:
    """One scan with what was found in it.

    Attributes:
        scan: The scan.
        detections: Its legs and people.
        tracks: The tracks after this scan, or None when not tracking.
    """

    scan: Scan
    detections: Detections
    tracks: Tracks | None = None


def _round(value: float) -> float:
    return round(float(value), _DIGITS)


def _lists(record: DetectionRecord) -> dict[str, list[dict[str, Any]]]:
    """The legs, people and (when tracking) tracks of a record as the JSON lists."""
    legs, people, t = record.detections.legs, record.detections.people, record.tracks
    lists: dict[str, list[dict[str, Any]]] = {
        "legs": [
            {"x": _round(x), "y": _round(y), "probability": _round(p), "segment": int(s)}
            for x, y, p, s in zip(legs.x, legs.y, legs.probability, legs.segment, strict=True)
        ],
        "people": [
            {"x": _round(x), "y": _round(y), "probability": _round(p), "legs": [int(a), int(b)]}
            for x, y, p, a, b in zip(
                people.x,
                people.y,
                people.probability,
                people.left_leg,
                people.right_leg,
                strict=True,
            )
        ],
    }
    for person in lists["people"]:
        if person["legs"][1] < 0:
            del person["legs"][1]
    if t is not None:
        lists["tracks"] = [
            {
                "id": int(i),
                "x": _round(x),
                "y": _round(y),
                "vx": _round(vx),
                "vy": _round(vy),
                "probability": _round(p),
            }
            for i, x, y, vx, vy, p in zip(
                t.track_id, t.x, t.y, t.vx, t.vy, t.probability, strict=True
            )
        ]
    return lists


def _json_line(record: DetectionRecord) -> str:
    d = record.detections
    head = {"scan_index": d.scan_index, "stamp": d.stamp, "frame_id": d.frame_id}
    return json.dumps(head | {"n_segments": d.n_segments} | _lists(record), allow_nan=False)


def _csv_rows(record: DetectionRecord) -> Iterator[list[object]]:
    d = record.detections
    head: list[object] = [d.scan_index, repr(float(d.stamp)), d.frame_id]
    lists = _lists(record)
    for kind, key in (("leg", "legs"), ("person", "people")):
        for i, e in enumerate(lists[key]):
            yield [*head, kind, i, e["x"], e["y"], e["probability"], "", ""]
    for e in lists.get("tracks", []):
        yield [*head, "track", e["id"], e["x"], e["y"], e["probability"], e["vx"], e["vy"]]
    if not any(lists.values()):
        yield [*head, "scan", -1, "", "", "", "", ""]


def _write_jsonl(path: Path, records: Iterable[DetectionRecord]) -> int:
    count = 0
    with atomic_write(path) as tmp, tmp.open("w", encoding="utf-8") as out:
        for record in records:
            out.write(_json_line(record) + "\n")
            count += 1
    return count


def _write_csv(path: Path, records: Iterable[DetectionRecord]) -> int:
    count = 0
    with atomic_write(path) as tmp, tmp.open("w", encoding="utf-8", newline="") as out:
        writer = csv.writer(out, lineterminator="\n")
        writer.writerow(CSV_HEADER)
        for record in records:
            writer.writerows(_csv_rows(record))
            count += 1
    return count


def _header(types: Mapping[str, Any], seq: int | None, stamp_ns: int, frame: str) -> object:
    sec, nanosec = divmod(stamp_ns, 1_000_000_000)
    header: dict[str, Any] = {
        "stamp": types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec),
        "frame_id": frame,
    }
    if seq is not None:
        header["seq"] = seq
    return types["std_msgs/msg/Header"](**header)


def _pose(types: Mapping[str, Any], x: float, y: float, z: float = 0.0, yaw: float = 0.0) -> object:
    return types["geometry_msgs/msg/Pose"](
        position=types["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=float(z)),
        orientation=types["geometry_msgs/msg/Quaternion"](
            x=0.0, y=0.0, z=math.sin(yaw / 2.0), w=math.cos(yaw / 2.0)
        ),
    )


def _pose_array(
    types: Mapping[str, Any],
    seq: int | None,
    *,
    xy: list[tuple[float, float, float]],
    stamp_ns: int,
    frame: str,
) -> object:
    return types[_POSE_ARRAY](
        header=_header(types, seq, stamp_ns, frame),
        poses=[_pose(types, x, y, yaw=yaw) for x, y, yaw in xy],
    )


def _marker(
    types: Mapping[str, Any],
    header: object,
    ns: str,
    marker_id: int,
    kind: int,
    action: int,
    position: tuple[float, float, float] = (0.0, 0.0, 0.0),
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0),
    rgba: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0),
    text: str = "",
) -> object:
    cls = types[_MARKER]
    parts: dict[str, Any] = {
        "header": header,
        "ns": ns,
        "id": marker_id,
        "type": kind,
        "action": action,
        "pose": _pose(types, *position),
        "scale": types["geometry_msgs/msg/Vector3"](x=scale[0], y=scale[1], z=scale[2]),
        "color": types["std_msgs/msg/ColorRGBA"](r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3]),
        "lifetime": types["builtin_interfaces/msg/Duration"](sec=0, nanosec=0),
        "frame_locked": False,
        "points": [],
        "colors": [],
        "text": text,
        "mesh_resource": "",
        "mesh_use_embedded_materials": False,
    }
    if "texture" in {f.name for f in fields(cls)}:  # the ROS 2 message has more parts
        empty = np.zeros(0, np.uint8)
        parts |= {
            "texture_resource": "",
            "texture": types["sensor_msgs/msg/CompressedImage"](
                header=header, format="", data=empty
            ),
            "uv_coordinates": [],
            "mesh_file": types["visualization_msgs/msg/MeshFile"](filename="", data=empty),
        }
    return cls(**parts)


def _markers(
    types: Mapping[str, Any], seq: int | None, *, record: DetectionRecord, stamp_ns: int
) -> object:
    cls = types[_MARKER]
    header = _header(types, seq, stamp_ns, record.scan.frame_id)
    d = record.detections
    markers = [_marker(types, header, "legdet", 0, cls.CYLINDER, cls.DELETEALL)]
    leg_d, leg_h = _LEG_SIZE
    for i in range(d.legs.n):
        p = float(d.legs.probability[i])
        markers.append(
            _marker(
                types,
                header,
                "legdet/legs",
                i,
                cls.CYLINDER,
                cls.ADD,
                (float(d.legs.x[i]), float(d.legs.y[i]), leg_h / 2.0),
                (leg_d, leg_d, leg_h),
                (p, 0.1, 1.0 - p, 0.9),
            )
        )
    person_d, person_h = _PERSON_SIZE
    for i in range(d.people.n):
        p = float(d.people.probability[i])
        markers.append(
            _marker(
                types,
                header,
                "legdet/people",
                i,
                cls.CYLINDER,
                cls.ADD,
                (float(d.people.x[i]), float(d.people.y[i]), person_h / 2.0),
                (person_d, person_d, person_h),
                (0.1, 0.8, 0.2, 0.25 + 0.5 * p),
            )
        )
    if record.tracks is not None:
        t = record.tracks
        for i in range(t.n):
            markers.append(
                _marker(
                    types,
                    header,
                    "legdet/track_ids",
                    int(t.track_id[i]),
                    cls.TEXT_VIEW_FACING,
                    cls.ADD,
                    (float(t.x[i]), float(t.y[i]), person_h + _TEXT_SIZE),
                    (_TEXT_SIZE, _TEXT_SIZE, _TEXT_SIZE),
                    (1.0, 1.0, 1.0, 1.0),
                    str(int(t.track_id[i])),
                )
            )
    return types[_MARKER_ARRAY](markers=markers)


def _bag_topics(path: Path, records: list[DetectionRecord], scan_topic: str) -> list[BagTopic]:
    stamps = [_stamp_ns(r.scan, path, k) for k, r in enumerate(records)]

    def scans() -> Iterator[tuple[int, MessageBuilder]]:
        for r, t in zip(records, stamps, strict=True):
            yield t, partial(_scan_message, scan=r.scan, stamp_ns=t)

    def poses(kind: str) -> Iterator[tuple[int, MessageBuilder]]:
        for r, t in zip(records, stamps, strict=True):
            d = r.detections
            if kind == "legs":
                xy = [(x, y, 0.0) for x, y in zip(d.legs.x, d.legs.y, strict=True)]
            elif kind == "people":
                xy = [(x, y, 0.0) for x, y in zip(d.people.x, d.people.y, strict=True)]
            else:
                tr = r.tracks
                xy = (
                    []
                    if tr is None
                    else [
                        (x, y, math.atan2(vy, vx))
                        for x, y, vx, vy in zip(tr.x, tr.y, tr.vx, tr.vy, strict=True)
                    ]
                )
            yield t, partial(_pose_array, xy=xy, stamp_ns=t, frame=r.scan.frame_id)

    def markers() -> Iterator[tuple[int, MessageBuilder]]:
        for r, t in zip(records, stamps, strict=True):
            yield t, partial(_markers, record=r, stamp_ns=t)

    topics = [
        BagTopic(scan_topic, LASERSCAN, scans()),
        BagTopic(LEGS_TOPIC, _POSE_ARRAY, poses("legs")),
        BagTopic(PEOPLE_TOPIC, _POSE_ARRAY, poses("people")),
    ]
    if any(r.tracks is not None for r in records):
        topics.append(BagTopic(TRACKS_TOPIC, _POSE_ARRAY, poses("tracks")))
    topics.append(BagTopic(MARKERS_TOPIC, _MARKER_ARRAY, markers()))
    return topics


def _write_bag(path: Path, records: Iterable[DetectionRecord], scan_topic: str) -> int:
    if path.is_dir() and not (path / "metadata.yaml").is_file():
        msg = f"{path}: is a folder but not a ROS 2 bag; not replaced"
        raise DataFileError(msg)
    kept = list(records)
    fmt: BagFormat = (
        "ros1" if path.suffix == ".bag" else "mcap" if path.suffix == ".mcap" else "db3"
    )
    write_bag(path, _bag_topics(path, kept, scan_topic), fmt, overwrite=True)
    return len(kept)


def write_detections(
    path: Path, records: Iterable[DetectionRecord], *, scan_topic: str = "/scan"
) -> int:
    """Write what was detected (and tracked) in each scan, in the format of the path's suffix.

    Args:
        path: ``.jsonl``, ``.csv``, ``.bag`` (ROS 1), or a ROS 2 bag folder (``.mcap`` for MCAP,
            any other name for SQLite 3); an existing ROS 2 bag folder is replaced.
        records: The scans and their detections, in stream order.
        scan_topic: Topic of the original scans in a bag.

    Returns:
        The number of scans written.

    Raises:
        DataFileError: If the file cannot be written, a bag's stamp is negative, or the path is a
            folder that is not a ROS 2 bag.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".jsonl":
        return _write_jsonl(path, records)
    if suffix == ".csv":
        return _write_csv(path, records)
    return _write_bag(path, records, scan_topic)
