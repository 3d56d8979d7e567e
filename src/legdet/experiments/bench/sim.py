"""``legdet bench sim``: simulated scans per second on one core, for each scenario.

Each scenario is built once, simulated once to compile and warm up, then timed over
``n_scans`` scans (ray casting, sensor model and all ground truth; not writing files).
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass

from threadpoolctl import threadpool_limits

from legdet.config import SimConfig
from legdet.experiments.bench.machine import machine
from legdet.sim.scenarios import SCENARIOS, make_scenario
from legdet.sim.simulate import simulate

__all__ = ["SimBenchmark", "bench_sim"]


@dataclass(frozen=True)
class SimBenchmark:
    """Scans per second of each scenario."""

    scans: int
    sensor: str
    scans_per_second: dict[str, float]
    machine: dict[str, str]

    def as_dict(self) -> dict[str, object]:
        """Return the result as plain data, for JSON."""
        return asdict(self)


def bench_sim(n_scans: int = 2000, seed: int = 0, sensor_name: str = "sick_lms200") -> SimBenchmark:
    """Time the simulator on every scenario.

    Args:
        n_scans: Scans per scenario.
        seed: Seed of the scenarios.
        sensor_name: Sensor preset.

    Returns:
        The figures.
    """
    rates = {}
    config = SimConfig()
    with threadpool_limits(limits=1):
        for name in SCENARIOS:
            simulate(make_scenario(name, seed, 20, sensor_name), config)
            scenario = make_scenario(name, seed, n_scans, sensor_name)
            t0 = time.perf_counter()
            simulate(scenario, config)
            rates[name] = n_scans / (time.perf_counter() - t0)
    return SimBenchmark(
        scans=n_scans, sensor=sensor_name, scans_per_second=rates, machine=machine()
    )
