"""The built-in 2D laser simulator: worlds, people, sweeps, scenarios and their ground truth."""

from legdet.sim.recording import Recording, read_recording, write_recording
from legdet.sim.scenarios import DEFAULT_SCANS, SCENARIOS, make_scenario
from legdet.sim.simulate import RobotPath, Scenario, simulate, snapshot
from legdet.sim.world import ObjectClass, World

__all__ = [
    "DEFAULT_SCANS",
    "SCENARIOS",
    "ObjectClass",
    "Recording",
    "RobotPath",
    "Scenario",
    "World",
    "make_scenario",
    "read_recording",
    "simulate",
    "snapshot",
    "write_recording",
]
