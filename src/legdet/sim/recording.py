"""A simulated recording: scans with their ground truth, in memory and on disk.

On disk a recording is a folder of Parquet files (columnar, one declared schema each):

* ``scans.parquet``: one row per scan: ``scan_index``, ``stamp`` (s), the robot (laser) pose at the
  start of the sweep ``robot_x``, ``robot_y`` (m), ``robot_yaw`` (rad), and per beam ``ranges``
  (float32, REP 117: NaN no return, +inf nothing in range), ``hit_id`` (int32, object hit, -1
  none), ``hit_class`` (int8, :class:`~legdet.sim.world.ObjectClass`) and ``mixed`` (bool, a mixed
  pixel between two surfaces).
* ``people.parquet``: one row per person per scan: ``scan_index``, ``person_id``, ``pose``
  (0 standing, 1 walking, 2 sitting), ``x``, ``y`` (world, m), ``left_x``, ``left_y``, ``right_x``,
  ``right_y`` (leg cross-sections at laser height, m), ``left_visible``, ``right_visible``, and the
  3D keypoints ``hip``, ``left_knee``, ``right_knee``, ``left_ankle``, ``right_ankle`` (x, y, z).
* ``objects.parquet``: ``object_id``, ``object_class``, ``person_id`` (-1 for non-people): what
  every id in ``hit_id`` is.
* ``world.parquet``: the static primitives, for maps: ``kind`` (circle or line), ``x0``, ``y0``,
  ``x1``, ``y1`` (a circle stores centre and radius as x0, y0, x1), ``object_id``,
  ``object_class``.

The schema metadata of ``scans.parquet`` holds the scenario name, seed, sensor preset, sensor model
settings and legdet version (JSON under ``legdet.recording``).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from numpy.typing import NDArray

from legdet.errors import DataFileError
from legdet.io.atomic import atomic_write
from legdet.sensors.laser import Scan, SensorSpec, sensor
from legdet.sim.world import World

__all__ = ["KEYPOINTS", "Recording", "read_recording", "write_recording"]

KEYPOINTS = ("hip", "left_knee", "right_knee", "left_ankle", "right_ankle")
"""Names of the 3D keypoints of every person, in the order of ``Recording.keypoints``."""


@dataclass(frozen=True)
class Recording:
    """Scans of one simulated scenario with their ground truth (world frame, metres, radians).

    Attributes:
        scenario: Scenario name.
        seed: Seed it was made from.
        sensor_name: Sensor preset.
        stamp: Time of each scan (s), shape (n_scans,).
        ranges: Measured range per beam, shape (n_scans, n_beams), float32.
        hit_id: Object hit per beam (-1 none), shape (n_scans, n_beams).
        hit_class: ObjectClass hit per beam, shape (n_scans, n_beams).
        mixed: Whether a beam is a mixed pixel, shape (n_scans, n_beams).
        robot_pose: Laser pose x, y, yaw at the start of each sweep, shape (n_scans, 3).
        person_scan: Scan index of each person row, shape (n_rows,).
        person_id: Person of each row.
        person_pose: 0 standing, 1 walking, 2 sitting.
        person_xy: Person position, shape (n_rows, 2).
        leg_xy: Leg cross-sections at laser height, left and right, shape (n_rows, 2, 2).
        leg_visible: Whether each leg is its own blob (False: merged into the other's), (n_rows, 2).
        keypoints: 3D keypoints (:data:`KEYPOINTS`), shape (n_rows, 5, 3).
        object_id: Every object id, shape (n_objects,).
        object_class: ObjectClass of each object.
        object_person: Person of each object (-1 for non-people).
        world: The static primitives (for maps).
        metadata: Settings of the run, as strings.
    """

    scenario: str
    seed: int
    sensor_name: str
    stamp: NDArray[np.float64]
    ranges: NDArray[np.float32]
    hit_id: NDArray[np.int32]
    hit_class: NDArray[np.int8]
    mixed: NDArray[np.bool_]
    robot_pose: NDArray[np.float64]
    person_scan: NDArray[np.int64]
    person_id: NDArray[np.int32]
    person_pose: NDArray[np.int8]
    person_xy: NDArray[np.float64]
    leg_xy: NDArray[np.float64]
    leg_visible: NDArray[np.bool_]
    keypoints: NDArray[np.float64]
    object_id: NDArray[np.int32]
    object_class: NDArray[np.int8]
    object_person: NDArray[np.int32]
    world: World
    metadata: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        n, beams = self.ranges.shape
        for name in ("hit_id", "hit_class", "mixed"):
            if getattr(self, name).shape != (n, beams):
                msg = f"recording {self.scenario}: {name} has shape {getattr(self, name).shape}"
                raise DataFileError(msg)
        if self.stamp.shape != (n,) or self.robot_pose.shape != (n, 3):
            msg = f"recording {self.scenario}: stamp or robot_pose do not have {n} rows"
            raise DataFileError(msg)

    @property
    def sensor(self) -> SensorSpec:
        """The sensor preset."""
        return sensor(self.sensor_name)

    @property
    def n_scans(self) -> int:
        """Number of scans."""
        return int(self.ranges.shape[0])

    def scans(self) -> list[Scan]:
        """The scans, in the laser frame."""
        spec = self.sensor
        return [
            spec.make_scan(self.ranges[k], stamp=float(self.stamp[k])) for k in range(self.n_scans)
        ]

    def beam_person(self) -> NDArray[np.int32]:
        """Person hit by each beam (-1 when the beam hit no person), (n_scans, n_beams)."""
        lookup = dict(zip(self.object_id.tolist(), self.object_person.tolist(), strict=True))
        ids = np.unique(self.hit_id)
        table = np.array([lookup.get(int(i), -1) for i in ids], np.int32)
        return table[np.searchsorted(ids, self.hit_id)]


def _list_column(values: NDArray[np.generic], kind: pa.DataType) -> pa.Array:
    n, width = values.shape
    flat = pa.array(values.reshape(-1), type=kind)
    return (
        pa.FixedSizeListArray.from_arrays(flat, width) if n else pa.array([], pa.list_(kind, width))
    )


def write_recording(recording: Recording, folder: Path) -> None:
    """Write a recording to a folder (atomically: the folder appears only when complete).

    Args:
        recording: The recording.
        folder: Destination folder; replaced if it exists.
    """
    r = recording
    meta = {
        "scenario": r.scenario,
        "seed": r.seed,
        "sensor": r.sensor_name,
        **r.metadata,
    }
    scans = pa.table(
        {
            "scan_index": pa.array(np.arange(r.n_scans), pa.int64()),
            "stamp": pa.array(r.stamp, pa.float64()),
            "robot_x": pa.array(r.robot_pose[:, 0]),
            "robot_y": pa.array(r.robot_pose[:, 1]),
            "robot_yaw": pa.array(r.robot_pose[:, 2]),
            "ranges": _list_column(r.ranges, pa.float32()),
            "hit_id": _list_column(r.hit_id, pa.int32()),
            "hit_class": _list_column(r.hit_class, pa.int8()),
            "mixed": _list_column(r.mixed, pa.bool_()),
        }
    ).replace_schema_metadata({"legdet.recording": json.dumps(meta)})
    people_cols: dict[str, pa.Array] = {
        "scan_index": pa.array(r.person_scan, pa.int64()),
        "person_id": pa.array(r.person_id, pa.int32()),
        "pose": pa.array(r.person_pose, pa.int8()),
        "x": pa.array(r.person_xy[:, 0]),
        "y": pa.array(r.person_xy[:, 1]),
        "left_x": pa.array(r.leg_xy[:, 0, 0]),
        "left_y": pa.array(r.leg_xy[:, 0, 1]),
        "right_x": pa.array(r.leg_xy[:, 1, 0]),
        "right_y": pa.array(r.leg_xy[:, 1, 1]),
        "left_visible": pa.array(r.leg_visible[:, 0]),
        "right_visible": pa.array(r.leg_visible[:, 1]),
    }
    for j, name in enumerate(KEYPOINTS):
        people_cols[name] = _list_column(np.ascontiguousarray(r.keypoints[:, j, :]), pa.float64())
    objects = pa.table(
        {
            "object_id": pa.array(r.object_id, pa.int32()),
            "object_class": pa.array(r.object_class, pa.int8()),
            "person_id": pa.array(r.object_person, pa.int32()),
        }
    )
    w = r.world
    n_c, n_l = w.circles.shape[0], w.lines.shape[0]
    world = pa.table(
        {
            "kind": pa.array(["circle"] * n_c + ["line"] * n_l),
            "x0": pa.array(np.concatenate([w.circles[:, 0], w.lines[:, 0]])),
            "y0": pa.array(np.concatenate([w.circles[:, 1], w.lines[:, 1]])),
            "x1": pa.array(np.concatenate([w.circles[:, 2], w.lines[:, 2]])),
            "y1": pa.array(np.concatenate([np.zeros(n_c), w.lines[:, 3]])),
            "object_id": pa.array(np.concatenate([w.circle_id, w.line_id]), pa.int32()),
            "object_class": pa.array(np.concatenate([w.circle_class, w.line_class]), pa.int8()),
        }
    )
    with atomic_write(Path(folder), overwrite=True) as tmp:
        tmp.mkdir(parents=True)
        for name, table in (
            ("scans", scans),
            ("people", pa.table(people_cols)),
            ("objects", objects),
            ("world", world),
        ):
            with (tmp / f"{name}.parquet").open("wb") as stream:  # pyarrow: UTF-8 names only
                pq.write_table(table, stream)


def _matrix(table: pa.Table, column: str, dtype: type[np.generic]) -> NDArray[Any]:
    col = table.column(column).combine_chunks()
    n = len(col)
    if n == 0:
        return np.zeros((0, col.type.list_size), dtype)
    return np.asarray(col.flatten().to_numpy(zero_copy_only=False), dtype).reshape(n, -1)


def read_recording(folder: Path) -> Recording:
    """Read a recording written by :func:`write_recording`.

    Args:
        folder: The recording's folder.

    Returns:
        The recording.

    Raises:
        DataFileError: If a file or column is missing or unreadable (the message names it).
    """
    folder = Path(folder)
    tables = {}
    for name in ("scans", "people", "objects", "world"):
        path = folder / f"{name}.parquet"
        if not path.is_file():
            msg = f"{folder}: not a legdet recording ({path.name} is missing)"
            raise DataFileError(msg)
        try:
            with path.open("rb") as stream:  # a file object: pyarrow takes only UTF-8 names
                tables[name] = pq.read_table(stream)
        except (pa.ArrowException, OSError) as err:
            msg = f"{path}: not a readable Parquet file: {err}"
            raise DataFileError(msg) from err
    scans, people, objects, world = (tables[k] for k in ("scans", "people", "objects", "world"))
    try:
        meta = json.loads((scans.schema.metadata or {})[b"legdet.recording"])
        keypoints = np.stack(
            [_matrix(people, name, np.float64).reshape(-1, 3) for name in KEYPOINTS], axis=1
        )
        kinds = world.column("kind").to_pylist()
        is_circle = np.array([k == "circle" for k in kinds], bool)
        wx0, wy0, wx1, wy1 = (world.column(c).to_numpy() for c in ("x0", "y0", "x1", "y1"))
        wid = world.column("object_id").to_numpy()
        wcls = world.column("object_class").to_numpy()
        return Recording(
            scenario=str(meta.pop("scenario")),
            seed=int(meta.pop("seed")),
            sensor_name=str(meta.pop("sensor")),
            stamp=scans.column("stamp").to_numpy(),
            ranges=_matrix(scans, "ranges", np.float32),
            hit_id=_matrix(scans, "hit_id", np.int32),
            hit_class=_matrix(scans, "hit_class", np.int8),
            mixed=_matrix(scans, "mixed", np.bool_),
            robot_pose=np.column_stack(
                [scans.column(c).to_numpy() for c in ("robot_x", "robot_y", "robot_yaw")]
            ).reshape(-1, 3),
            person_scan=people.column("scan_index").to_numpy(),
            person_id=people.column("person_id").to_numpy(),
            person_pose=people.column("pose").to_numpy(),
            person_xy=np.column_stack([people.column("x"), people.column("y")]).reshape(-1, 2),
            leg_xy=np.stack(
                [
                    np.column_stack([people.column("left_x"), people.column("left_y")]),
                    np.column_stack([people.column("right_x"), people.column("right_y")]),
                ],
                axis=1,
            ).reshape(-1, 2, 2),
            leg_visible=np.column_stack(
                [people.column("left_visible"), people.column("right_visible")]
            ).reshape(-1, 2),
            keypoints=keypoints,
            object_id=objects.column("object_id").to_numpy(),
            object_class=objects.column("object_class").to_numpy(),
            object_person=objects.column("person_id").to_numpy(),
            world=World(
                circles=np.column_stack([wx0, wy0, wx1])[is_circle],
                circle_id=wid[is_circle],
                circle_class=wcls[is_circle],
                lines=np.column_stack([wx0, wy0, wx1, wy1])[~is_circle],
                line_id=wid[~is_circle],
                line_class=wcls[~is_circle],
            ),
            metadata={str(k): str(v) for k, v in meta.items()},
        )
    except (KeyError, ValueError, TypeError, pa.ArrowException) as err:
        msg = f"{folder}: malformed recording: {err}"
        raise DataFileError(msg) from err
