"""The installed legdet version, read once from the package metadata."""

from __future__ import annotations

from functools import cache
from importlib.metadata import PackageNotFoundError, version

__all__ = ["legdet_version"]


@cache  # reading the package metadata takes milliseconds; extract_features runs per scan
def legdet_version() -> str:
    """Return the installed legdet version."""
    try:
        return version("legdet")
    except PackageNotFoundError:  # pragma: no cover - running from a source tree
        return "0+unknown"
