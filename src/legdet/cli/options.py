"""What every ``legdet`` command shares: the console and the common options."""

from __future__ import annotations

import sys
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

if TYPE_CHECKING:
    from rich.console import Console
    from rich.progress import Progress

    from legdet.sensors.region import Region

from legdet.errors import ConfigError

__all__ = [
    "REPLACED_FILE",
    "REPLACED_FOLDER",
    "ConfigOption",
    "FovOption",
    "RangeOption",
    "SourceArgument",
    "SourcesArgument",
    "TopicOption",
    "console",
    "print_error",
    "progress_bar",
    "region_option",
    "source_kind",
]

REPLACED_FILE = "An existing output is replaced once the new one is complete; never an input."
"""The overwrite policy of every command that writes one file (or one bag), for its --help."""
REPLACED_FOLDER = (
    "Files of the same names in it are replaced once each is complete, others are kept; "
    "never an input."
)
"""The overwrite policy of every command that writes into a folder, for its --help."""


@cache
def console() -> Console:
    """Return the console every command prints to, made on first use (rich takes a while)."""
    from rich.console import Console

    return Console()


def print_error(line: str) -> None:
    """Write a line to stderr; a file name that is not UTF-8 is written as its bytes."""
    try:
        data = line.encode("utf-8", "surrogateescape")
    except UnicodeEncodeError:
        data = line.encode("utf-8", "backslashreplace")
    buffer = getattr(sys.stderr, "buffer", None)
    if buffer is None:
        sys.stderr.write(data.decode("utf-8", "backslashreplace"))
        return
    sys.stderr.flush()
    buffer.write(data)
    buffer.flush()


ConfigOption = Annotated[
    Path | None, typer.Option("--config", help="TOML file with config sections.")
]
TopicOption = Annotated[
    str | None,
    typer.Option("--topic", help="LaserScan or PointCloud2 topic (default: the only one)."),
]
SourceArgument = Annotated[
    Path,
    typer.Argument(help="A bag, .csv/.npz scan file, .ply/.pcd cloud or a folder of them."),
]
SourcesArgument = Annotated[
    list[Path],
    typer.Argument(
        help="Recordings: bags, .csv/.npz scan files, .ply/.pcd clouds or folders of them "
        "(several with --out-dir)."
    ),
]


def source_kind(path: Path) -> str:
    """Return the kind of a scan source for the feature table: ``file`` or ``bag``."""
    from legdet.io.sources import scan_source_kind  # rosbags and numpy: not for --help

    return "bag" if scan_source_kind(path) == "bag" else "file"


def progress_bar(label: str) -> Progress:
    """Return the progress bar every long command shows: its name, a bar, done/total, time."""
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
    )

    return Progress(
        TextColumn(f"[bold]{label}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        console=console(),
        transient=True,
    )


FovOption = Annotated[
    str | None,
    typer.Option(
        "--fov",
        help="Bearings LOW,HIGH in degrees (laser frame: 0 ahead, left positive), e.g. -80,12.",
    ),
]
RangeOption = Annotated[
    str | None,
    typer.Option("--range", help="Distances LOW,HIGH from the laser in metres, e.g. 0,8."),
]


def region_option(
    fov: str | None, range_m: str | None
) -> tuple[Region, tuple[float, float] | None]:
    """Parse ``--fov LOW,HIGH`` (degrees) and ``--range LOW,HIGH`` (metres) into a region.

    Args:
        fov: The ``--fov`` text, or None for every bearing.
        range_m: The ``--range`` text, or None for every distance.

    Returns:
        The region, and the bearings in degrees as given (None when not).

    Raises:
        typer.BadParameter: If a value is not two ordered numbers, or out of range (the option
            is named).
    """
    try:
        from legdet.sensors.region import region_from_text  # numpy: not for --help

        region = region_from_text(fov, range_m)
    except ConfigError as err:
        hint = "--fov" if str(err).startswith("--fov") else "--range"
        raise typer.BadParameter(str(err), param_hint=hint) from err
    if region.bearing_rad is None or fov is None:
        return region, None
    low, high = (float(v) for v in fov.split(","))
    return region, (low, high)


TopicsOption = Annotated[
    list[str] | None,
    typer.Option(
        "--topic",
        help=(
            "LaserScan topic (default: the only one); repeat it, or give 'all', for several "
            "lasers joined in the --frame."
        ),
    ),
]
FrameOption = Annotated[
    str | None,
    typer.Option(
        "--frame",
        help=(
            "Write positions in this frame (odom, base_link), through the bag's /tf, /tf_static "
            "or nav_msgs/Odometry and --static-poses (default: the laser's frame)."
        ),
    ),
]
StaticPosesOption = Annotated[
    Path | None,
    typer.Option(
        "--static-poses",
        help="TOML file of fixed frame poses: [left_laser] parent, x, y, yaw_deg (docs/ros.md).",
    ),
]
