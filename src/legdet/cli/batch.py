"""Many recordings in one command: one output per recording, one Dask task per recording.

``legdet extract``, ``label``, ``detect`` and ``autolabel`` take many inputs with ``--out-dir
DIR``: each input gets its own output in DIR, named after it (``run1.bag`` ->
``DIR/run1.parquet``), and the recordings run in parallel on Dask (:mod:`legdet.batch`). Every
output is checked and locked here, before any work, as a single command's ``--out`` is; a
recording that fails is reported and the others are kept; the exit status is 1 when any failed.

The jobs below are frozen dataclasses of plain fields, so Dask can send them to its workers.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Literal

import typer
from rich.console import Console

from legdet.cli.options import console, progress_bar, source_kind
from legdet.config import Config
from legdet.errors import ConfigError, DataFileError
from legdet.io import laserscan_topics, open_scans
from legdet.io.outputs import OutputKind, claim_output

if TYPE_CHECKING:
    from collections.abc import Callable

    from legdet.batch import Job, Outcome
    from legdet.detect.detector import LegDetector
    from legdet.features.table import FeatureTable

__all__ = [
    "AutolabelJob",
    "DetectJob",
    "ExtractJob",
    "LabelJob",
    "LabelMode",
    "OutDirOption",
    "SchedulerOption",
    "WorkersOption",
    "extract_recording",
    "label_recording",
    "labels_summary",
    "only_scan_topic",
    "output_mode",
    "run_many",
]

OutDirOption = Annotated[
    Path | None,
    typer.Option(
        "--out-dir",
        help="Folder of one output per input, named after it (run1.bag -> DIR/run1.parquet); "
        "the inputs run in parallel on Dask.",
    ),
]
SchedulerOption = Annotated[
    str | None,
    typer.Option(
        "--scheduler",
        help="Dask scheduler address (tcp://host:8786) for --out-dir; default: a LocalCluster "
        "on this machine. Its workers must see the same paths.",
    ),
]
WorkersOption = Annotated[
    int | None,
    typer.Option("--workers", min=1, help="LocalCluster worker processes (default: one per core)."),
]

LabelMode = Literal["positions", "negative", "background"]


def output_mode(
    command: str, sources: Sequence[Path], out: Path | None, out_dir: Path | None
) -> Literal["one", "many"]:
    """Check the output options of a command that takes one or many inputs.

    Args:
        command: The command's name, for messages.
        sources: Its inputs.
        out: ``--out``: the one output of one input.
        out_dir: ``--out-dir``: the folder of one output per input.

    Returns:
        ``"one"`` for one input written to ``--out``, ``"many"`` for ``--out-dir``.

    Raises:
        ConfigError: If neither or both are given, or ``--out`` is given with several inputs.
    """
    if (out is None) == (out_dir is None):
        msg = (
            f"{command}: give --out FILE (one input) or --out-dir DIR (one output per input); "
            f"got {'both' if out is not None else 'neither'}"
        )
        raise ConfigError(msg)
    if out is not None and len(sources) != 1:
        msg = (
            f"{command}: {len(sources)} inputs and --out {out}: write one output per input with "
            "--out-dir DIR"
        )
        raise ConfigError(msg)
    return "one" if out is not None else "many"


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
        from legdet.cli.detect import detect_recording, load_detector  # noqa: PLC0415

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
        from legdet.cli.autolabel import autolabel_one  # noqa: PLC0415

        overlays = None if self.overlays is None else self.overlays / output_name(source)
        stats = autolabel_one(self, source, out, overlays)
        return (
            f"{stats.pairs} pairs, {stats.legs + stats.negatives + stats.unknown:,} segments "
            f"({stats.legs:,} legs, {stats.negatives:,} negatives)"
        )


def run_many(
    job: Job,
    sources: Sequence[Path],
    out_dir: Path,
    *,
    suffix: str,
    inputs: Sequence[Path | None] = (),
    suffixes: Sequence[str] | None = None,
    kind: OutputKind = "file",
    scheduler: str | None = None,
    workers: int | None = None,
) -> list[Outcome]:
    """Run a job for every recording, one output each in ``out_dir``, and report every outcome.

    Every output is checked and locked before any work (:func:`legdet.io.outputs.claim_output`),
    against all the inputs. One recording without ``--scheduler`` runs here, without Dask.

    Args:
        job: The job of one recording.
        sources: The recordings.
        out_dir: The folder of the outputs.
        suffix: The outputs' suffix (``.parquet``; ``""`` for folders).
        inputs: Other files the command reads (config, model, calibration).
        suffixes: The suffixes the command can write (checked on every output).
        kind: Whether an output is a file, a folder or either.
        scheduler: A Dask scheduler address, or None for a LocalCluster.
        workers: LocalCluster worker processes.

    Returns:
        The outcome of every recording, in input order.

    Raises:
        typer.Exit: With status 1 after the report if any recording failed.
    """
    from legdet.batch import (  # noqa: PLC0415
        output_paths,
        raise_open_files_limit,
        run_batch,
        run_job,
    )

    outs = output_paths(sources, out_dir, suffix)
    raise_open_files_limit(len(outs))
    errors = Console(stderr=True, soft_wrap=True, highlight=False)
    with ExitStack() as claims:
        for out in outs:
            claims.enter_context(
                claim_output(out, [*sources, *inputs], suffixes=suffixes, kind=kind)
            )
        with progress_bar("recordings") as progress:
            task = progress.add_task("recordings", total=len(outs))

            def report(outcome: Outcome) -> None:
                if outcome.ok:
                    console.print(
                        f"{outcome.source}: {outcome.summary} -> {outcome.out}", highlight=False
                    )
                else:
                    error = str(outcome.error)
                    where = "" if str(outcome.source) in error else f"{outcome.source}: "
                    errors.print(f"error: {where}{error}", markup=False)
                    if outcome.traceback:
                        errors.print(outcome.traceback, markup=False)
                progress.advance(task)

            pairs = list(zip(sources, outs, strict=True))
            if len(pairs) == 1 and scheduler is None:
                outcomes = [run_job(job, *pairs[0])]
                report(outcomes[0])
            else:
                outcomes = run_batch(
                    job, pairs, scheduler=scheduler, workers=workers, on_done=report
                )
    failed = [o for o in outcomes if not o.ok]
    console.print(
        f"{len(outcomes)} recordings: {len(outcomes) - len(failed)} written, {len(failed)} "
        f"failed -> {out_dir}"
    )
    if failed:
        raise typer.Exit(1)
    return outcomes
