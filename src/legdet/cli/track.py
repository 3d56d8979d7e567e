"""``legdet track`` and ``legdet evaluate-people``: people with ids over a recording, scored."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from legdet.cli.detect import DETECTION_SUFFIXES, DetectionsOutOption, ModelOption
from legdet.cli.options import (
    ConfigOption,
    FovOption,
    FrameOption,
    RangeOption,
    SourceArgument,
    StaticPosesOption,
    TopicsOption,
    console,
    progress_bar,
    region_option,
)
from legdet.cli.stream import StreamOptions, output_scan_topic, stream_options, stream_summary
from legdet.errors import ConfigError

if TYPE_CHECKING:
    from rich.progress import Progress, TaskID

    from legdet.detect.detector import LegDetector
    from legdet.detect.output import DetectionRecord
    from legdet.evaluate.region import Region
    from legdet.evaluate.truth import Alignment, AnnotatedScans
    from legdet.results.positions import Kind, ScanPositions

__all__ = ["evaluate_people", "track"]


def track(
    source: SourceArgument,
    out: DetectionsOutOption,
    topic: TopicsOption = None,
    model: ModelOption = None,
    odom_topic: Annotated[
        str | None,
        typer.Option(
            "--odom-topic",
            help=(
                "nav_msgs/Odometry or geometry_msgs/PoseStamped topic: the pose of the outputs' "
                "frame (the laser's, or --frame's) in a fixed frame."
            ),
        ),
    ] = None,
    config_path: ConfigOption = None,
    frame: FrameOption = None,
    static_poses: StaticPosesOption = None,
    fov: FovOption = None,
    range_m: RangeOption = None,
) -> None:
    """Detect and track people in every scan; write legs, people and tracks with their ids.

    --frame odom (a fixed frame) tracks there: the robot's motion comes from the bag's tf or
    odometry, and positions and velocities are written in odom. --topic, --fov and --range are
    those of legdet detect.
    """
    from legdet.io.outputs import claim_output

    inputs = [source, model, config_path, static_poses]
    with claim_output(out, inputs, suffixes=DETECTION_SUFFIXES, kind="any"):
        options = stream_options(source, topic, frame, static_poses, fov, range_m)
        _track(source, out, options, odom_topic, options.detectors(model, config_path))


def _track(
    source: Path,
    out: Path,
    options: StreamOptions,
    odom_topic: str | None,
    detectors: list[LegDetector],
) -> None:
    from legdet.detect.output import DetectionRecord, write_detections
    from legdet.detect.stream import StreamCounts
    from legdet.io.sources import scan_count
    from legdet.track.odometry import read_poses
    from legdet.track.tracker import Tracker

    config = detectors[0].config.track
    tracker = Tracker(config)
    poses = read_poses(source, odom_topic) if odom_topic else None
    ids: set[int] = set()
    counts = {"people": 0, "without_odometry": 0}
    stream = StreamCounts()

    def records(progress: Progress, task: TaskID) -> Iterator[DetectionRecord]:
        for index, (scan, found) in enumerate(options.records(source, detectors, stream)):
            odometry = None
            if poses is not None:
                pose, has_pose = poses.at([scan.stamp], config.max_odometry_offset_s)
                odometry = pose[0] if has_pose[0] else None
                counts["without_odometry"] += odometry is None
            tracks = tracker.update(found, odometry)
            ids.update(tracks.track_id.tolist())
            counts["people"] += found.people.n
            progress.update(task, completed=index + 1)
            yield DetectionRecord(scan, found, tracks)

    with progress_bar("track") as progress:
        task = progress.add_task("scans", total=scan_count(source, options.topics[0]))
        n = write_detections(
            out, records(progress, task), scan_topic=output_scan_topic(source, options.topics[0])
        )
    console().print(f"{n} scans: {counts['people']} people, {len(ids)} tracks reported -> {out}")
    if poses is not None and counts["without_odometry"]:
        console().print(
            f"[yellow]{counts['without_odometry']} of {n} scans had no pose on {odom_topic} within "
            f"{config.max_odometry_offset_s} s: the robot was taken to stand still there"
        )
    for line in stream_summary(options, stream):
        console().print(f"[yellow]{line}", highlight=False)


def evaluate_people(
    predictions: Annotated[
        Path, typer.Argument(help="Output of legdet detect / legdet track (.jsonl or .csv).")
    ],
    ground_truth: Annotated[
        Path,
        typer.Argument(
            help="A bag with a PoseArray topic of people, or a CSV scan_index,stamp,person_id,x,y."
        ),
    ],
    gt_topic: Annotated[
        str, typer.Option("--gt-topic", help="PoseArray topic of the people in the bag.")
    ] = "/people",
    kind: Annotated[
        str, typer.Option(help="person: the detected people; track: the tracks (adds MOTA).")
    ] = "person",
    annotated: Annotated[
        str | None,
        typer.Option(
            "--annotated",
            help=(
                "all: every scan of the predictions was annotated, one without ground truth has "
                "nobody in it (default for a CSV); listed: only the scans the ground truth lists "
                "(default for a bag, whose messages say which)."
            ),
        ),
    ] = None,
    fov: FovOption = None,
    range_m: RangeOption = None,
    scan_topic: Annotated[
        str | None,
        typer.Option("--scan-topic", help="LaserScan topic of the bag (default: the only one)."),
    ] = None,
    pose_topic: Annotated[
        str,
        typer.Option(help="Laser poses, for people in another frame than the scans."),
    ] = "/robot_pose",
    min_points: Annotated[
        int | None,
        typer.Option(
            "--gt-min-points",
            help="Bag ground truth: keep people with this many laser points within 0.4 m "
            "(default: legdet.evaluate.truth.DEFAULT_VISIBLE_MIN_POINTS).",
        ),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """Score people or tracks against ground truth: AP at 0.3/0.5 m, peak F1, EER, CLEAR-MOT.

    --fov and --range score only that part of the view (predictions and ground truth alike).
    """
    from rich.table import Table

    from legdet.evaluate.mot import clear_mot
    from legdet.evaluate.people import AP_RADII_M, precision_recall
    from legdet.evaluate.region import keep_in_region
    from legdet.evaluate.truth import DEFAULT_VISIBLE_MIN_POINTS, align, read_truth_bag
    from legdet.results.positions import read_predictions, read_truth_csv

    if kind not in ("person", "track"):
        msg = f"kind {kind!r}: expected person or track"
        raise typer.BadParameter(msg, param_hint="--kind")
    if min_points is None:
        min_points = DEFAULT_VISIBLE_MIN_POINTS
    if min_points < 0:
        msg = f"--gt-min-points {min_points}: expected 0 or more laser points (0 keeps everyone)"
        raise ConfigError(msg)
    if annotated not in (None, "all", "listed"):
        msg = f"annotated {annotated!r}: expected all or listed"
        raise typer.BadParameter(msg, param_hint="--annotated")
    region, bearing_deg = region_option(fov, range_m)
    chosen: Kind = "person" if kind == "person" else "track"
    is_csv = ground_truth.suffix == ".csv"
    if is_csv:
        truth = read_truth_csv(ground_truth)
    else:
        truth = read_truth_bag(
            ground_truth,
            gt_topic,
            scan_topic=scan_topic,
            pose_topic=pose_topic,
            min_points=min_points,
        )
    scans: AnnotatedScans = (
        "listed" if annotated == "listed" or (annotated is None and not is_csv) else "all"
    )
    paired = align(read_predictions(predictions, chosen), truth, annotated=scans)
    predicted = keep_in_region(paired.predictions, region)
    truth = keep_in_region(paired.truth, region)
    curves = [precision_recall(predicted, truth, r) for r in AP_RADII_M]
    mot = clear_mot(predicted, truth) if chosen == "track" else None
    counts = {
        "annotated": scans,
        "n_scans": truth.n_scans,
        "n_unlisted_scans": paired.n_unlisted,
        "n_truth": truth.n,
        "n_predictions": predicted.n,
        "left_out": {
            "prediction_scans": paired.n_prediction_scans_left_out,
            "predictions": paired.n_predictions_left_out,
            "truth_scans": paired.n_truth_scans_left_out,
            "truth": paired.n_truth_left_out,
            "predictions_outside_region": paired.predictions.n - predicted.n,
            "truth_outside_region": paired.truth.n - truth.n,
        },
    }
    if as_json:
        result = {
            "kind": chosen,
            **counts,
            "region": {"fov_deg": bearing_deg, "range_m": region.range_m},
            "detection": [c.as_dict() for c in curves],
            "tracking": None if mot is None else mot.as_dict(),
        }
        print(json.dumps(result, indent=2))
        return
    title = "people detected" if chosen == "person" else "tracks, scored as detections"
    table = Table("radius", "AP", "peak F1", "at score", "EER", title=title)
    for c in curves:
        table.add_row(
            f"{c.radius_m:g} m",
            f"{c.ap:.3f}",
            f"{c.peak_f1:.3f}",
            f"{c.peak_f1_threshold:.2f}",
            f"{c.eer:.3f}",
        )
    console().print(table)
    if mot is not None:
        mot_table = Table(
            "MOTA",
            "MOTP (m)",
            "ID switches",
            "false pos.",
            "misses",
            "matches",
            title=f"CLEAR-MOT at {mot.threshold_m:g} m",
        )
        mot_table.add_row(
            f"{mot.mota:.3f}",
            "-" if mot.motp_m is None else f"{mot.motp_m:.3f}",
            str(mot.n_id_switches),
            str(mot.n_false_positives),
            str(mot.n_misses),
            str(mot.n_matches),
        )
        console().print(mot_table)
        rate = mot.false_tracks_per_minute
        per_minute = "" if rate is None else f", {rate:.1f} per minute"
        print(
            f"false tracks: {mot.n_false_tracks} of {mot.n_tracks} track ids near a person in "
            f"under half their reports{per_minute}"
        )
    noun = "detections" if chosen == "person" else "track positions"
    for line in _evaluated_lines(paired, predicted, truth, region, bearing_deg, noun):
        console().print(line, highlight=False, soft_wrap=True)


def _evaluated_lines(
    paired: Alignment,
    predicted: ScanPositions,
    truth: ScanPositions,
    region: Region,
    bearing_deg: tuple[float, float] | None,
    noun: str,
) -> list[str]:
    """Say what was evaluated and what was left out, in words."""
    unlisted = (
        f" ({paired.n_unlisted:,} without ground truth, taken as nobody there)"
        if paired.n_unlisted
        else ""
    )
    lines = [
        f"evaluated: {truth.n_scans:,} scans{unlisted}, {truth.n:,} ground-truth people, "
        f"{predicted.n:,} {noun}"
    ]
    left = []
    if paired.n_prediction_scans_left_out:
        left.append(
            f"{paired.n_prediction_scans_left_out:,} prediction scans without ground truth "
            f"({paired.n_predictions_left_out:,} {noun}; --annotated all counts them)"
        )
    if paired.n_truth_scans_left_out:
        left.append(
            f"{paired.n_truth_scans_left_out:,} ground-truth scans without a prediction scan "
            f"({paired.n_truth_left_out:,} people)"
        )
    if not region.is_everything:
        where = []
        if bearing_deg is not None:
            where.append(f"bearings {bearing_deg[0]:g}..{bearing_deg[1]:g} deg")
        if region.range_m is not None:
            where.append(f"ranges {region.range_m[0]:g}..{region.range_m[1]:g} m")
        left.append(
            f"outside {' and '.join(where)}: {paired.predictions.n - predicted.n:,} {noun}, "
            f"{paired.truth.n - truth.n:,} ground-truth people"
        )
    lines.append("left out: " + ("; ".join(left) if left else "nothing"))
    return lines
