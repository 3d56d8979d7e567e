"""The ``legdet plot`` commands: pictures of a recording's scans and of its scenario's map."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

from legdet.config import SimConfig, load_config
from legdet.errors import DataFileError
from legdet.plot import draw_map, draw_scan
from legdet.sim.recording import Recording, read_recording
from legdet.sim.scenarios import make_scenario
from legdet.sim.simulate import simulate

__all__ = ["plot_app"]

plot_app = typer.Typer(help="Pictures of scans and scenarios (PNG).", no_args_is_help=True)

console = Console()

RecordingArgument = Annotated[
    Path | None,
    typer.Argument(
        help="Recording folder (from write_recording); may be left out with --scenario.",
        show_default=False,
    ),
]
OutOption = Annotated[Path, typer.Option("--out", help="Output PNG file.")]
ScenarioOption = Annotated[
    str | None,
    typer.Option(
        "--scenario", help="Simulate this scenario instead (when RECORDING_DIR does not exist)."
    ),
]
SeedOption = Annotated[int, typer.Option("--seed", help="Seed of the simulated scenario.")]
ScansOption = Annotated[
    int | None, typer.Option("--scans", help="Scans to simulate (default: the scenario's).")
]


def _recording(
    folder: Path | None, scenario: str | None, seed: int, scans: int | None
) -> Recording:
    """Read the recording, or simulate the scenario when the folder is absent and one is named."""
    if folder is not None and folder.exists():
        return read_recording(folder)
    if scenario is None:
        where = "no RECORDING_DIR given" if folder is None else f"{folder}: no such folder"
        msg = f"{where}; pass an existing recording folder or --scenario NAME to simulate one"
        raise DataFileError(msg)
    return simulate(make_scenario(scenario, seed, scans), SimConfig())


@plot_app.command("scan")
def scan_command(
    recording_dir: RecordingArgument = None,
    *,
    index: Annotated[int, typer.Option("--index", help="Scan index (0-based).")],
    out: OutOption,
    config_path: Annotated[
        Path | None, typer.Option("--config", help="TOML file with config sections.")
    ] = None,
    world: Annotated[
        bool, typer.Option("--world", help="Draw in the world frame, over the map.")
    ] = False,
    scenario: ScenarioOption = None,
    seed: SeedOption = 0,
    scans: ScansOption = None,
) -> None:
    """Draw one scan: points, segments coloured by their true label, true legs."""
    config = load_config(config_path)
    recording = _recording(recording_dir, scenario, seed, scans)
    path = draw_scan(recording, index, config, out, world_frame=world)
    console.print(f"scan {index} of {recording.scenario} -> {path}")


@plot_app.command("map")
def map_command(
    recording_dir: RecordingArgument = None,
    *,
    out: OutOption,
    scenario: ScenarioOption = None,
    seed: SeedOption = 0,
    scans: ScansOption = None,
) -> None:
    """Draw the scenario's map: objects, the robot's path, people's trajectories."""
    recording = _recording(recording_dir, scenario, seed, scans)
    path = draw_map(recording, out)
    console.print(f"map of {recording.scenario} ({recording.n_scans} scans) -> {path}")
