"""What ``legdet detect`` and ``legdet track`` read and how: topics, region, frame, detectors."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import typer

from legdet.cli.options import region_option, source_kind

if TYPE_CHECKING:
    from legdet.detect.detector import LegDetector
    from legdet.detect.stream import StreamCounts
    from legdet.io.transforms import FrameTree
    from legdet.results.detections import Detections
    from legdet.sensors.laser import Scan
    from legdet.sensors.region import Region

__all__ = [
    "StreamOptions",
    "check_stream_options",
    "load_detector",
    "output_scan_topic",
    "stream_options",
    "stream_summary",
]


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
    from legdet.config import load_config
    from legdet.detect.detector import LegDetector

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
    from legdet.io import scan_topics

    if topic is None and source_kind(source) == "bag":
        topics = scan_topics(source)
        return topics[0] if len(topics) == 1 else "/scan"
    return topic or "/scan"


@dataclass(frozen=True)
class StreamOptions:
    """What ``legdet detect`` and ``legdet track`` read and how: topics, region and frame.

    Attributes:
        topics: The LaserScan topics (``[None]``: the only one).
        region: The part of each laser's view detected in.
        frame: The output frame, or None for the laser's.
        tree: The transforms into ``frame`` (None when not needed).
    """

    topics: list[str | None]
    region: Region
    frame: str | None
    tree: FrameTree | None

    def detectors(
        self, model: Path | None, config_path: Path | None, threshold: float | None = None
    ) -> list[LegDetector]:
        """Return one detector per topic (each laser keeps its own checks and warnings)."""
        return [load_detector(model, config_path, threshold) for _ in self.topics]

    def records(
        self, source: Path, detectors: list[LegDetector], counts: StreamCounts
    ) -> Iterator[tuple[Scan, Detections]]:
        """Yield each (first laser's) scan with its detections, as :func:`detect_stream`."""
        from legdet.detect.stream import detect_stream

        region = None if self.region.is_everything else self.region
        return detect_stream(
            source,
            self.topics,
            detectors,
            region=region,
            frame=self.frame,
            tree=self.tree,
            counts=counts,
        )


def _check_topics(topics: list[str | None], frame: str | None) -> None:
    if len(set(topics)) != len(topics):
        msg = f"a topic is given twice: {', '.join(t or '' for t in topics)}"
        raise typer.BadParameter(msg, param_hint="--topic")
    if len(topics) > 1 and not frame:
        msg = (
            f"{len(topics)} lasers ({', '.join(t or '' for t in topics)}) are joined in one "
            "frame: name it, e.g. --frame base_link"
        )
        raise typer.BadParameter(msg, param_hint="--frame")


def check_stream_options(
    topic: list[str] | None,
    frame: str | None,
    static_poses: Path | None,
    fov: str | None,
    range_m: str | None,
) -> Region:
    """Check the stream options that do not depend on the recording; return the region.

    ``--topic all`` is checked with each recording (:func:`stream_options`), which names its
    topics.

    Raises:
        typer.BadParameter: If a topic is given twice, several topics come without a frame,
            static poses without a frame, or a region is bad.
    """
    region, _ = region_option(fov, range_m)
    if topic and topic != ["all"]:
        _check_topics(list(topic), frame)
    if static_poses is not None and not frame:
        msg = "--static-poses gives transforms into a --frame; name the frame"
        raise typer.BadParameter(msg, param_hint="--frame")
    return region


def stream_options(
    source: Path,
    topic: list[str] | None,
    frame: str | None,
    static_poses: Path | None,
    fov: str | None,
    range_m: str | None,
) -> StreamOptions:
    """Check the stream options of a command and read what they need (topics, transforms).

    Raises:
        typer.BadParameter: If several topics are given without a frame, or a region is bad.
        DataFileError: If the bag, its topics or its transforms cannot be read.
    """
    from legdet.errors import DataFileError
    from legdet.io import scan_topics

    region = check_stream_options(topic, frame, static_poses, fov, range_m)
    topics: list[str | None] = [None]
    if topic == ["all"]:
        topics = list(scan_topics(source))
        if not topics:
            msg = f"{source}: no LaserScan topic"
            raise DataFileError(msg)
        _check_topics(topics, frame)
    elif topic:
        topics = list(topic)
    tree = None
    if frame:
        from legdet.io.transforms import frame_tree

        tree = frame_tree(source, frame, static_poses)
    return StreamOptions(topics, region, frame or None, tree)


def stream_summary(options: StreamOptions, counts: StreamCounts) -> list[str]:
    """Say in words what a stream left out and joined (empty when nothing worth saying)."""
    lines = []
    for name, n in counts.without_transform.items():
        if n:
            laser = counts.frames.get(name, "?")
            lines.append(
                f"{n} of {counts.scans[name]} scans{f' of {name}' if name else ''} had no "
                f"transform from {laser!r} to {options.frame!r} within the tolerance "
                "(detect.frame_tolerance_s): left out"
            )
    if len(options.topics) > 1:
        read = ", ".join(f"{t} {n}" for t, n in counts.scans.items())
        lines.append(
            f"lasers joined in {options.frame!r} (scans read: {read}); "
            f"{counts.duplicates} people seen by two lasers reported once"
        )
    return lines
