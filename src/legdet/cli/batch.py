"""Many recordings in one command: one output per recording, one Dask task per recording.

``legdet extract``, ``label``, ``detect`` and ``autolabel`` take many inputs with ``--out-dir
DIR``: each input gets its own output in DIR, named after it (``run1.bag`` ->
``DIR/run1.parquet``), and the recordings run in parallel on Dask (:mod:`legdet.batch`). Every
output is checked and locked here, before any work, as a single command's ``--out`` is; a
recording that fails is reported and the others are kept; the exit status is 1 when any failed.

The job of one recording is in :mod:`legdet.cli.jobs`.
"""

from __future__ import annotations

from collections.abc import Sequence
from contextlib import ExitStack
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Literal

import typer

from legdet.cli.options import REPLACED_FOLDER, console, print_error, progress_bar
from legdet.errors import ConfigError, one_line

if TYPE_CHECKING:
    from legdet.batch import Job, Outcome
    from legdet.io.outputs import OutputKind

OutDirOption = Annotated[
    Path | None,
    typer.Option(
        "--out-dir",
        help="Folder of one output per input, named after it (run1.bag -> DIR/run1.parquet); "
        "the inputs run in parallel on Dask. " + REPLACED_FOLDER,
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
    from legdet.batch import output_paths, raise_open_files_limit, run_batch, run_job
    from legdet.io.outputs import claim_output

    outs = output_paths(sources, out_dir, suffix)
    raise_open_files_limit(len(outs))
    with ExitStack() as claims:
        for out in outs:
            claims.enter_context(
                claim_output(out, [*sources, *inputs], suffixes=suffixes, kind=kind)
            )
        with progress_bar("recordings") as progress:
            task = progress.add_task("recordings", total=len(outs))

            def report(outcome: Outcome) -> None:
                if outcome.ok:
                    console().print(
                        f"{outcome.source}: {outcome.summary} -> {outcome.out}",
                        highlight=False,
                        markup=False,
                        soft_wrap=True,
                    )
                else:
                    error = one_line(str(outcome.error))
                    where = "" if str(outcome.source) in error else f"{outcome.source}: "
                    print_error(f"error: {where}{error}\n")
                    if outcome.traceback:
                        print_error(outcome.traceback)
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
    console().print(
        f"{len(outcomes)} recordings: {len(outcomes) - len(failed)} written, {len(failed)} "
        f"failed -> {out_dir}",
        soft_wrap=True,
    )
    if failed:
        raise typer.Exit(1)
    return outcomes
