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
* ``.bag`` (ROS 1), ``.mcap`` (one MCAP file, which Foxglove opens), or any other suffix (a ROS 2
  bag folder, SQLite 3 storage): the original scans on the scan topic, ``/legdet/legs`` and
  ``/legdet/people`` (``geometry_msgs/PoseArray``), ``/legdet/tracks`` (PoseArray, orientation the
  direction of motion, yaw 0 below 0.05 m/s) and ``/legdet/people_tracked`` (leg_tracker's
  ``PersonArray``, the track ids beside the same poses: :mod:`legdet.detect.person_msgs`) when
  tracking, and ``/legdet/markers``
  (``visualization_msgs/MarkerArray``: a ``DELETEALL`` marker in the empty namespace, then a
  cylinder per leg coloured from blue at probability 0 to red at 1, a taller, wider green cylinder
  per person, and the track ids as text). The poses and markers are those of
  :mod:`legdet.detect.markers`, the same as the ROS node publishes. Stamps are the scans';
  the scans keep their laser frame, the poses and markers are in the detections' frame (the
  laser's, or the one ``--frame`` asked for). A bag's topics are written one after the other,
  so its records are held in memory; JSON lines and CSV stream them.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, fields
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from legdet.detect.markers import (
    Marker,
    leg_poses,
    markers,
    people_poses,
    track_poses,
    yaw_quaternion,
)
from legdet.detect.person_msgs import (
    PEOPLE_TRACKED_TOPIC,
    PERSON_ARRAY,
    PERSON_TYPEDEFS,
    person_array,
)
from legdet.errors import DataFileError
from legdet.io.atomic import atomic_write
from legdet.io.bags import (
    LASERSCAN,
    BagFormat,
    BagTopic,
    MessageBuilder,
    laserscan_message,
    message_header,
    scan_stamp_ns,
    write_bag,
)
from legdet.results.detections import Detections
from legdet.sensors.laser import Scan

if TYPE_CHECKING:
    from legdet.results.tracks import Tracks

