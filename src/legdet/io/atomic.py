"""Write a file or a directory under a temporary name, then rename it into place.

Nothing half-written ever appears at the target path: the caller writes to a temporary path in the
same directory (so the final rename stays on one file system), and only a block that finishes
without an exception renames it onto the target. The temporary is removed on any exception.
"""

from __future__ import annotations

import os
import secrets
import shutil
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from pathlib import Path

from legdet.errors import DataFileError

__all__ = ["atomic_write"]


def _temporary_sibling(path: Path, kind: str) -> Path:
    """Return a fresh, not yet existing path beside ``path``, hidden and marked ``kind``."""
    while True:
        candidate = path.with_name(f".{path.name}.{kind}-{os.getpid()}-{secrets.token_hex(4)}")
        if not candidate.exists() and not candidate.is_symlink():
            return candidate


def _remove(path: Path) -> None:
    """Remove a file or a directory tree, ignoring what is already gone."""
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        with suppress(FileNotFoundError):
            path.unlink()


def _replace_directory(tmp: Path, path: Path, *, overwrite: bool) -> None:
    """Rename the finished directory ``tmp`` onto ``path``, moving an old target aside first."""
    if not path.exists():
        tmp.rename(path)
        return
    if not overwrite:
        msg = f"{path}: exists already; pass overwrite=True to replace it"
        raise DataFileError(msg)
    old = _temporary_sibling(path, "old")
    path.rename(old)
    try:
        tmp.rename(path)
    except BaseException:
        old.rename(path)
        raise
    _remove(old)


@contextmanager
def atomic_write(path: Path, *, overwrite: bool = False) -> Iterator[Path]:
    """Yield a temporary path beside ``path`` and rename it onto ``path`` when the block succeeds.

    The temporary path (``.{name}.tmp-{pid}-{random}`` in the same directory) does not exist yet:
    the caller creates a file or a directory there (a rosbag2 writer needs a directory that does
    not exist). Missing parent directories are created.

    Args:
        path: The final path of the file or directory.
        overwrite: Replace an existing target *directory*. An existing target file is always
            replaced (``os.replace``), as an ordinary write would.

    Yields:
        The temporary path to write to.

    Raises:
        DataFileError: If the parent directory cannot be created, the target is an existing
            directory and ``overwrite`` is False, the block created nothing at the temporary
            path, or the rename fails. An exception inside the block propagates unchanged after
            the temporary is removed.
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        msg = f"{path}: cannot create directory {path.parent}: {err.strerror or err}"
        raise DataFileError(msg) from err
    if path.is_dir() and not overwrite:
        msg = f"{path}: exists already as a directory; pass overwrite=True to replace it"
        raise DataFileError(msg)
    tmp = _temporary_sibling(path, "tmp")
    try:
        yield tmp
    except BaseException:
        _remove(tmp)
        raise
    try:
        if tmp.is_dir() and not tmp.is_symlink():
            _replace_directory(tmp, path, overwrite=overwrite)
        elif tmp.exists() or tmp.is_symlink():
            tmp.replace(path)
        else:
            msg = f"{path}: nothing was written (no file or directory at {tmp.name})"
            raise DataFileError(msg)
    except DataFileError:
        _remove(tmp)
        raise
    except OSError as err:
        _remove(tmp)
        msg = f"{path}: cannot rename {tmp.name} into place: {err.strerror or err}"
        raise DataFileError(msg) from err
