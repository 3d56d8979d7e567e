"""The ``legdet detect`` command: legs and people in every scan of a recording, written out."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from legdet.cli.options import (
    REPLACED_FILE,
    ConfigOption,
    FovOption,
    FrameOption,
    RangeOption,
    SourceArgument,
    StaticPosesOption,
    TopicOption,
    TopicsOption,
    console,
    progress_bar,
    region_option,
    source_kind,
)

if TYPE_CHECKING:
    from rich.progress import Progress, TaskID

    from legdet.detect.detector import LegDetector
    from legdet.detect.output import DetectionRecord
    from legdet.detect.stream import StreamCounts
    from legdet.io.transforms import FrameTree
    from legdet.results.detections import Detections
    from legdet.sensors.laser import Scan
    from legdet.sensors.region import Region

__all__ = [
    "DEFAULT_ANIMATION_SCANS",
    "DETECTION_SUFFIXES",
    "ModelOption",
    "StreamOptions",
    "bench_detect_command",
    "detect",
    "load_detector",
    "output_scan_topic",
    "plot_detections",
    "stream_options",
    "stream_summary",
]

ModelOption = Annotated[
    Path | None,
    typer.Option("--model", help="Model file (.legdet.onnx); default: the shipped model."),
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


DetectionsOutOption = Annotated[
    Path,
    typer.Option(
        "--out",
        help=".jsonl, .csv, .bag (ROS 1), .mcap (one MCAP file) or a ROS 2 bag folder (SQLite). "
        + REPLACED_FILE,
    ),
]

DETECTION_SUFFIXES = (".jsonl", ".csv", ".bag", ".mcap", ".db3", "")
"""The outputs ``legdet detect`` and ``legdet track`` write (``""``: a ROS 2 bag folder)."""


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

    region, _ = region_option(fov, range_m)
    topics: list[str | None] = [None]
    if topic:
        topics = list(scan_topics(source)) if topic == ["all"] else list(topic)
        if len(set(topics)) != len(topics):
            msg = f"a topic is given twice: {', '.join(t or '' for t in topics)}"
            raise typer.BadParameter(msg, param_hint="--topic")
        if not topics:
            msg = f"{source}: no LaserScan topic"
            raise DataFileError(msg)
    if len(topics) > 1 and not frame:
        msg = (
            f"{len(topics)} lasers ({', '.join(t or '' for t in topics)}) are joined in one "
            "frame: name it, e.g. --frame base_link"
        )
        raise typer.BadParameter(msg, param_hint="--frame")
    if static_poses is not None and not frame:
        msg = "--static-poses gives transforms into a --frame; name the frame"
        raise typer.BadParameter(msg, param_hint="--frame")
    tree = None
    if frame:
        from legdet.io.transforms import frame_tree

        tree = frame_tree(source, frame, static_poses)
    return StreamOptions(topics, region, frame or None, tree)


def detect(
    source: SourceArgument,
    out: DetectionsOutOption,
    topic: TopicsOption = None,
    model: ModelOption = None,
    config_path: ConfigOption = None,
    threshold: Annotated[
        float | None,
        typer.Option(
            "--threshold",
            min=0.0,
            max=1.0,
            help="Leg probability threshold (default: the model's).",
        ),
    ] = None,
    frame: FrameOption = None,
    static_poses: StaticPosesOption = None,
    fov: FovOption = None,
    range_m: RangeOption = None,
) -> None:
    """Find legs and people in every scan and write them per scan (JSON lines, CSV or a bag).

    --fov and --range detect only in that part of each laser's view. --frame writes positions
    in another frame (a fixed one such as odom, or the robot's base): with several --topic, the
    lasers are joined there and a person seen by two lasers is reported once.
    """
    from legdet.io.outputs import claim_output

    inputs = [source, model, config_path, static_poses]
    with claim_output(out, inputs, suffixes=DETECTION_SUFFIXES, kind="any"):
        options = stream_options(source, topic, frame, static_poses, fov, range_m)
        _detect(source, out, options, options.detectors(model, config_path, threshold))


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


def _detect(source: Path, out: Path, options: StreamOptions, detectors: list[LegDetector]) -> None:
    from legdet.detect.output import DetectionRecord, write_detections
    from legdet.detect.stream import StreamCounts
    from legdet.io.sources import scan_count

    totals = {"legs": 0, "people": 0}
    counts = StreamCounts()

    def records(progress: Progress, task: TaskID) -> Iterator[DetectionRecord]:
        for index, (scan, found) in enumerate(options.records(source, detectors, counts)):
            totals["legs"] += found.legs.n
            totals["people"] += found.people.n
            progress.update(task, completed=index + 1)
            yield DetectionRecord(scan, found)

    with progress_bar("detect") as progress:
        task = progress.add_task("scans", total=scan_count(source, options.topics[0]))
        n = write_detections(
            out, records(progress, task), scan_topic=output_scan_topic(source, options.topics[0])
        )
    detector = detectors[0]
    console().print(
        f"{n} scans: {totals['legs']} legs, {totals['people']} people "
        f"(model {detector.model.path.name}, threshold {detector.threshold:g}) -> {out}"
    )
    for line in stream_summary(options, counts):
        console().print(f"[yellow]{line}", highlight=False)


DEFAULT_ANIMATION_SCANS = 50
"""Scans an animation shows when ``--scans`` is not given."""


def _scan_range(scan: int | None, scans: str | None, kind: str) -> tuple[int, int]:
    """The half-open range of scan indices to draw, from ``--scan K`` or ``--scans A:B``."""
    if kind == "png":
        if scans is not None:
            msg = "a PNG shows one scan: use --scan K, or write .gif or .mp4 for --scans A:B"
            raise typer.BadParameter(msg, param_hint="--scans")
        first = scan or 0
        return first, first + 1
    if scan is not None:
        msg = "an animation shows a range of scans: use --scans A:B, or write .png for --scan K"
        raise typer.BadParameter(msg, param_hint="--scan")
    text = scans or f"0:{DEFAULT_ANIMATION_SCANS}"
    start, sep, stop = text.partition(":")
    try:
        first, last = int(start or 0), int(stop)
    except ValueError:
        first, last = -1, -1
    if not sep or not 0 <= first < last:
        msg = f"expected A:B with 0 <= A < B (scan indices, B excluded), got {text!r}"
        raise typer.BadParameter(msg, param_hint="--scans")
    return first, last


def plot_detections(
    source: SourceArgument,
    out: Annotated[
        Path,
        typer.Option(
            "--out", help="X.png (one scan), X.gif or X.mp4 (a range of scans). " + REPLACED_FILE
        ),
    ],
    topic: TopicOption = None,
    model: ModelOption = None,
    config_path: ConfigOption = None,
    scan: Annotated[
        int | None, typer.Option("--scan", min=0, help="Scan index for a PNG (default 0).")
    ] = None,
    scans: Annotated[
        str | None,
        typer.Option(
            "--scans",
            help=f"Scans A:B (B excluded) for a GIF or MP4 (default 0:{DEFAULT_ANIMATION_SCANS}).",
        ),
    ] = None,
    fps: Annotated[int, typer.Option("--fps", min=1, help="Frames per second.")] = 10,
) -> None:
    """Draw a scan's points, legs (coloured by probability) and people: PNG, GIF or MP4."""
    from legdet.io.outputs import claim_output
    from legdet.plot.detections import check_suffix

    kind = check_suffix(out)
    first, last = _scan_range(scan, scans, kind)
    with claim_output(out, [source, model, config_path]):
        _plot_detections(
            source, out, topic, load_detector(model, config_path), kind, first, last, fps
        )


def _plot_detections(
    source: Path,
    out: Path,
    topic: str | None,
    detector: LegDetector,
    kind: str,
    first: int,
    last: int,
    fps: int,
) -> None:
    from itertools import islice

    from legdet.errors import DataFileError
    from legdet.io import open_scans
    from legdet.plot.detections import animate_detections, draw_detections

    frames = (
        (s, detector.detect(s, first + k))
        for k, s in enumerate(
            islice(open_scans(source, topic, detector.config.pointcloud), first, last)
        )
    )
    if kind == "png":
        found = next(frames, None)
        if found is None:
            msg = f"{source}: no scan {first} (the recording has fewer scans)"
            raise DataFileError(msg)
        draw_detections(*found, out)
        legs, people = found[1].legs.n, found[1].people.n
        console().print(f"scan {first}: {legs} legs, {people} people -> {out}")
        return
    with console().status(f"drawing scans {first}..{last - 1}"):
        n = animate_detections(frames, out, fps=fps)
    console().print(f"{n} scans ({first}..{first + n - 1}) -> {out}")


def bench_detect_command(
    scans: Annotated[
        int, typer.Option("--scans", min=1, help="Distinct scans of each kind.")
    ] = 300,
    repeats: Annotated[int, typer.Option("--repeats", min=1, help="Passes over the scans.")] = 3,
    real: Annotated[
        Path | None,
        typer.Option("--real", help="leg_tracker folder (*.bag): also time 768-beam real scans."),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Time detection and tracking per scan, stage by stage, against a plain reference."""
    import json

    from rich.table import Table

    from legdet.experiments.bench.detect import bench_detect

    with console().status("bench detect"):
        result = bench_detect(n_scans=scans, repeats=repeats, real=real)
    if as_json:
        print(json.dumps(result.as_dict(), indent=2))
        return
    for case in result.cases:
        table = Table(
            "stage", "median (us/scan)", "p99 (us/scan)", title=f"{case.name}: {case.beams} beams"
        )
        for name, t in case.stages.items():
            table.add_row(name, f"{t.median_us:.1f}", f"{t.p99_us:.1f}")
        for name, t in (
            ("legdet detect", case.legdet_detect),
            ("legdet end to end", case.legdet),
            ("reference", case.reference),
        ):
            table.add_row(f"[bold]{name}", f"{t.median_us:.1f}", f"{t.p99_us:.1f}")
        console().print(table)
        read = "" if case.read_us_per_scan is None else f"; reading {case.read_us_per_scan:.0f} us"
        console().print(
            f"{case.scans} scans, {case.segments_per_scan:.1f} segments, {case.legs_per_scan:.1f} "
            f"legs, {case.people_per_scan:.1f} people per scan; {case.speedup_median:.1f}x faster "
            f"than the reference (median){read}"
        )
    table = Table(
        "classifier",
        "median (us/call)",
        "p99 (us/call)",
        title=f"classifiers, {result.classifier_rows_per_call:.1f} rows per call",
    )
    for name, t in result.classifiers.items():
        table.add_row(name, f"{t.median_us:.1f}", f"{t.p99_us:.1f}")
    console().print(table)
    console().print(
        f"used: {result.classifier_used}; fastest: {result.classifier_fastest}; "
        f"{result.track}; reading {result.read}; {result.machine['cpu']}, "
        f"{result.machine['cores']} cores, one thread"
    )
