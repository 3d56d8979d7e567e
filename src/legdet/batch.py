"""Run one task per recording on Dask distributed, and keep going when one of them fails.

A command given many recordings names one output per recording (:func:`output_paths`), then
:func:`run_batch` runs a job ``job(source, out) -> summary`` for every pair on a Dask cluster: a
``distributed.LocalCluster`` of worker processes on this machine by default, or the scheduler at
``scheduler`` (``tcp://host:8786``) for a cluster of machines that see the same files. A job that
raises is reported in its :class:`Outcome` and the others go on. Dask is imported only here and
only when :func:`run_batch` runs, so a command given one recording never loads it (the
``cluster`` extra: ``pip install legdet[cluster]``).
"""

from __future__ import annotations

import logging
import os
import resource
import secrets
import time
import traceback
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from legdet.errors import ConfigError, DataFileError, LegdetError

if TYPE_CHECKING:
    from distributed import Client

__all__ = [
    "Job",
    "Outcome",
    "output_name",
    "output_paths",
    "raise_open_files_limit",
    "run_batch",
    "run_job",
]

Job = Callable[[Path, Path], str]
"""A job: read one recording, write its output (atomically), return a one-line summary."""

_RECORDING_SUFFIXES = (".bag", ".db3", ".mcap", ".csv", ".npz")

CONNECT_TIMEOUT_S = 30.0
"""How long to try to reach a ``--scheduler`` before giving up (s)."""


@dataclass(frozen=True)
class Outcome:
    """What became of one recording: its summary, or the error that stopped it.

    Attributes:
        source: The recording.
        out: Its output.
        summary: The job's one-line summary, or None if it failed.
        error: One line saying what went wrong, or None if it succeeded.
        traceback: The traceback of an error that is not a legdet error (a bug), else None.
        worker: The Dask worker that ran it ("" when it ran without Dask).
        pid: The process that ran it (0 when unknown: a lost worker).
        seconds: Wall time of the job itself (s), without waiting for a worker.
    """

    source: Path
    out: Path
    summary: str | None = None
    error: str | None = None
    traceback: str | None = None
    worker: str = ""
    pid: int = 0
    seconds: float = 0.0

    @property
    def ok(self) -> bool:
        """Whether the recording's output was written."""
        return self.error is None


def output_name(source: Path) -> str:
    """Return the name an output takes from its recording: the file's stem, or the folder's name.

    ``run1.bag`` and ``run1/`` (a ROS 2 bag or a recording folder) give ``run1``; a ``.db3`` or
    ``.mcap`` file inside a ROS 2 bag folder gives its own stem.
    """
    source = Path(source)
    if source.suffix.lower() in _RECORDING_SUFFIXES and not source.is_dir():
        return source.stem
    return source.name


def output_paths(sources: Sequence[Path], out_dir: Path, suffix: str) -> list[Path]:
    """Name one output per recording in ``out_dir``: ``out_dir / (output_name(source) + suffix)``.

    Args:
        sources: The recordings, in order.
        out_dir: The folder of the outputs.
        suffix: The outputs' suffix with its dot (``.parquet``), or ``""`` for a folder.

    Returns:
        The output of each recording, in the same order.

    Raises:
        DataFileError: If two recordings would write the same output (``a/run.bag`` and
            ``b/run.bag``), or the same recording is given twice; both are named.
    """
    outs = [Path(out_dir) / f"{output_name(s)}{suffix}" for s in sources]
    first: dict[Path, Path] = {}
    for source, out in zip(sources, outs, strict=True):
        if out in first:
            msg = (
                f"{out}: both {first[out]} and {source} would be written there; give each "
                "recording a distinct name (outputs are named after their recording)"
            )
            raise DataFileError(msg)
        first[out] = source
    return outs


def raise_open_files_limit(needed: int) -> None:
    """Raise this process's soft limit of open files to ``needed`` plus a margin, if it is lower.

    A command holds one output lock per recording while it runs; hundreds of recordings can pass
    the usual soft limit of 1,024. The hard limit is never passed.
    """
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    wanted = needed + 256
    if soft != resource.RLIM_INFINITY and soft < wanted:
        top = wanted if hard == resource.RLIM_INFINITY else min(wanted, hard)
        resource.setrlimit(resource.RLIMIT_NOFILE, (top, hard))


