"""``legdet bench startup``: whole commands as a user runs them, start-up included.

The ``legdet`` commands run as fresh processes (``python -m legdet``, this interpreter), each a few
times, and the median wall time is reported: ``--help``, ``info BAG`` and ``detect BAG --out
X.jsonl``. The throughput of ``detect`` after start-up is the difference of two runs: the whole bag
and a bag of its first :data:`SHORT_SCANS` scans (the same messages, copied byte for byte), so
start-up (imports, model load, compiled-code cache) cancels out; the two run alternately and the
median of the paired differences is taken, so that a drifting load cancels out too. Beside
them, in this process and after a warm-up: reading one scan from the bag, and the per-scan loop
of detection on scans in memory (the figure ``legdet bench detect`` reports in detail).

Each figure is given twice: wall time, which the targets are set on, and CPU time (user + system of
the process, or of this thread for the in-process loops), which on a shared, loaded machine is
close to what an idle machine's wall time would be: the wall time there includes the waits for a
core.
"""

from __future__ import annotations

import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

from legdet.errors import DataFileError
from legdet.experiments.bench.machine import machine

__all__ = ["DEMO_BAG", "GOALS", "SHORT_SCANS", "Figure", "StartupBenchmark", "bench_startup"]

DEMO_BAG = Path("..") / "shared" / "data" / "leg_tracker" / "demo_stationary_simple_environment.bag"
"""The recording the issue's targets are set on (1,265 scans, 512 beams), from the project root."""
SHORT_SCANS = 10
"""Scans of the short bag whose run is subtracted to leave the throughput after start-up."""
GOALS = {
    "help_s": 0.3,
    "detect_wall_s": 1.5,
    "scans_per_s_after_startup": 3000.0,
    "read_us_per_scan": 40.0,
}
"""The targets of issue 13: at most (seconds, microseconds) or at least (scans per second)."""


@dataclass(frozen=True)
class Figure:
    """One figure, as wall time and as CPU time (seconds, or microseconds where named so)."""

    wall: float
    cpu: float


@dataclass(frozen=True)
class StartupBenchmark:
    """Result of ``legdet bench startup``: medians of ``repeats`` runs.

    ``scans_per_s_after_startup`` is None where the whole bag's run was not slower than the short
    bag's (the noise of start-up exceeded the work: rerun on a quieter machine).
    """

    bag: str
    scans: int
    repeats: int
    help_s: Figure
    info_s: Figure
    detect_s: Figure
    detect_short_s: Figure
    scans_per_s_after_startup: Figure | None
    read_us_per_scan: Figure
    detect_loop_us_per_scan: Figure
    goals: dict[str, float]
    goals_met_wall: dict[str, bool]
    goals_met_cpu: dict[str, bool]
    load_average: tuple[float, float, float]
    machine: dict[str, str]

    def as_dict(self) -> dict[str, object]:
        """Return the result as plain data, for JSON."""
        return asdict(self)


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _run(args: list[str]) -> tuple[float, float]:
    """Wall and CPU time (s) of one run of ``python -m legdet ARGS`` as a fresh process."""
    cpu0 = _children_cpu()
    t0 = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "legdet", *args],
        capture_output=True,
        text=True,
        check=False,
    )
    wall, cpu = time.perf_counter() - t0, _children_cpu() - cpu0
    if done.returncode != 0:
        msg = f"legdet {' '.join(args)}: exit {done.returncode}: {done.stderr.strip()[-500:]}"
        raise DataFileError(msg)
    return wall, cpu


def _median(times: list[tuple[float, float]]) -> Figure:
    return Figure(statistics.median(t[0] for t in times), statistics.median(t[1] for t in times))


def _wall(args: list[str], repeats: int) -> Figure:
    """Median wall and CPU time (s) of ``python -m legdet ARGS`` as a fresh process."""
    return _median([_run(args) for _ in range(repeats)])


def _paired(
    long: list[str], short: list[str], repeats: int
) -> tuple[Figure, Figure, tuple[float, float]]:
    """Run two commands alternately: their medians and the median of the paired differences.

    On a shared machine the load drifts between runs; alternating the runs and taking the
    difference pair by pair cancels most of that drift, where two medians taken one after the
    other would not.
    """
    pairs = [(_run(long), _run(short)) for _ in range(repeats)]
    differences = (
        statistics.median(a[0] - b[0] for a, b in pairs),
        statistics.median(a[1] - b[1] for a, b in pairs),
    )
    return _median([a for a, _ in pairs]), _median([b for _, b in pairs]), differences


