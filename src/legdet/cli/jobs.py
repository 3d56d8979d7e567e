"""The jobs of one recording: what ``extract``, ``label``, ``detect`` and ``autolabel`` do to one.

Each command runs the same function on one recording whether it was given one input (``--out``)
or many (``--out-dir``, :mod:`legdet.cli.batch`). The jobs are frozen dataclasses of plain
fields (paths, option values, the config), so Dask can send them to its workers, which import
this module by name; what a job reads from its recording (topics, transforms) it reads there.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import typer

from legdet.cli.options import source_kind
from legdet.cli.stream import StreamOptions, output_scan_topic, stream_options, stream_summary
from legdet.errors import ConfigError, DataFileError

if TYPE_CHECKING:
    from legdet.autolabel.run import AutolabelStats
    from legdet.config import Config
    from legdet.detect.detector import LegDetector
    from legdet.detect.output import DetectionRecord
    from legdet.detect.stream import StreamCounts
    from legdet.features.table import FeatureTable

__all__ = [
    "AutolabelJob",
    "DetectJob",
    "ExtractJob",
    "LabelJob",
    "LabelMode",
    "autolabel_one",
    "detect_recording",
    "extract_recording",
    "label_recording",
    "labels_summary",
    "only_scan_topic",
]

LabelMode = Literal["positions", "negative", "background"]


def only_scan_topic(bag: Path) -> str:
    """Return the only scan topic of a bag.

    Raises:
        DataFileError: If the bag has none or several (they are listed).
    """
    from legdet.io import scan_topics

    topics = scan_topics(bag)
    if len(topics) != 1:
        msg = f"{bag}: choose a LaserScan topic with --topic; topics: {', '.join(topics) or 'none'}"
        raise DataFileError(msg)
    return topics[0]


def detect_recording(
    source: Path,
    out: Path,
    options: StreamOptions,
    detectors: list[LegDetector],
    on_scan: Callable[[int], None] | None = None,
) -> tuple[int, int, int, StreamCounts]:
    """Detect legs and people in every scan of a recording and write them to ``out``.

    Args:
        source: The recording.
        out: The detections to write (any of ``DETECTION_SUFFIXES``), atomically.
        options: Its topics, region and frame (:func:`legdet.cli.stream.stream_options`).
        detectors: One detector per topic.
        on_scan: Called with the number of scans done after each scan (progress).

    Returns:
        The scans, legs and people written, and what the stream counted (left out, joined).
    """
    from legdet.detect.output import DetectionRecord, write_detections
    from legdet.detect.stream import StreamCounts

    totals = {"legs": 0, "people": 0}
    counts = StreamCounts()

    def records() -> Iterator[DetectionRecord]:
        for index, (scan, found) in enumerate(options.records(source, detectors, counts)):
            totals["legs"] += found.legs.n
            totals["people"] += found.people.n
            if on_scan is not None:
                on_scan(index + 1)
            yield DetectionRecord(scan, found)

    n = write_detections(out, records(), scan_topic=output_scan_topic(source, options.topics[0]))
    return n, totals["legs"], totals["people"], counts


def extract_recording(
    source: Path,
    out: Path,
    topic: str | None,
    config: Config,
    on_scans: Callable[[int], None] | None = None,
) -> FeatureTable:
    """Write the features of every segment of a recording to ``out``.

    Args:
        source: The recording.
        out: The Parquet file to write (atomically).
        topic: Its scan topic (None: the only one).
        config: Segmentation, feature and point-cloud settings.
        on_scans: Called with the scans done so far, chunk by chunk (progress).

    Returns:
        The table written.

    Raises:
        DataFileError: If the recording has no scans (nothing is written).
    """
    from legdet.features.table import FeatureTable
    from legdet.io import open_scans
    from legdet.io.tables import write_feature_table
    from legdet.pipeline import extract_features_chunked

    tables: list[FeatureTable] = []
    for done, table in extract_features_chunked(
        open_scans(source, topic, config.pointcloud),
        config,
        source=source_kind(source),
        recording=source.name,
    ):
        tables.append(table)
        if on_scans is not None:
            on_scans(done)
    if not tables:
        msg = f"{source}: no scans{f' on topic {topic}' if topic else ''}; nothing written"
        raise DataFileError(msg)
    result = FeatureTable.concatenate(tables)
    write_feature_table(result, out)
    return result


def label_recording(
    bag: Path,
    mode: LabelMode,
    topic: str | None,
    positions: str | None,
    radius: float,
    config: Config,
) -> FeatureTable:
    """Label the segments of one bag: legs at positions, every one negative, or a background.

    Args:
        bag: The bag.
        mode: ``positions`` (legs at the PoseArrays of topic ``positions``), ``negative`` or
            ``background`` (a standing scanner).
        topic: The LaserScan topic (None: the only one; every one for ``negative``).
        positions: The positions topic (for ``positions``).
        radius: Position match radius (m).
        config: All settings.

    Returns:
        The labelled feature table.
    """
    from legdet.learn.background import background_table
    from legdet.learn.positions import labelled_positions_table, negatives_table

    if mode == "negative":
        return negatives_table(bag, [topic] if topic else None, config)
    if mode == "background":
        return background_table(bag, topic or only_scan_topic(bag), config)
    return labelled_positions_table(
        bag, topic or only_scan_topic(bag), str(positions), config, radius
    )


def labels_summary(table: FeatureTable) -> str:
    """Return the counts of a labelled table in one line: segments, legs, not legs, unknown."""
    import numpy as np

    legs, not_legs = int(np.sum(table.label == 1)), int(np.sum(table.label == 0))
    return (
        f"{table.n_rows} segments: {legs} legs, {not_legs} not legs, "
        f"{table.n_rows - legs - not_legs} unknown"
    )


@dataclass(frozen=True)
class ExtractJob:
    """``legdet extract`` of one recording: its feature table."""

    topic: str | None
    config: Config

    def __call__(self, source: Path, out: Path) -> str:
        """Extract ``source`` to ``out`` and summarise it."""
        table = extract_recording(source, out, self.topic, self.config)
        return f"{table.n_rows} segments x {len(table.columns)} features ({table.feature_set})"


@dataclass(frozen=True)
class LabelJob:
    """``legdet label`` of one bag: its labelled feature table."""

    mode: LabelMode
    topic: str | None
    positions: str | None
    radius: float
    config: Config

    def __call__(self, source: Path, out: Path) -> str:
        """Label ``source``, write the table to ``out`` and summarise it."""
        from legdet.io.tables import write_feature_table

        table = label_recording(
            source, self.mode, self.topic, self.positions, self.radius, self.config
        )
        write_feature_table(table, out)
        return labels_summary(table)


@dataclass(frozen=True)
class DetectJob:
    """``legdet detect`` of one recording: its legs and people, scan by scan.

    The stream options travel as given on the command line (checked there before any work:
    :func:`legdet.cli.stream.check_stream_options`); each recording reads its own topics
    (``--topic all``) and transforms (``--frame``).
    """

    topics: tuple[str, ...] | None = None
    frame: str | None = None
    static_poses: Path | None = None
    fov: str | None = None
    range_m: str | None = None
    model: Path | None = None
    config_path: Path | None = None
    threshold: float | None = None

    def __call__(self, source: Path, out: Path) -> str:
        """Detect in ``source``, write to ``out`` and summarise it."""
        try:
            options = stream_options(
                source,
                None if self.topics is None else list(self.topics),
                self.frame,
                self.static_poses,
                self.fov,
                self.range_m,
            )
        except typer.BadParameter as err:  # --topic all: this recording's lasers need a frame
            msg = f"{source}: {err.param_hint}: {err.message}"
            raise ConfigError(msg) from err
        detectors = options.detectors(self.model, self.config_path, self.threshold)
        n, legs, people, counts = detect_recording(source, out, options, detectors)
        return "; ".join(
            [f"{n} scans: {legs} legs, {people} people", *stream_summary(options, counts)]
        )


@dataclass(frozen=True)
class AutolabelJob:
    """``legdet autolabel`` of one recording: its segments labelled from its camera."""

    calib: Path
    keypoints: str
    pose_model: Path | None
    scan_topic: str | None
    image_topic: str | None
    config_path: Path | None
    seed: int
    overlays: Path | None = None

    def __call__(self, source: Path, out: Path) -> str:
        """Auto-label ``source`` to ``out`` (overlays in a subfolder named after it)."""
        from legdet.batch import output_name

        overlays = None if self.overlays is None else self.overlays / output_name(source)
        stats = autolabel_one(self, source, out, overlays)
        return (
            f"{stats.pairs} pairs, {stats.legs + stats.negatives + stats.unknown:,} segments "
            f"({stats.legs:,} legs, {stats.negatives:,} negatives)"
        )


def autolabel_one(
    job: AutolabelJob,
    recording: Path,
    out: Path,
    overlays: Path | None,
    progress: Callable[[int, int], None] | None = None,
) -> AutolabelStats:
    """Auto-label one recording with a job's settings and write its table to ``out``.

    Args:
        job: The settings of the command (calibration, keypoint backend, topics, config, seed).
        recording: The recording.
        out: The labelled feature table to write (resumably, OUT.parts/).
        overlays: Folder of a PNG per labelled pair, or None.
        progress: Called with (pairs done, pairs in all).

    Returns:
        The counts of the recording.
    """
    # the backends load onnxruntime (and mediapipe): only when the command runs
    from legdet.autolabel.backends import make_keypoint_detector
    from legdet.autolabel.calibfile import read_calibration
    from legdet.autolabel.run import autolabel_recording
    from legdet.config import load_config
    from legdet.plot.overlay import overlay_writer

    config = load_config(job.config_path)
    calibration = read_calibration(job.calib)
    detector = make_keypoint_detector(
        job.keypoints,
        calibration=calibration,
        config=config.autolabel,
        model_path=job.pose_model,
        seed=job.seed,
    )
    try:
        return autolabel_recording(
            recording,
            out,
            calibration,
            detector,
            config,
            on_frame=None
            if overlays is None
            else overlay_writer(overlays, calibration, config.autolabel),
            progress=progress,
            scan_topic=job.scan_topic,
            image_topic=job.image_topic,
            calibration_file=job.calib,
        )
    finally:
        close = getattr(detector, "close", None)
        if callable(close):
            close()