def run_job(job: Job, source: Path, out: Path, *, worker: str = "") -> Outcome:
    """Run one job; a failure becomes the outcome's error instead of a raise.

    Args:
        job: The job.
        source: The recording.
        out: Its output.
        worker: Where it runs, recorded in the outcome.

    Returns:
        The outcome: the job's summary, or one line saying what went wrong (with the traceback
        of an error that is not a legdet error).
    """
    pid = os.getpid()
    t0 = time.perf_counter()
    try:
        summary = job(source, out)
    except LegdetError as err:
        error, trace = str(err), None
    except Exception as err:  # any bug in one recording must not stop the rest
        error, trace = f"{type(err).__name__}: {err}", traceback.format_exc()
    else:
        return Outcome(
            source, out, summary, worker=worker, pid=pid, seconds=time.perf_counter() - t0
        )
    return Outcome(
        source,
        out,
        error=error,
        traceback=trace,
        worker=worker,
        pid=pid,
        seconds=time.perf_counter() - t0,
    )


def _on_worker(job: Job, source: Path, out: Path) -> Outcome:
    """Run one job as a Dask task, naming the worker in its outcome."""
    from distributed import get_worker  # noqa: PLC0415 - the cluster extra, on a worker

    return run_job(job, source, out, worker=get_worker().address)


@contextmanager
def _client(scheduler: str | None, workers: int | None, n_tasks: int) -> Iterator[Client]:
    """Connect to ``scheduler``, or start a LocalCluster of worker processes on loopback."""
    try:
        from distributed import Client, LocalCluster  # noqa: PLC0415 - the cluster extra
    except ImportError as err:
        msg = (
            "many recordings run on Dask, which is not installed: pip install 'legdet[cluster]' "
            f"({err})"
        )
        raise ConfigError(msg) from err
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT_S)  # type: ignore[no-untyped-call]
        except (OSError, TimeoutError, ValueError) as err:
            msg = f"--scheduler {scheduler}: cannot connect to a Dask scheduler there: {err}"
            raise ConfigError(msg) from err
        with client:
            yield client
        return
    n_workers = workers or max(1, min(n_tasks, os.cpu_count() or 1))
    import dask  # noqa: PLC0415 - the cluster extra

    # Dask starts its workers with MALLOC_TRIM_THRESHOLD_=65536, which makes glibc give memory
    # back at every free: legdet's many small arrays per scan then ran about 4x slower in a
    # worker (legdet bench batch --recordings 6 --scans 2000: the jobs' own times added up to
    # 153 s on two workers against 35 s in one process).
    environ = dict(dask.config.get("distributed.nanny.pre-spawn-environ", {}))
    environ.pop("MALLOC_TRIM_THRESHOLD_", None)
    with (
        dask.config.set({"distributed.nanny.pre-spawn-environ": environ}),
        LocalCluster(  # type: ignore[no-untyped-call]
            n_workers=n_workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
            # no dashboard; the scheduler's HTTP server (health, metrics) on any free loopback
            # port, not 8787, which a user's own Dask dashboard may hold
            scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
            silence_logs=logging.ERROR,
        ) as cluster,
        Client(cluster) as client,  # type: ignore[no-untyped-call]
    ):
        yield client


def run_batch(
    job: Job,
    pairs: Sequence[tuple[Path, Path]],
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    on_done: Callable[[Outcome], None] | None = None,
) -> list[Outcome]:
    """Run ``job(source, out)`` for every (recording, output) pair on Dask, one task each.

    Args:
        job: A picklable callable (a module-level function or a frozen dataclass of plain
            fields): it reads the recording, writes the output atomically and returns a one-line
            summary. Workers import it by name, so they need legdet installed.
        pairs: The recordings and their outputs.
        scheduler: Address of a running Dask scheduler (``tcp://host:8786``), or None to start a
            LocalCluster of worker processes on this machine for the run.
        workers: Worker processes of the LocalCluster (default: one per core, at most one per
            recording); ignored with ``scheduler``.
        on_done: Called on this process with every outcome as it arrives (progress).

    Returns:
        The outcome of every pair, in the order of ``pairs``.

    Raises:
        ConfigError: If Dask is not installed, or the scheduler cannot be reached.
    """
    if workers is not None and workers < 1:
        msg = f"--workers {workers}: a LocalCluster needs at least one worker"
        raise ConfigError(msg)
    outcomes: dict[int, Outcome] = {}
    with _client(scheduler, workers, len(pairs)) as client:
        from distributed import as_completed  # noqa: PLC0415 - the cluster extra

        run = secrets.token_hex(6)  # keys of this run only, on a scheduler others may share
        futures = {
            client.submit(_on_worker, job, source, out, key=f"legdet-{out.name}-{run}-{k}"): k
            for k, (source, out) in enumerate(pairs)
        }
        for future in as_completed(futures):  # type: ignore[no-untyped-call]
            k = futures[future]
            source, out = pairs[k]
            try:
                outcome: Outcome = future.result()
            except Exception as err:  # a lost worker fails its task, not the run
                outcome = Outcome(source, out, error=f"{type(err).__name__}: {err}")
            outcomes[k] = outcome
            if on_done is not None:
                on_done(outcome)
    return [outcomes[k] for k in range(len(pairs))]
