"""The ``legdet detect`` command: legs and people in every scan of recordings, written out."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from legdet.cli.batch import OutDirOption, SchedulerOption, WorkersOption, output_mode, run_many
from legdet.cli.options import (
    REPLACED_FILE,
    ConfigOption,
    FovOption,
    FrameOption,
    RangeOption,
    SourceArgument,
    SourcesArgument,
    StaticPosesOption,
    TopicOption,
    TopicsOption,
    console,
    progress_bar,
)
from legdet.cli.stream import (
    StreamOptions,
    check_stream_options,
    load_detector,
    stream_options,
    stream_summary,
)
from legdet.errors import ConfigError

if TYPE_CHECKING:
    from legdet.detect.detector import LegDetector

__all__ = [
    "BATCH_FORMATS",
    "DEFAULT_ANIMATION_SCANS",
    "DETECTION_SUFFIXES",
    "DetectionsOutOption",
    "ModelOption",
    "bench_detect_command",
    "detect",
    "plot_detections",
]

ModelOption = Annotated[
    Path | None,
    typer.Option("--model", help="Model file (.legdet.onnx); default: the shipped model."),
]

_DETECTIONS_HELP = (
    ".jsonl, .csv, .bag (ROS 1), .mcap (one MCAP file) or a ROS 2 bag folder (SQLite)."
)
DetectionsOutOption = Annotated[
    Path, typer.Option("--out", help=f"{_DETECTIONS_HELP} {REPLACED_FILE}")
]

DETECTION_SUFFIXES = (".jsonl", ".csv", ".bag", ".mcap", ".db3", "")
"""The outputs ``legdet detect`` and ``legdet track`` write (``""``: a ROS 2 bag folder)."""

BATCH_FORMATS = {"jsonl": ".jsonl", "csv": ".csv", "bag": ".bag", "mcap": ".mcap", "ros2": ""}
"""``--format`` of ``detect --out-dir``: the suffix of each output (ros2: a ROS 2 bag folder)."""


def detect(
    sources: SourcesArgument,
    out: Annotated[
        Path | None,
        typer.Option("--out", help=f"{_DETECTIONS_HELP} One input. {REPLACED_FILE}"),
    ] = None,
    out_dir: OutDirOption = None,
    out_format: Annotated[
        str,
        typer.Option(
            "--format", help="With --out-dir: jsonl, csv, bag, mcap or ros2 (a ROS 2 bag folder)."
        ),
    ] = "jsonl",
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
    scheduler: SchedulerOption = None,
    workers: WorkersOption = None,
) -> None:
    """Find legs and people in every scan and write them per scan (JSON lines, CSV or a bag).

    --fov and --range detect only in that part of each laser's view. --frame writes positions
    in another frame (a fixed one such as odom, or the robot's base): with several --topic, the
    lasers are joined there and a person seen by two lasers is reported once. --out-dir writes
    one output per recording, each read with the same options (its own transforms).
    """
    from legdet.io.outputs import claim_output

    inputs = [model, config_path, static_poses]
    if output_mode("detect", sources, out, out_dir) == "many":
        from legdet.cli.jobs import DetectJob
        from legdet.config import load_config

        if out_format not in BATCH_FORMATS:
            msg = f"detect: --format {out_format!r}: expected one of {', '.join(BATCH_FORMATS)}"
            raise ConfigError(msg)
        check_stream_options(topic, frame, static_poses, fov, range_m)
        load_config(config_path)  # a bad config is one error, not one per recording
        job = DetectJob(
            None if topic is None else tuple(topic),
            frame,
            static_poses,
            fov,
            range_m,
            model,
            config_path,
            threshold,
        )
        run_many(
            job,
            sources,
            Path(str(out_dir)),
            suffix=BATCH_FORMATS[out_format],
            inputs=inputs,
            suffixes=DETECTION_SUFFIXES,
            kind="any",
            scheduler=scheduler,
            workers=workers,
        )
        return
    source, out = sources[0], Path(str(out))
    with claim_output(out, [source, *inputs], suffixes=DETECTION_SUFFIXES, kind="any"):
        options = stream_options(source, topic, frame, static_poses, fov, range_m)
        _detect(source, out, options, options.detectors(model, config_path, threshold))


def _detect(source: Path, out: Path, options: StreamOptions, detectors: list[LegDetector]) -> None:
    from legdet.cli.jobs import detect_recording
    from legdet.io.sources import scan_count

    with progress_bar("detect") as progress:
        task = progress.add_task("scans", total=scan_count(source, options.topics[0]))
        n, legs, people, counts = detect_recording(
            source, out, options, detectors, lambda done: progress.update(task, completed=done)
        )
    detector = detectors[0]
    threshold = f"threshold {detector.applied_threshold:.3g}"
    if detector.applied_threshold != detector.threshold:
        threshold += (
            f", the model's for these scans' resolution ({detector.threshold:.3g} at its own)"
        )
    console().print(
        f"{n} scans: {legs} legs, {people} people "
        f"(model {detector.model.path.name}, {threshold}) -> {out}"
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

    # the scans before the first drawn one feed the scan history, as in `legdet detect`
    start = max(0, first - detector.config.detect.history_scans + 1)
    scans = islice(open_scans(source, topic, detector.config.pointcloud), start, last)
    frames = (
        (s, found)
        for s, found in ((s, detector.detect(s, start + k)) for k, s in enumerate(scans))
        if found.scan_index >= first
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
    from legdet.experiments.simulator_model import FEATURE_SET

    shipped = result.shipped_detect
    console().print(
        f"the shipped simulator model ({FEATURE_SET} features): detect {shipped.median_us:.1f} us "
        f"median, {shipped.p99_us:.1f} us p99 per simulated scan"
    )
    console().print(
        f"used: {result.classifier_used}; fastest: {result.classifier_fastest}; "
        f"{result.track}; reading {result.read}; {result.machine['cpu']}, "
        f"{result.machine['cores']} cores, one thread"
    )
