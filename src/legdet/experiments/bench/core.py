"""``legdet bench core``: segmentation + the paper's features per scan, against the reference.

Both implementations run in the same process, on the same scans, one after the other, one thread,
after a warm-up; the figures are per scan (median and 99th percentile) and their ratio.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np
from threadpoolctl import threadpool_limits

from legdet.config import SegmentConfig
from legdet.experiments.bench.machine import machine
from legdet.experiments.bench.reference import reference_features, reference_segments
from legdet.features.paper import PAPER
from legdet.segment.segmenter import Segmenter, segment_scan
from legdet.sensors.laser import Scan
from legdet.sim.scenarios import simulated_scans

__all__ = ["CoreBenchmark", "Timing", "bench_core", "bench_scans"]


@dataclass(frozen=True)
class Timing:
    """Per-scan wall-clock figures of one implementation (microseconds)."""

    median_us: float
    p99_us: float
    mean_us: float


@dataclass(frozen=True)
class CoreBenchmark:
    """Result of ``legdet bench core``."""

    scans: int
    beams: int
    segments_per_scan: float
    repeats: int
    legdet: Timing
    reference: Timing
    speedup_median: float
    machine: dict[str, str]

    def as_dict(self) -> dict[str, object]:
        """Return the result as plain data, for JSON."""
        return asdict(self)


def bench_scans(n_scans: int, seed: int = 0) -> list[Scan]:
    """Make LMS200 scans of seeded random rooms with about 20 segments each.

    Scans of the random scenario (people, furniture, clutter; 50 per room) are kept when the
    default segmentation cuts them into 16 to 26 segments, the busy scenes the benchmark is about
    (mean about 19).

    Args:
        n_scans: Number of scans.
        seed: Base seed of the rooms and the noise.

    Returns:
        The scans.
    """
    config = SegmentConfig()
    kept: list[Scan] = []
    batch = 0
    while len(kept) < n_scans:
        for scan in simulated_scans("random", 500, seed * 1000 + batch):
            if 16 <= segment_scan(scan, config).n_segments <= 26:
                kept.append(scan)
        batch += 1
    return kept[:n_scans]


def _time_per_scan(fn: Callable[[Scan], object], scans: list[Scan], repeats: int) -> Timing:
    for scan in scans[: min(20, len(scans))]:
        fn(scan)  # warm-up: compile, fill caches
    samples = []
    for _ in range(repeats):
        for scan in scans:
            t0 = time.perf_counter_ns()
            fn(scan)
            samples.append(time.perf_counter_ns() - t0)
    us = np.array(samples, np.float64) / 1e3
    return Timing(
        median_us=float(np.median(us)),
        p99_us=float(np.percentile(us, 99)),
        mean_us=float(us.mean()),
    )


def bench_core(n_scans: int = 500, repeats: int = 3, seed: int = 0) -> CoreBenchmark:
    """Time segmentation + the nine paper features per scan, legdet against the reference.

    Args:
        n_scans: Number of distinct scans.
        repeats: Times each scan is processed by each implementation.
        seed: Seed of the scans.

    Returns:
        The figures.
    """
    config = SegmentConfig()
    scans = bench_scans(n_scans, seed)
    segmenter = Segmenter(config)

    def fast(scan: Scan) -> object:
        return PAPER.compute(segmenter.segment(scan))

    def plain(scan: Scan) -> object:
        return [reference_features(p) for p in reference_segments(scan, config)]

    n_segments = sum(segment_scan(s, config).n_segments for s in scans)
    with threadpool_limits(limits=1):  # one thread for numpy's BLAS too (the reference's SVD)
        ours = _time_per_scan(fast, scans, repeats)
        reference = _time_per_scan(plain, scans, max(1, repeats // 3))
    return CoreBenchmark(
        scans=n_scans,
        beams=scans[0].n_beams,
        segments_per_scan=n_segments / n_scans,
        repeats=repeats,
        legdet=ours,
        reference=reference,
        speedup_median=reference.median_us / ours.median_us,
        machine=machine(),
    )