__all__ = [
    "CSV_HEADER",
    "LEGS_TOPIC",
    "MARKERS_TOPIC",
    "PEOPLE_TOPIC",
    "PEOPLE_TRACKED_TOPIC",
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


def _rounded(values: NDArray[np.generic]) -> list[float]:
    """Round each value to :data:`_DIGITS` decimals, as Python floats (``round``, not numpy's)."""
    return [round(v, _DIGITS) for v in values.tolist()]


def _lists(record: DetectionRecord) -> dict[str, list[dict[str, Any]]]:
    """The legs, people and (when tracking) tracks of a record as the JSON lists.

    The arrays become Python numbers once each (``tolist``), not one numpy scalar at a time.
    """
    legs, people, t = record.detections.legs, record.detections.people, record.tracks
    lists: dict[str, list[dict[str, Any]]] = {
        "legs": [
            {"x": x, "y": y, "probability": p, "segment": s}
            for x, y, p, s in zip(
                _rounded(legs.x),
                _rounded(legs.y),
                _rounded(legs.probability),
                legs.segment.tolist(),
                strict=True,
            )
        ],
        "people": [
            {"x": x, "y": y, "probability": p, "legs": [a] if b < 0 else [a, b]}
            for x, y, p, a, b in zip(
                _rounded(people.x),
                _rounded(people.y),
                _rounded(people.probability),
                people.left_leg.tolist(),
                people.right_leg.tolist(),
                strict=True,
            )
        ],
    }
    if t is not None:
        lists["tracks"] = [
            {"id": i, "x": x, "y": y, "vx": vx, "vy": vy, "probability": p}
            for i, x, y, vx, vy, p in zip(
                t.track_id.tolist(),
                _rounded(t.x),
                _rounded(t.y),
                _rounded(t.vx),
                _rounded(t.vy),
                _rounded(t.probability),
                strict=True,
            )
        ]
    return lists


_JSON = json.JSONEncoder(allow_nan=False)  # one encoder for every line (json.dumps makes one each)


def _json_line(record: DetectionRecord) -> str:
    d = record.detections
    head = {"scan_index": d.scan_index, "stamp": d.stamp, "frame_id": d.frame_id}
    return _JSON.encode(head | {"n_segments": d.n_segments} | _lists(record))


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


def _pose(
    types: Mapping[str, Any], x: float, y: float, z: float, quaternion: Sequence[float]
) -> object:
    qx, qy, qz, qw = (float(q) for q in quaternion)
    return types["geometry_msgs/msg/Pose"](
        position=types["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=float(z)),
        orientation=types["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
    )


def _pose_array(
    types: Mapping[str, Any],
    seq: int | None,
    *,
    poses: NDArray[np.float64],
    stamp_ns: int,
    frame: str,
) -> object:
    """A PoseArray of rows x, y, yaw (:func:`legdet.detect.markers.leg_poses` and the others)."""
    return types[_POSE_ARRAY](
        header=message_header(types, seq, stamp_ns=stamp_ns, frame_id=frame),
        poses=[
            _pose(types, x, y, 0.0, q)
            for (x, y), q in zip(
                poses[:, :2].tolist(), yaw_quaternion(poses[:, 2]).tolist(), strict=True
            )
        ],
    )


_IDENTITY = (0.0, 0.0, 0.0, 1.0)


def _marker(types: Mapping[str, Any], header: object, m: Marker) -> object:
    cls = types[_MARKER]
    parts: dict[str, Any] = {
        "header": header,
        "ns": m.ns,
        "id": m.marker_id,
        "type": m.type,
        "action": m.action,
        "pose": _pose(types, m.x, m.y, m.z, _IDENTITY),
        "scale": types["geometry_msgs/msg/Vector3"](x=m.scale[0], y=m.scale[1], z=m.scale[2]),
        "color": types["std_msgs/msg/ColorRGBA"](
            r=m.rgba[0], g=m.rgba[1], b=m.rgba[2], a=m.rgba[3]
        ),
        "lifetime": types["builtin_interfaces/msg/Duration"](sec=0, nanosec=0),
        "frame_locked": False,
        "points": [],
        "colors": [],
        "text": m.text,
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


def _marker_array(
    types: Mapping[str, Any], seq: int | None, *, record: DetectionRecord, stamp_ns: int
) -> object:
    header = message_header(types, seq, stamp_ns=stamp_ns, frame_id=record.detections.frame_id)
    return types[_MARKER_ARRAY](
        markers=[_marker(types, header, m) for m in markers(record.detections, record.tracks)]
    )


def _bag_topics(path: Path, records: list[DetectionRecord], scan_topic: str) -> list[BagTopic]:
    stamps = [scan_stamp_ns(r.scan, path, k) for k, r in enumerate(records)]

    def scans() -> Iterator[tuple[int, MessageBuilder]]:
        for r, t in zip(records, stamps, strict=True):
            yield t, partial(laserscan_message, scan=r.scan, stamp_ns=t)

    def poses(
        of: Callable[[DetectionRecord], NDArray[np.float64]],
    ) -> Iterator[tuple[int, MessageBuilder]]:
        for r, t in zip(records, stamps, strict=True):
            yield t, partial(_pose_array, poses=of(r), stamp_ns=t, frame=r.detections.frame_id)

    def marker_arrays() -> Iterator[tuple[int, MessageBuilder]]:
        for r, t in zip(records, stamps, strict=True):
            yield t, partial(_marker_array, record=r, stamp_ns=t)

    def tracks(r: DetectionRecord) -> NDArray[np.float64]:
        return np.zeros((0, 3)) if r.tracks is None else track_poses(r.tracks)

    topics = [
        BagTopic(scan_topic, LASERSCAN, scans()),
        BagTopic(LEGS_TOPIC, _POSE_ARRAY, poses(lambda r: leg_poses(r.detections))),
        BagTopic(PEOPLE_TOPIC, _POSE_ARRAY, poses(lambda r: people_poses(r.detections))),
    ]

    def people_tracked() -> Iterator[tuple[int, MessageBuilder]]:
        for r, t in zip(records, stamps, strict=True):
            yield t, partial(person_array, tracks=r.tracks, stamp_ns=t, frame=r.detections.frame_id)

    if any(r.tracks is not None for r in records):
        topics.append(BagTopic(TRACKS_TOPIC, _POSE_ARRAY, poses(tracks)))
        topics.append(
            BagTopic(PEOPLE_TRACKED_TOPIC, PERSON_ARRAY, people_tracked(), PERSON_TYPEDEFS)
        )
    topics.append(BagTopic(MARKERS_TOPIC, _MARKER_ARRAY, marker_arrays()))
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
        path: ``.jsonl``, ``.csv``, ``.bag`` (ROS 1), ``.mcap`` (one MCAP file), or a ROS 2 bag
            folder (any other name, SQLite 3); an existing ROS 2 bag folder is replaced.
        records: The scans and their detections, in stream order.
        scan_topic: Topic of the original scans in a bag.

    Returns:
        The number of scans written.

    Raises:
        DataFileError: If the file cannot be written, a bag's stamp is negative, or the path is a
            folder that is not a ROS 2 bag (or any folder, for ``.mcap``).
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".jsonl":
        return _write_jsonl(path, records)
    if suffix == ".csv":
        return _write_csv(path, records)
    return _write_bag(path, records, scan_topic)
