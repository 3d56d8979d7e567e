"""The ``legdet autolabel`` command: label a recording's laser segments from its camera images."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from legdet.cli.batch import OutDirOption, SchedulerOption, WorkersOption, output_mode, run_many
from legdet.cli.options import REPLACED_FILE, ConfigOption, console, progress_bar

if TYPE_CHECKING:
    from rich.table import Table

    from legdet.autolabel.run import AutolabelStats

__all__ = ["autolabel", "stats_table"]


def stats_table(stats: AutolabelStats) -> Table:
    """Return the summary of an auto-labelling run as a rich table."""
    from rich.table import Table

    table = Table("count", "value", title="auto-labelling")
    rows = (
        ("scans", stats.scans),
        ("images", stats.frames),
        ("matched pairs", stats.pairs),
        ("unmatched scans", stats.unmatched_scans),
        ("unmatched images", stats.unmatched_frames),
        ("people found", stats.people),
        ("uncertain people", stats.uncertain_people),
        ("legs matched", stats.legs_matched),
        ("people refused for shape", stats.shape_refused_people),
        ("segments: legs (1)", stats.legs),
        ("segments: negatives (0)", stats.negatives),
        ("segments: unknown (-1)", stats.unknown),
        ("  out of view", stats.out_of_view),
        ("  ignore zones", stats.ignored),
    )
    for name, value in rows:
        table.add_row(name, f"{value:,}")
    return table


def autolabel(
    recordings: Annotated[
        list[Path],
        typer.Argument(
            help="Bags with images, or folders: scans.csv|npz or scans/ (.ply/.pcd) + images/ "
            "(several with --out-dir)."
        ),
    ],
    calib: Annotated[Path, typer.Option("--calib", help="Calibration file (legdet calibrate).")],
    out: Annotated[
        Path | None,
        typer.Option(
            "--out",
            help="Labelled feature table to write (.parquet), one input. " + REPLACED_FILE,
        ),
    ] = None,
    out_dir: OutDirOption = None,
    overlays: Annotated[
        Path | None,
        typer.Option(
            "--overlays",
            help="Folder for a Fig. 4-like PNG per pair (with --out-dir: a subfolder per input).",
        ),
    ] = None,
    keypoints: Annotated[
        str, typer.Option("--keypoints", help="Keypoint backend: mediapipe, onnx or synthetic.")
    ] = "mediapipe",
    pose_model: Annotated[
        Path | None, typer.Option("--pose-model", help="ONNX COCO-17 pose model (for onnx).")
    ] = None,
    scan_topic: Annotated[
        str | None, typer.Option("--scan-topic", help="LaserScan topic (default: the only one).")
    ] = None,
    image_topic: Annotated[
        str | None,
        typer.Option(
            "--image-topic", help="Image or CompressedImage topic (default: the only one)."
        ),
    ] = None,
    config_path: ConfigOption = None,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the synthetic backend.")] = 0,
    scheduler: SchedulerOption = None,
    workers: WorkersOption = None,
) -> None:
    """Label every matched scan of recordings from their camera and write feature tables.

    An interrupted run resumes after its last complete chunk when run again (OUT.parts/).
    """
    from legdet.cli.jobs import AutolabelJob, autolabel_one
    from legdet.config import load_config
    from legdet.io.outputs import check_output, claim_output

    inputs = [*recordings, calib, pose_model, config_path]
    if overlays is not None:
        check_output(overlays, inputs, kind="folder")
    job = AutolabelJob(
        calib, keypoints, pose_model, scan_topic, image_topic, config_path, seed, overlays
    )
    if output_mode("autolabel", recordings, out, out_dir) == "many":
        load_config(config_path)  # a bad config is one error, not one per recording
        run_many(
            job,
            recordings,
            Path(str(out_dir)),
            suffix=".parquet",
            inputs=inputs[len(recordings) :],
            scheduler=scheduler,
            workers=workers,
        )
        return
    recording, out = recordings[0], Path(str(out))
    with claim_output(out, inputs, suffixes=(".parquet",)), progress_bar("autolabel") as progress:
        task = progress.add_task("pairs", total=None)

        def report(done: int, total: int) -> None:
            progress.update(task, completed=done, total=total)

        stats = autolabel_one(job, recording, out, overlays, report)
    console().print(stats_table(stats))
    console().print(
        f"{stats.legs + stats.negatives + stats.unknown:,} segments ({stats.legs:,} legs, "
        f"{stats.negatives:,} negatives) -> {out}"
        + (f"; overlays -> {overlays}" if overlays is not None else "")
    )
