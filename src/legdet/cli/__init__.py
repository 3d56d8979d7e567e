"""The ``legdet`` command line (typer + rich), a thin adapter over the library."""

from legdet.cli.main import app, main

__all__ = ["app", "main"]
