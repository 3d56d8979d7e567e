"""What every ``legdet`` command shares: the console and the common options."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from legdet.io.sources import scan_source_kind

__all__ = [
    "REPLACED_FILE",
    "REPLACED_FOLDER",
    "ConfigOption",
    "SourceArgument",
    "TopicOption",
    "console",
    "progress_bar",
    "source_kind",
]

REPLACED_FILE = "An existing output is replaced once the new one is complete; never an input."
"""The overwrite policy of every command that writes one file (or one bag), for its --help."""
REPLACED_FOLDER = (
    "Files of the same names in it are replaced once each is complete, others are kept; "
    "never an input."
)
"""The overwrite policy of every command that writes into a folder, for its --help."""

console = Console()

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


def source_kind(path: Path) -> str:
    """Return the kind of a scan source for the feature table: ``file`` or ``bag``."""
    return "bag" if scan_source_kind(path) == "bag" else "file"


def progress_bar(label: str) -> Progress:
    """Return the progress bar every long command shows: its name, a bar, done/total, time."""
    return Progress(
        TextColumn(f"[bold]{label}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        console=console,
        transient=True,
    )