def _short_bag(bag: Path, topic: str, out: Path, n_scans: int) -> None:
    """Copy the first ``n_scans`` messages of a topic of a ROS 1 bag, byte for byte."""
    from rosbags.rosbag1 import Reader, Writer  # noqa: PLC0415

    with Reader(bag) as reader, Writer(out) as writer:
        (source,) = [c for c in reader.connections if c.topic == topic]
        target = writer.add_connection(
            topic,
            source.msgtype,
            msgdef=source.msgdef.data,
            md5sum=source.digest,
        )
        for k, (_, t_ns, raw) in enumerate(reader.messages([source])):
            if k == n_scans:
                break
            writer.write(target, t_ns, raw)


def _per_scan(run: Callable[[], int], repeats: int) -> Figure:
    """Median wall and thread CPU time per scan (us) of ``run``, which returns its scan count."""
    walls, cpus = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter_ns(), time.thread_time_ns()
        n = run()
        walls.append((time.perf_counter_ns() - t0) / 1e3 / n)
        cpus.append((time.thread_time_ns() - c0) / 1e3 / n)
    return Figure(statistics.median(walls), statistics.median(cpus))


def _in_process(bag: Path, topic: str, repeats: int) -> tuple[int, Figure, Figure]:
    """Scans in the bag, read cost per scan (us) and detection per scan in memory (us)."""
    from legdet.detect.detector import LegDetector  # noqa: PLC0415
    from legdet.io.bags import read_scans  # noqa: PLC0415

    scans = list(read_scans(bag, topic))  # warm-up: types, caches
    read = _per_scan(lambda: sum(1 for _ in read_scans(bag, topic)), repeats)
    detector = LegDetector()
    for index, scan in enumerate(scans[:20]):
        detector.detect(scan, index)  # warm-up: compile, fill caches

    def loop() -> int:
        for index, scan in enumerate(scans):
            detector.detect(scan, index)
        return len(scans)

    return len(scans), read, _per_scan(loop, repeats)


def bench_startup(bag: Path = DEMO_BAG, repeats: int = 3) -> StartupBenchmark:
    """Time ``legdet`` commands as processes and the per-scan loop beside them.

    Args:
        bag: A ROS 1 bag with one LaserScan topic (default: the demo recording).
        repeats: Runs of each command (and passes in process); the median is reported.

    Returns:
        The figures and which of :data:`GOALS` they meet.

    Raises:
        DataFileError: If the bag is missing, has not exactly one LaserScan topic, or a command
            fails.
    """
    from legdet.io.bags import laserscan_topics  # noqa: PLC0415

    if not bag.is_file():
        msg = f"{bag}: no such bag (the demo recording is in ../shared/data/leg_tracker)"
        raise DataFileError(msg)
    topics = laserscan_topics(bag)
    if len(topics) != 1:
        msg = f"{bag}: expected one LaserScan topic, got {', '.join(topics) or 'none'}"
        raise DataFileError(msg)
    n_scans, read_us, loop_us = _in_process(bag, topics[0], repeats)
    with tempfile.TemporaryDirectory(prefix="legdet-bench-startup-") as tmp:
        short = Path(tmp) / "short.bag"
        _short_bag(bag, topics[0], short, SHORT_SCANS)
        _wall(["detect", str(bag), "--out", f"{tmp}/warm.jsonl"], 1)  # fills the numba cache
        help_s = _wall(["--help"], repeats)
        info_s = _wall(["info", str(bag)], repeats)
        detect_s, short_s, work = _paired(
            ["detect", str(bag), "--out", f"{tmp}/all.jsonl"],
            ["detect", str(short), "--out", f"{tmp}/short.jsonl"],
            repeats,
        )
    rate = Figure(*((n_scans - SHORT_SCANS) / w for w in work)) if min(work) > 0 else None
    met = {}
    for kind in ("wall", "cpu"):
        figures = {
            "help_s": getattr(help_s, kind),
            "detect_wall_s": getattr(detect_s, kind),
            "scans_per_s_after_startup": 0.0 if rate is None else getattr(rate, kind),
            "read_us_per_scan": getattr(read_us, kind),
        }
        met[kind] = {
            name: figures[name] >= goal if name.startswith("scans_per_s") else figures[name] <= goal
            for name, goal in GOALS.items()
        }
    return StartupBenchmark(
        bag=str(bag),
        scans=n_scans,
        repeats=repeats,
        help_s=help_s,
        info_s=info_s,
        detect_s=detect_s,
        detect_short_s=short_s,
        scans_per_s_after_startup=rate,
        read_us_per_scan=read_us,
        detect_loop_us_per_scan=loop_us,
        goals=dict(GOALS),
        goals_met_wall=met["wall"],
        goals_met_cpu=met["cpu"],
        load_average=os.getloadavg(),
        machine=machine(),
    )
