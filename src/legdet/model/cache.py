"""Compiled trees kept between runs, keyed by the SHA-256 of the model file's bytes.

Building the compiled predictor of a model file walks every tree node in Python and checks the
result against onnxruntime on probe rows (:func:`legdet.model.trees.compiled_classifier`). Both
give the same answer for the same bytes, so the first use stores the checked trees as
``trees-v{CACHE_VERSION}-{sha256}.npz`` in the cache folder, and later runs load them without
onnxruntime. An entry is written only after the check passed; a file that changes by one byte has
another key. The folder is ``$LEGDET_CACHE_DIR``, else ``$XDG_CACHE_HOME/legdet``, else
``~/.cache/legdet``; where it cannot be written, nothing is kept (logged) and detection works the
same, only slower to start.
"""

from __future__ import annotations

import logging
import os
import zipfile
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from legdet.errors import LegdetError
from legdet.io.atomic import atomic_write

__all__ = ["CACHE_VERSION", "cache_dir", "cached_trees", "has_trees", "store_trees"]

logger = logging.getLogger(__name__)

CACHE_VERSION = 1
"""Layout of a cache entry (the fields of ``legdet.model.trees.TreeEnsemble``)."""


def cache_dir() -> Path:
    """Return the folder of legdet's cache (it may not exist yet)."""
    if folder := os.environ.get("LEGDET_CACHE_DIR"):
        return Path(folder)
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "legdet"


def _entry(sha256: str) -> Path:
    return cache_dir() / f"trees-v{CACHE_VERSION}-{sha256}.npz"


def has_trees(sha256: str) -> bool:
    """Return whether the cache holds checked trees of the model file with this SHA-256."""
    return _entry(sha256).is_file()


def cached_trees(sha256: str) -> dict[str, NDArray[np.generic]] | None:
    """Return the arrays of a model file's checked trees from the cache, if an entry holds them.

    Args:
        sha256: SHA-256 (hex) of the model file's bytes.

    Returns:
        The arrays by name, as :func:`store_trees` was given them (``legdet.model.trees`` makes
        them a ``TreeEnsemble``), or None when there is no readable entry (a damaged one is
        logged and ignored).
    """
    path = _entry(sha256)
    if not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as data:
            return {name: data[name] for name in data.files}
    except (OSError, ValueError, zipfile.BadZipFile) as err:
        logger.warning("%s: unreadable compiled-trees cache entry, ignored (%s)", path, err)
        return None


def store_trees(sha256: str, arrays: Mapping[str, object]) -> None:
    """Keep checked trees in the cache (atomically); a folder that cannot be written is logged.

    Args:
        sha256: SHA-256 (hex) of the model file's bytes.
        arrays: The trees' arrays and numbers by name, of trees that agreed with onnxruntime.
    """
    path = _entry(sha256)
    try:
        with atomic_write(path) as tmp, tmp.open("wb") as out:
            values = {name: np.asarray(value) for name, value in arrays.items()}
            np.savez(out, allow_pickle=False, **values)
    except (OSError, LegdetError) as err:
        logger.info("%s: compiled trees not cached (%s)", path, err)
