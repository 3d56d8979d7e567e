"""The errors legdet raises: one root class, a few kinds.

Every message says what is wrong, where, the bad value and what was expected.
"""

from __future__ import annotations

__all__ = [
    "ConfigError",
    "DataFileError",
    "FeatureError",
    "LegdetError",
    "ModelFileError",
    "ScanError",
    "one_line",
]


class LegdetError(Exception):
    """Root of every error that legdet raises on purpose."""


class ConfigError(LegdetError, ValueError):
    """A configuration file or value is invalid."""


class ScanError(LegdetError, ValueError):
    """A scan's fields are inconsistent (lengths, angles, ranges)."""


class FeatureError(LegdetError, ValueError):
    """A feature set or column is unknown, or features cannot be computed."""


class DataFileError(LegdetError, OSError):
    """An input or output data file is missing, malformed or truncated."""


class ModelFileError(LegdetError, OSError):
    """A model file is malformed, tampered with or does not fit the data."""


def one_line(text: str) -> str:
    """Join the lines of a (foreign) message into one: a legdet error is one line on stderr.

    Args:
        text: The message, perhaps of several lines (a YAML parser's, say).

    Returns:
        Its non-blank lines, stripped and joined with ``"; "``.
    """
    return "; ".join(line.strip() for line in text.splitlines() if line.strip())
