"""``legdet bench batch``: many recordings on a Dask LocalCluster against one process, side by side.

Simulated recordings (random rooms, SICK LMS200) are written as ROS 1 bags to a temporary
folder; one command's job (``extract`` or ``detect``) is warmed up here on a small recording,
then run over every recording in this one process, one after the other, and on a fresh
LocalCluster of worker processes (:func:`legdet.batch.run_batch`), whose start-up (worker
processes importing legdet, loading the compiled kernels) is inside its time, as a user waits
for it. Both runs must report the same results. The machine may be shared: the ratio of the
two times, measured in turn, is the figure; the load averages at the start and the end are
recorded beside it.
"""

from __future__ import annotations

import os
import statistics
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from legdet.batch import Job, output_paths, run_batch, run_job
from legdet.experiments.bench.machine import machine
from legdet.io import write_scans
from legdet.sim.scenarios import simulated_scans

__all__ = ["BatchBenchmark", "bench_batch"]


@dataclass(frozen=True)
class BatchBenchmark:
    """Wall times of many recordings in one process and on a LocalCluster."""

    command: str
    recordings: int
    scans_per_recording: int
    workers: int
    one_process_s: list[float]
    cluster_s: list[float]
    cluster_idle_s: list[float]
    one_process_job_s: list[float]
    cluster_job_s: list[float]
    speedup: float
    speedup_after_start: float
    same_results: bool
    failed: int
    load_average_start: list[float]
    load_average_end: list[float]
    machine: dict[str, str]

    def as_dict(self) -> dict[str, object]:
        """Return the result as plain data, for JSON."""
        return asdict(self)


def _recordings(folder: Path, n: int, n_scans: int, seed: int) -> list[Path]:
    paths = []
    for k in range(n):
        path = folder / f"rec{k:03d}.bag"
        write_scans(path, simulated_scans("random", n_scans, seed=seed + k, per_seed=500), "/scan")
        paths.append(path)
    return paths


def bench_batch(
    command: str,
    job: Job,
    *,
    n_recordings: int = 8,
    n_scans: int = 2000,
    workers: int = 2,
    rounds: int = 1,
    seed: int = 0,
    scheduler: str | None = None,
) -> BatchBenchmark:
    """Time one command's job over many recordings: one process, then a LocalCluster, in turn.

    Args:
        command: The command the job belongs to (``extract``, ``detect``), for the record.
        job: Its job of one recording (:mod:`legdet.cli.batch`), writing a file named
            ``.parquet`` for ``extract``, ``.jsonl`` otherwise.
        n_recordings: Recordings.
        n_scans: Scans per recording.
        workers: Worker processes of the LocalCluster.
        rounds: Times each way is run, alternating (one process first in odd rounds).
        seed: Seed of the first recording's rooms (recording ``k`` uses ``seed + k``).
        scheduler: A running Dask scheduler to use instead of a LocalCluster (its start-up is
            then not timed: the tests use one on loopback).

    Returns:
        The figures: ``speedup`` is the median one-process time over the median cluster time;
        ``speedup_after_start`` takes off the cluster time the median time of the same
        LocalCluster started, given one empty task per worker (its processes importing legdet)
        and closed (``cluster_idle_s``, measured after each round); ``*_job_s`` add up the
        time of the jobs themselves, as each process measured it.
    """
    suffix = ".parquet" if command == "extract" else ".jsonl"
    one: list[float] = []
    cluster: list[float] = []
    idle: list[float] = []
    job_s: dict[str, list[float]] = {"one": [], "cluster": []}
    same = True
    failed = 0
    start_load = [round(x, 2) for x in os.getloadavg()]
    with tempfile.TemporaryDirectory(prefix="legdet-bench-batch-") as tmp:
        folder = Path(tmp)
        sources = _recordings(folder, n_recordings, n_scans, seed)
        warm = _recordings(folder / "warm", 1, 50, seed + 10_000)[0]
        run_job(job, warm, folder / "warm" / f"out{suffix}")  # imports, compiled kernels
        for r in range(rounds):
            order = ("one", "cluster") if r % 2 == 0 else ("cluster", "one")
            summaries: dict[str, list[str | None]] = {}
            for way in order:
                outs = output_paths(sources, folder / f"{way}{r}", suffix)
                for out in outs:
                    out.parent.mkdir(parents=True, exist_ok=True)
                pairs = list(zip(sources, outs, strict=True))
                t0 = time.perf_counter()
                if way == "one":
                    outcomes = [run_job(job, source, out) for source, out in pairs]
                else:
                    outcomes = run_batch(job, pairs, scheduler=scheduler, workers=workers)
                (one if way == "one" else cluster).append(time.perf_counter() - t0)
                failed += sum(not o.ok for o in outcomes)
                summaries[way] = [o.summary for o in outcomes]
                job_s[way].append(sum(o.seconds for o in outcomes))
            same = same and summaries["one"] == summaries["cluster"]
            # the same LocalCluster started, given one task per worker that does nothing, closed
            nothing = [(folder / f"idle{k}", folder / f"idle{k}.out") for k in range(workers)]
            t0 = time.perf_counter()
            run_batch(os.path.join, nothing, scheduler=scheduler, workers=workers)
            idle.append(time.perf_counter() - t0)
    return BatchBenchmark(
        command=command,
        recordings=n_recordings,
        scans_per_recording=n_scans,
        workers=workers,
        one_process_s=one,
        cluster_s=cluster,
        cluster_idle_s=idle,
        one_process_job_s=job_s["one"],
        cluster_job_s=job_s["cluster"],
        speedup=statistics.median(one) / statistics.median(cluster),
        speedup_after_start=statistics.median(one)
        / max(statistics.median(cluster) - statistics.median(idle), 1e-9),
        same_results=same,
        failed=failed,
        load_average_start=start_load,
        load_average_end=[round(x, 2) for x in os.getloadavg()],
        machine=machine(),
    )
