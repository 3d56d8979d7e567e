"""The auto-labelling job: (scan, image) pairs in, a labelled feature table out, in chunks.

:func:`autolabel_pairs` runs the core per pair: segments and features exactly as training computes
them (:func:`legdet.pipeline.extract_features`), boxes around the projected segments for
one-person pose models (:func:`segment_rois`), the keypoint detector, and the labelling rule
(:func:`legdet.autolabel.rule.label_scan`). Only one image is in memory at a time.

:func:`autolabel_recording` runs it over a recording and writes the table so that an interrupted
run loses nothing already written:

* every chunk of ``autolabel.chunk_scans`` pairs is written atomically to
  ``OUT.parts/chunk-NNNNNN.parquet`` (its stats in its metadata), beside ``OUT.parts/run.json``
  which holds what the parts depend on (recording, topics, backend, config, calibration);
* a re-run with the same settings resumes after the last complete chunk (one with other settings
  discards the old parts); with the synthetic backend the keypoints of a frame depend only on the
  seed and the frame's stamp, so a resumed run gives the same table as an uninterrupted one;
* at the end all parts are joined and written atomically to ``OUT``, and ``OUT.parts`` is
  removed. The table's metadata records the calibration (file and values), the backend, the
  labelling thresholds (``autolabel.config``) and the stats (``autolabel.stats``).
"""

from __future__ import annotations

import hashlib
import json
import logging
import shutil
from collections.abc import Callable, Iterable, Iterator
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from legdet.autolabel.keypoints import Frame, KeypointDetector, Keypoints
from legdet.autolabel.recording import open_recording
from legdet.autolabel.rule import ScanLabels, label_scan
from legdet.config import AutolabelConfig, Config
from legdet.errors import DataFileError
from legdet.features.table import FeatureTable
from legdet.io.atomic import atomic_write
from legdet.io.tables import read_feature_table, write_feature_table
from legdet.pipeline import extract_features
from legdet.segment.segments import Segments
from legdet.sensors.camera import MIN_DEPTH_M, Calibration
from legdet.sensors.laser import Scan

__all__ = [
    "AutolabelStats",
    "LabelledChunk",
    "LabelledFrame",
    "autolabel_pairs",
    "autolabel_recording",
    "calibration_record",
    "segment_rois",
]

log = logging.getLogger(__name__)

_ROI_MERGE_IOU = 0.5
"""Boxes overlapping more than this (intersection over union) are merged into one."""


