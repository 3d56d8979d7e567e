"""The jobs of many recordings: what ``extract``, ``label``, ``detect`` and ``autolabel`` do to one.

Each command runs the same function on one recording whether it was given one input (``--out``)
or many (``--out-dir``, :mod:`legdet.cli.batch`). The jobs are frozen dataclasses of plain
fields, so Dask can send them to its workers, which import this module by name.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Literal

from legdet.cli.options import source_kind
from legdet.config import Config, load_config
from legdet.errors import DataFileError
from legdet.io import laserscan_topics, open_scans

if TYPE_CHECKING:
    from legdet.autolabel.run import AutolabelStats
    from legdet.detect.detector import LegDetector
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
    "load_detector",
    "only_scan_topic",
    "output_scan_topic",
]

LabelMode = Literal["positions", "negative", "background"]


def only_scan_topic(bag: Path) -> str:
    """Return the only LaserScan topic of a bag.

    Raises:
        DataFileError: If the bag has none or several (they are listed).
    """
    topics = laserscan_topics(bag)
    if len(topics) != 1:
        msg = f"{bag}: choose a LaserScan topic with --topic; topics: {', '.join(topics) or 'none'}"
        raise DataFileError(msg)
    return topics[0]


def load_detector(
    model: Path | None, config_path: Path | None, threshold: float | None = None
) -> LegDetector:
    """Build the detector of a command from its model, config and threshold options.

    Args:
        model: Model file, or None for the shipped default.
        config_path: TOML config file, or None for the defaults.
        threshold: Leg probability threshold overriding the config's and the model's.

    Returns:
        The detector.
    """
    from legdet.detect.detector import LegDetector  # noqa: PLC0415 - keeps the CLI quick to start

    config = load_config(config_path).with_overrides("detect", leg_threshold=threshold)
    return LegDetector(model, config)


def output_scan_topic(source: Path, topic: str | None) -> str:
    """Return the topic of the scans in an output bag: the input's, else ``/scan``.

    Args:
        source: The input (a bag keeps its scan topic's name when it has only one).
        topic: The topic chosen on the command line, or None.

    Returns:
        The topic name.
    """
    if topic is None and source_kind(source) == "bag":
        topics = laserscan_topics(source)
        return topics[0] if len(topics) == 1 else "/scan"
    return topic or "/scan"


def detect_recording(
    source: Path,
    out: Path,
    topic: str | None,
    detector: LegDetector,
    on_scan: Callable[[int], None] | None = None,
) -> tuple[int, int, int]:
    """Detect legs and people in every scan of a recording and write them to ``out``.

    Args:
        source: The recording.
        out: The detections to write (any of :data:`DETECTION_SUFFIXES`), atomically.
        topic: Its LaserScan topic (None: the only one).
        detector: The detector.
        on_scan: Called with the number of scans done after each scan (progress).

    Returns:
        The scans, legs and people written.
    """
    from legdet.detect.output import DetectionRecord, write_detections  # noqa: PLC0415

    totals = {"legs": 0, "people": 0}

    def records() -> Iterator[DetectionRecord]:
        for index, scan in enumerate(open_scans(source, topic)):
            found = detector.detect(scan, index)
            totals["legs"] += found.legs.n
            totals["people"] += found.people.n
            if on_scan is not None:
                on_scan(index + 1)
            yield DetectionRecord(scan, found)

    n = write_detections(out, records(), scan_topic=output_scan_topic(source, topic))
    return n, totals["legs"], totals["people"]


def extract_recording(
    source: Path,
    out: Path,
    topic: str | None,
    config: Config,
    on_scans: Callable[[int], None] | None = None,
) -> FeatureTable | None:
    """Write the features of every segment of a recording to ``out``; None if it has no scans.

    Args:
        source: The recording.
        out: The Parquet file to write (atomically).
        topic: Its LaserScan topic (None: the only one).
        config: Segmentation and feature settings.
        on_scans: Called with the scans done so far, chunk by chunk (progress).

    Returns:
        The table written, or None (nothing written) if the recording has no scans.
    """
    from legdet.features.table import FeatureTable  # noqa: PLC0415
    from legdet.io.tables import write_feature_table  # noqa: PLC0415 - pyarrow (the data extra)
    from legdet.pipeline import extract_features_chunked  # noqa: PLC0415

    tables = []
    for done, table in extract_features_chunked(
        open_scans(source, topic), config, source=source_kind(source), recording=source.name
    ):
        tables.append(table)
        if on_scans is not None:
            on_scans(done)
    if not tables:
        return None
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
    from legdet.learn.background import background_table  # noqa: PLC0415
    from legdet.learn.positions import labelled_positions_table, negatives_table  # noqa: PLC0415

    if mode == "negative":
        return negatives_table(bag, [topic] if topic else None, config)
    if mode == "background":
        return background_table(bag, topic or only_scan_topic(bag), config)
    return labelled_positions_table(
        bag, topic or only_scan_topic(bag), str(positions), config, radius
    )


def labels_summary(table: FeatureTable) -> str:
    """Return the counts of a labelled table in one line: segments, legs, not legs, unknown."""
    import numpy as np  # noqa: PLC0415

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
        if table is None:
            msg = f"{source}: no scans: nothing written"
            raise DataFileError(msg)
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
        from legdet.io.tables import write_feature_table  # noqa: PLC0415

        table = label_recording(
            source, self.mode, self.topic, self.positions, self.radius, self.config
        )
        write_feature_table(table, out)
        return labels_summary(table)


_DETECTORS = threading.local()
"""Each worker thread's detectors, by (model, config, threshold): built once, used for many."""


@dataclass(frozen=True)
class DetectJob:
    """``legdet detect`` of one recording: its legs and people, scan by scan."""

    topic: str | None
    model: Path | None
    config_path: Path | None
    threshold: float | None

    def __call__(self, source: Path, out: Path) -> str:
        """Detect in ``source``, write to ``out`` and summarise it."""
        cache: dict[tuple[Path | None, Path | None, float | None], LegDetector]
        cache = _DETECTORS.__dict__.setdefault("by_key", {})
        key = (self.model, self.config_path, self.threshold)
        if key not in cache:
            cache[key] = load_detector(self.model, self.config_path, self.threshold)
        n, legs, people = detect_recording(source, out, self.topic, cache[key])
        return f"{n} scans: {legs} legs, {people} people"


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
        from legdet.batch import output_name  # noqa: PLC0415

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
    from legdet.autolabel.backends import make_keypoint_detector  # noqa: PLC0415
    from legdet.autolabel.calibfile import read_calibration  # noqa: PLC0415
    from legdet.autolabel.run import autolabel_recording  # noqa: PLC0415
    from legdet.plot.overlay import overlay_writer  # noqa: PLC0415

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
