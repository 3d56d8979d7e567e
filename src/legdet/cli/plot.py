"""The ``legdet plot`` commands: pictures of a recording's scans and of its scenario's map.

A recording is a folder written by ``legdet simulate`` (one per scenario). Without one, the
commands can simulate a scenario on the fly (``--scenario NAME --seed S --scans N``).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from legdet.cli.detect import plot_detections
from legdet.cli.options import REPLACED_FILE, ConfigOption, console

if TYPE_CHECKING:
    from legdet.config import SimConfig
    from legdet.sim.recording import Recording

__all__ = ["plot_app"]

plot_app = typer.Typer(
    help="Pictures of scans, scenarios and detections (PNG, GIF, MP4).", no_args_is_help=True
)
plot_app.command("detections")(plot_detections)

RecordingArgument = Annotated[
    Path | None,
    typer.Argument(
        help="Recording folder (from legdet simulate); may be left out with --scenario.",
        show_default=False,
    ),
]
OutOption = Annotated[Path, typer.Option("--out", help="Output PNG file. " + REPLACED_FILE)]
ScenarioOption = Annotated[
    str | None,
    typer.Option(
        "--scenario", help="Simulate this scenario if RECORDING_DIR is not given or does not exist."
    ),
]
SeedOption = Annotated[int, typer.Option("--seed", help="Seed of the simulated scenario.")]
ScansOption = Annotated[
    int | None, typer.Option("--scans", help="Scans to simulate (default: the scenario's).")
]


def _recording(
    folder: Path | None, scenario: str | None, seed: int, scans: int | None, sim: SimConfig
) -> Recording:
    """Read the recording, or simulate the scenario when the folder is absent and one is named."""
    from legdet.errors import DataFileError
    from legdet.sim.recording import read_recording
    from legdet.sim.scenarios import make_scenario
    from legdet.sim.simulate import simulate

    if folder is not None and folder.exists():
        return read_recording(folder)
    if scenario is None:
        where = "no RECORDING_DIR given" if folder is None else f"{folder}: no such folder"
        msg = f"{where}; pass a recording folder (legdet simulate) or --scenario NAME"
        raise DataFileError(msg)
    with console().status(f"simulating {scenario}"):
        return simulate(make_scenario(scenario, seed, scans), sim)


@plot_app.command("scan")
def scan_command(
    recording_dir: RecordingArgument = None,
    *,
    index: Annotated[int, typer.Option("--index", help="Scan index (0-based).")],
    out: OutOption,
    config_path: ConfigOption = None,
    world: Annotated[
        bool, typer.Option("--world", help="Draw in the world frame, over the whole map.")
    ] = False,
    scenario: ScenarioOption = None,
    seed: SeedOption = 0,
    scans: ScansOption = None,
) -> None:
    """Draw one scan: points, segments coloured by their true label, true legs."""
    from legdet.config import load_config
    from legdet.io.outputs import claim_output
    from legdet.plot import draw_scan

    with claim_output(out, [recording_dir, config_path], suffixes=(".png",)):
        config = load_config(config_path)
        recording = _recording(recording_dir, scenario, seed, scans, config.sim)
        path = draw_scan(recording, index, config, out, world_frame=world)
    console().print(f"scan {index} of {recording.scenario} -> {path}")


@plot_app.command("map")
def map_command(
    recording_dir: RecordingArgument = None,
    *,
    out: OutOption,
    config_path: ConfigOption = None,
    scenario: ScenarioOption = None,
    seed: SeedOption = 0,
    scans: ScansOption = None,
) -> None:
    """Draw the scenario's map: objects, the robot's path, people's trajectories."""
    from legdet.config import load_config
    from legdet.io.outputs import claim_output
    from legdet.plot import draw_map

    with claim_output(out, [recording_dir, config_path], suffixes=(".png",)):
        config = load_config(config_path)
        recording = _recording(recording_dir, scenario, seed, scans, config.sim)
        path = draw_map(recording, out)
    console().print(f"map of {recording.scenario} ({recording.n_scans} scans) -> {path}")