@dataclass(frozen=True)
class AutolabelStats:
    """Counts of an auto-labelling run (of a chunk, or of a whole recording).

    Attributes:
        scans: Scans read (in a chunk: scans paired).
        frames: Images read (in a chunk: images paired).
        pairs: Scan-image pairs labelled.
        unmatched_scans: Scans without an image within ``max_sync_s``.
        unmatched_frames: Images without a scan.
        legs: Segments labelled 1.
        negatives: Segments labelled 0.
        unknown: Segments labelled -1.
        out_of_view: Segments not wholly in the camera's view (unknown).
        ignored: Segments in view made unknown by an ignore zone.
        people: People found by the keypoint detector.
        uncertain_people: People found with a low score or fewer than two legs matched.
        legs_used: Legs (of people) with confident knee and ankle, of confident people.
        legs_matched: Legs (of people) matched to a segment.
    """

    scans: int = 0
    frames: int = 0
    pairs: int = 0
    unmatched_scans: int = 0
    unmatched_frames: int = 0
    legs: int = 0
    negatives: int = 0
    unknown: int = 0
    out_of_view: int = 0
    ignored: int = 0
    people: int = 0
    uncertain_people: int = 0
    legs_used: int = 0
    legs_matched: int = 0

    def __add__(self, other: AutolabelStats) -> AutolabelStats:
        """Return the sum of two counts."""
        return AutolabelStats(
            **{f.name: getattr(self, f.name) + getattr(other, f.name) for f in fields(self)}
        )

    def as_dict(self) -> dict[str, int]:
        """Return the counts by name."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> AutolabelStats:
        """Return the counts stored by :meth:`as_dict`."""
        return cls(**{f.name: int(data.get(f.name, 0)) for f in fields(cls)})


@dataclass(frozen=True)
class LabelledChunk:
    """The labelled rows of a chunk of pairs.

    Attributes:
        table: Features and labels (1/0/-1) of the chunk's scans, rows in the order of
            :func:`legdet.pipeline.extract_features` for the same scans.
        stats: The chunk's counts.
    """

    table: FeatureTable
    stats: AutolabelStats


@dataclass(frozen=True)
class LabelledFrame:
    """Everything about one labelled pair, for overlays (handed to ``on_frame``).

    Attributes:
        scan_index: Index of the pair in the run.
        scan: The scan.
        frame: The image (with the rois the detector got).
        segments: The scan's segments.
        keypoints: The people found.
        labels: The rule's labels and assignments.
    """

    scan_index: int
    scan: Scan
    frame: Frame
    segments: Segments
    keypoints: Keypoints
    labels: ScanLabels


def segment_rois(
    segments: Segments, calibration: Calibration, config: AutolabelConfig
) -> NDArray[np.int64]:
    """Return image boxes where a person standing on each leg-sized segment would appear.

    Each segment no wider than ``roi_max_extent_m`` gets a box from the floor to ``roi_height_m``
    above it, ``roi_width_m`` wide across the line of sight, projected and clipped to the image;
    boxes overlapping by more than half (IoU) are merged into their union.

    Args:
        segments: The segments of one scan.
        calibration: The camera and its pose relative to the laser.
        config: The roi sizes.

    Returns:
        Boxes ``x0, y0, x1, y1`` (px, x1 and y1 exclusive), shape (k, 4).
    """
    if segments.n_segments == 0:
        return np.zeros((0, 4), np.int64)
    first, last = segments.offsets[:-1], segments.offsets[1:] - 1
    width = np.hypot(segments.x[last] - segments.x[first], segments.y[last] - segments.y[first])
    cx, cy = segments.centroids()
    keep = width <= config.roi_max_extent_m
    cx, cy = cx[keep], cy[keep]
    eye = calibration.extrinsics.camera_position
    sight = np.column_stack([cx - eye[0], cy - eye[1]])
    across = np.column_stack([-sight[:, 1], sight[:, 0]])
    across /= np.maximum(np.hypot(across[:, 0], across[:, 1]), 1e-9)[:, None]
    half = 0.5 * config.roi_width_m
    floor = -calibration.laser_height_m
    corners = np.stack(
        [
            np.column_stack(
                [cx + s * half * across[:, 0], cy + s * half * across[:, 1], np.full(cx.size, z)]
            )
            for s in (-1.0, 1.0)
            for z in (floor, floor + config.roi_height_m)
        ],
        axis=1,
    ).reshape(-1, 3)
    uv, _ = calibration.project(corners)
    in_front = (calibration.to_camera(corners)[:, 2] > MIN_DEPTH_M).reshape(-1, 4).all(axis=1)
    uv = uv.reshape(-1, 4, 2)[in_front]
    cam = calibration.camera
    lo = np.clip(np.floor(uv.min(axis=1)), 0, [cam.width, cam.height])
    hi = np.clip(np.ceil(uv.max(axis=1)) + 1, 0, [cam.width, cam.height])
    boxes = np.column_stack([lo, hi]).astype(np.int64)
    boxes = boxes[(boxes[:, 2] - boxes[:, 0] >= 2) & (boxes[:, 3] - boxes[:, 1] >= 2)]
    return _merge_boxes(boxes)


def _merge_boxes(boxes: NDArray[np.int64]) -> NDArray[np.int64]:
    """Merge boxes that overlap by more than :data:`_ROI_MERGE_IOU` into their unions."""
    merged: list[NDArray[np.int64]] = []
    area = (boxes[:, 2] - boxes[:, 0]) * (boxes[:, 3] - boxes[:, 1])
    for box in boxes[np.argsort(-area, kind="stable")]:
        for k, kept in enumerate(merged):
            ix = max(0, min(box[2], kept[2]) - max(box[0], kept[0]))
            iy = max(0, min(box[3], kept[3]) - max(box[1], kept[1]))
            inter = ix * iy
            union = (
                (box[2] - box[0]) * (box[3] - box[1])
                + (kept[2] - kept[0]) * (kept[3] - kept[1])
                - inter
            )
            if inter > _ROI_MERGE_IOU * union:
                merged[k] = np.concatenate(
                    [np.minimum(box[:2], kept[:2]), np.maximum(box[2:], kept[2:])]
                )
                break
        else:
            merged.append(box)
    return np.array(merged, np.int64).reshape(-1, 4)


def _check_size(frame: Frame, calibration: Calibration, recording: str, index: int) -> None:
    h, w = frame.image.shape[:2]
    cam = calibration.camera
    if (w, h) != (cam.width, cam.height):
        msg = (
            f"{recording}: the image of pair {index} (stamp {frame.stamp:.6f} s) is {w}x{h} px; "
            f"the calibration is for {cam.width}x{cam.height} px"
        )
        raise DataFileError(msg)


def _chunk(
    tables: list[FeatureTable], stats: AutolabelStats, detector: KeypointDetector, config: Config
) -> LabelledChunk:
    table = FeatureTable.concatenate(tables)
    metadata = {
        **table.metadata,
        "autolabel.backend": detector.name,
        "autolabel.config": json.dumps(config.autolabel.model_dump()),
        "autolabel.stats": json.dumps(stats.as_dict()),
    }
    return LabelledChunk(replace(table, metadata=metadata), stats)


def autolabel_pairs(
    pairs: Iterable[tuple[Scan, Frame]],
    detector: KeypointDetector,
    calibration: Calibration,
    config: Config,
    *,
    recording: str,
    source: str = "bag",
    first_scan_index: int = 0,
    on_frame: Callable[[LabelledFrame], None] | None = None,
) -> Iterator[LabelledChunk]:
    """Label synchronised (scan, image) pairs, chunk by chunk.

    Args:
        pairs: The pairs, in recording order (a stream: one image is held at a time).
        detector: The keypoint detector.
        calibration: The camera and its pose relative to the laser.
        config: Segmentation, features and labelling settings (``autolabel.chunk_scans`` pairs
            per chunk).
        recording: Name of the recording, stored in every row.
        source: Kind of source, stored in every row.
        first_scan_index: Scan index of the first pair (to resume a run).
        on_frame: Called with every labelled pair (for overlays).

    Yields:
        The labelled chunks.

    Raises:
        DataFileError: If an image's size differs from the calibrated camera's.
    """
    tables: list[FeatureTable] = []
    stats = AutolabelStats()
    for index, (scan, frame) in enumerate(pairs, start=first_scan_index):
        _check_size(frame, calibration, recording, index)
        segments, table = extract_features(
            [scan], config, source=source, recording=recording, first_scan_index=index
        )
        framed = replace(frame, rois=segment_rois(segments, calibration, config.autolabel))
        keypoints = detector.detect(framed)
        labels = label_scan(segments, keypoints, calibration, config.autolabel)
        tables.append(table.with_labels(labels.label))
        stats += AutolabelStats(scans=1, frames=1, pairs=1, **labels.counts())
        if on_frame is not None:
            on_frame(LabelledFrame(index, scan, framed, segments, keypoints, labels))
        if len(tables) == config.autolabel.chunk_scans:
            yield _chunk(tables, stats, detector, config)
            tables, stats = [], AutolabelStats()
    if tables:
        yield _chunk(tables, stats, detector, config)


def calibration_record(calibration: Calibration) -> dict[str, Any]:
    """Return the values of a calibration as plain JSON data (for metadata and run keys)."""
    cam, ext = calibration.camera, calibration.extrinsics
    return {
        "width": cam.width,
        "height": cam.height,
        "matrix": cam.matrix.tolist(),
        "distortion": cam.distortion.tolist(),
        "rotation": ext.rotation.tolist(),
        "translation": ext.translation.tolist(),
        "laser_height_m": calibration.laser_height_m,
    }


def _file_identities(path: Path) -> list[list[object]]:
    """List the name, size, inode and modification time (ns) of a recording's files.

    A recording replaced at the same path then does not resume the old run's parts.
    """
    files = sorted(p for p in path.rglob("*") if p.is_file()) if path.is_dir() else [path]
    found: list[list[object]] = []
    for p in files:
        st = p.stat()
        name = p.name if p == path else str(p.relative_to(path))
        found.append([name, st.st_size, st.st_ino, st.st_mtime_ns])  # lists: as JSON reads them
    return found


def _model_identity(path: object) -> str | None:
    """The SHA-256 of a pose model file (a backend's ``path``), None for a backend without."""
    if not isinstance(path, Path) or not path.is_file():
        return None
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _part(parts: Path, index: int) -> Path:
    return parts / f"chunk-{index:06d}.parquet"


def _resume(parts: Path, key: dict[str, Any]) -> tuple[int, AutolabelStats, int]:
    """Return the parts already done, their stats and the pairs they hold; reset stale parts."""
    run_file = parts / "run.json"
    if parts.exists():
        try:
            stored = json.loads(run_file.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            stored = None
        if stored != key:
            log.warning("%s: parts of a run with other settings; starting over", parts)
            shutil.rmtree(parts)
    if not parts.exists():
        parts.mkdir(parents=True)
        with atomic_write(run_file) as tmp:
            tmp.write_text(json.dumps(key, indent=1), encoding="utf-8")
    n_parts, stats = 0, AutolabelStats()
    while _part(parts, n_parts).is_file():
        table = read_feature_table(_part(parts, n_parts))
        stats += AutolabelStats.from_dict(json.loads(table.metadata["autolabel.stats"]))
        n_parts += 1
    return n_parts, stats, stats.pairs


def autolabel_recording(
    path: Path,
    out: Path,
    calibration: Calibration,
    detector: KeypointDetector,
    config: Config,
    *,
    on_frame: Callable[[LabelledFrame], None] | None = None,
    progress: Callable[[int, int], None] | None = None,
    scan_topic: str | None = None,
    image_topic: str | None = None,
    calibration_file: Path | None = None,
) -> AutolabelStats:
    """Label a recording and write its feature table (Parquet), resumably.

    Args:
        path: The recording (bag or folder, :func:`legdet.autolabel.recording.open_recording`).
        out: The labelled feature table to write (``.parquet``), for ``legdet train``.
        calibration: The camera and its pose relative to the laser.
        detector: The keypoint detector.
        config: All settings.
        on_frame: Called with every labelled pair, e.g. to draw it
            (:func:`legdet.plot.overlay.overlay_writer`), or None.
        progress: Called with (pairs done, pairs in all) after every pair.
        scan_topic: LaserScan topic of a bag (default: the only one).
        image_topic: Image topic of a bag (default: the only one).
        calibration_file: The file the calibration came from, recorded in the metadata.

    Returns:
        The counts of the whole recording.

    Raises:
        DataFileError: If the recording cannot be read, no scan has an image, or a part or the
            output cannot be written.
    """
    path, out = Path(path), Path(out)
    rec = open_recording(
        path, max_sync_s=config.autolabel.max_sync_s, scan_topic=scan_topic, image_topic=image_topic
    )
    total = rec.sync.n_pairs
    if total == 0:
        msg = (
            f"{path}: no scan has an image within max_sync_s = {config.autolabel.max_sync_s} s "
            f"({rec.scan_stamps.size} scans, {rec.image_stamps.size} images)"
        )
        raise DataFileError(msg)
    key = {
        "recording": str(path.resolve()),
        "recording_files": _file_identities(path),
        "scan_topic": rec.scan_topic,
        "image_topic": rec.image_topic,
        "backend": detector.name,
        "backend_seed": getattr(detector, "seed", None),
        "backend_model": _model_identity(getattr(detector, "path", None)),
        "config": config.model_dump(),
        "calibration": calibration_record(calibration),
    }
    parts = out.with_name(out.name + ".parts")
    n_parts, stats, done = _resume(parts, key)
    if progress is not None:
        progress(done, total)
    each = on_frame

    if progress is not None:
        report = progress

        def each(item: LabelledFrame) -> None:
            if on_frame is not None:
                on_frame(item)
            report(item.scan_index + 1, total)

    chunks = autolabel_pairs(
        rec.pairs(start=done),
        detector,
        calibration,
        config,
        recording=path.name,
        source=rec.source,
        first_scan_index=done,
        on_frame=each,
    )
    for chunk in chunks:
        write_feature_table(chunk.table, _part(parts, n_parts))
        stats += chunk.stats
        n_parts += 1
    table = FeatureTable.concatenate([read_feature_table(_part(parts, k)) for k in range(n_parts)])
    stats = replace(
        stats,
        scans=int(rec.scan_stamps.size),
        frames=int(rec.image_stamps.size),
        unmatched_scans=int(rec.sync.unmatched_scans.size),
        unmatched_frames=int(rec.sync.unmatched_images.size),
    )
    metadata = {
        **table.metadata,
        "autolabel.recording": str(path),
        "autolabel.scan_topic": str(rec.scan_topic),
        "autolabel.image_topic": str(rec.image_topic),
        "autolabel.calibration_file": "" if calibration_file is None else str(calibration_file),
        "autolabel.calibration": json.dumps(calibration_record(calibration)),
        "autolabel.stats": json.dumps(stats.as_dict()),
    }
    write_feature_table(replace(table, metadata=metadata), out)
    shutil.rmtree(parts)
    return stats
