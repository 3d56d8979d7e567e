"""Write a file or a directory under a temporary name, then rename it into place.

Nothing half-written ever appears at the target path: the caller writes to a temporary path in the
same directory (so the final rename stays on one file system), and only a block that finishes
without an exception renames it onto the target. The temporary is removed on any exception; one
left by a process that was killed (``.NAME.tmp-PID-...``, ``.NAME.old-PID-...``) is removed by the
next write to the same path once no process PID runs any more.
"""

from __future__ import annotations

import os
import re
import secrets
import shutil
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from pathlib import Path

from legdet.errors import DataFileError

__all__ = ["atomic_write", "remove_stale_temporaries"]


_KINDS = ("tmp", "old")
"""The marks of temporaries: a new file or folder being written, an old one moved aside."""


def _utf8_name(name: str) -> str:
    """``name`` with the bytes that are not UTF-8 (surrogate escapes) replaced by ``_``."""
    return re.sub("[\udc80-\udcff]", "_", name)


def _temporary_sibling(path: Path, kind: str) -> Path:
    """Return a fresh, not yet existing path beside ``path``, hidden and marked ``kind``.

    Its name is UTF-8 even where ``path``'s is not, so libraries that take only UTF-8 paths
    (SQLite, pyarrow) can write it.
    """
    while True:
        name = f".{_utf8_name(path.name)}.{kind}-{os.getpid()}-{secrets.token_hex(4)}"
        candidate = path.with_name(name)
        if not candidate.exists() and not candidate.is_symlink():
            return candidate


def _is_running(pid: int) -> bool:
    """Whether a process ``pid`` exists (one of another user counts as running)."""
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True
    return True


def remove_stale_temporaries(path: Path) -> list[Path]:
    """Remove the temporaries of ``path`` that processes no longer running left behind.

    A temporary of ``path`` is ``.NAME.tmp-PID-...`` or ``.NAME.old-PID-...`` beside it (what
    :func:`atomic_write` makes); one whose process PID still runs is never touched.

    Args:
        path: The output path.

    Returns:
        The temporaries removed.
    """
    path = Path(path)
    pattern = re.compile(rf"\.{re.escape(_utf8_name(path.name))}\.(?:{'|'.join(_KINDS)})-(\d+)-")
    removed: list[Path] = []
    try:
        siblings = list(path.parent.iterdir())
    except OSError:
        return removed
    for sibling in siblings:
        found = pattern.match(sibling.name)
        if found and not _is_running(int(found.group(1))):
            _remove(sibling)
            removed.append(sibling)
    return removed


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
    not exist). Missing parent directories are created, and temporaries of ``path`` left by
    processes that no longer run are removed (:func:`remove_stale_temporaries`).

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
    remove_stale_temporaries(path)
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
