"""What every ``legdet`` command shares: the console and the common options."""

from __future__ import annotations

from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

if TYPE_CHECKING:
    from rich.console import Console
    from rich.progress import Progress

__all__ = [
    "REPLACED_FILE",
    "REPLACED_FOLDER",
    "ConfigOption",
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


@cache
def console() -> Console:
    """Return the console every command prints to, made on first use (rich takes a while)."""
    from rich.console import Console

    return Console()


ConfigOption = Annotated[
    Path | None, typer.Option("--config", help="TOML file with config sections.")
]
TopicOption = Annotated[
    str | None, typer.Option("--topic", help="LaserScan topic (default: the only one).")
]


def source_kind(path: Path) -> str:
    """Return the kind of a scan source for the feature table: ``file`` or ``bag``."""
    return "file" if path.suffix in (".csv", ".npz") else "bag"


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
