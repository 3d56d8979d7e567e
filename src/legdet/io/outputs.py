"""Claim an output path before a command's work: never an input, a writable place, one writer.

Every command that writes calls :func:`check_output` (or :func:`claim_output`, which also locks)
before it reads or computes anything, so a mistake costs nothing:

* the output is not an input, does not contain one and is not inside one (a ROS 2 bag folder, a
  recording folder), judged by device and inode (``os.stat``), so symbolic links, ``..`` and hard
  links do not hide it;
* its suffix is one the command can write;
* a file is not written where a folder is, nor a folder where a file is, and the nearest existing
  folder above it is a folder that can be written.

:func:`claim_output` then holds a lock (``fcntl.flock``, non-blocking) on ``.NAME.lock`` beside
the output until the block ends, so a second run to the same output is refused at once.
"""

from __future__ import annotations

import errno
import fcntl
import os
from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager, suppress
from pathlib import Path
from typing import Literal

from legdet.errors import DataFileError

__all__ = ["OutputKind", "check_output", "claim_output", "lock_path"]

OutputKind = Literal["file", "folder", "any"]
"""What an output is: a file, a folder (written into), or either (a bag file or a bag folder)."""


def _identity(path: Path) -> tuple[int, int] | None:
    """The (device, inode) of an existing path, following links; None if it does not exist."""
    try:
        st = path.stat()
    except OSError:
        return None
    return st.st_dev, st.st_ino


def _chain(path: Path) -> list[tuple[int, int]]:
    """The identities of ``path`` (if it exists) and of every existing folder above it."""
    absolute = Path(path).resolve()
    found = []
    for p in (absolute, *absolute.parents):
        ident = _identity(p)
        if ident is not None:
            found.append(ident)
    return found


def _nearest_existing(path: Path) -> Path:
    """The nearest path at or above ``path`` that exists (at worst the root)."""
    absolute = Path(path).resolve()
    for p in (absolute, *absolute.parents):
        if p.exists():
            return p
    return absolute  # pragma: no cover - the root always exists


def _check_not_an_input(out: Path, inputs: Iterable[Path]) -> None:
    resolved = out.resolve()  # "missing/../x" names x, though "missing" does not exist
    out_id = _identity(resolved)
    above_out = _chain(resolved.parent)
    for source in inputs:
        source_id = _identity(source)
        if source_id is None:
            continue  # a missing input is its reader's error, and nothing to lose
        if out_id == source_id:
            msg = f"{out}: the output is the input {source}; write to another path"
            raise DataFileError(msg)
        if source_id in above_out:
            msg = f"{out}: the output is inside the input {source}; write outside it"
            raise DataFileError(msg)
        if out_id is not None and out_id in _chain(source.parent):
            msg = f"{out}: the output folder holds the input {source}; write elsewhere"
            raise DataFileError(msg)


def _check_place(out: Path, kind: OutputKind) -> None:
    if out.exists():
        if kind == "file" and out.is_dir():
            msg = f"{out}: is a folder; expected a file path to write"
            raise DataFileError(msg)
        if kind == "folder" and not out.is_dir():
            msg = f"{out}: is a file; expected a folder to write into"
            raise DataFileError(msg)
    place = _nearest_existing(out if kind == "folder" else out.parent)
    if not place.is_dir():
        msg = f"{out}: cannot be written: {place} is a file, not a folder"
        raise DataFileError(msg)
    if not os.access(place, os.W_OK | os.X_OK):
        msg = f"{out}: cannot be written: folder {place} is not writable"
        raise DataFileError(msg)


def check_output(
    out: Path,
    inputs: Iterable[Path | None] = (),
    *,
    suffixes: Sequence[str] | None = None,
    kind: OutputKind = "file",
) -> None:
    """Refuse an output that would destroy an input, has a wrong suffix or cannot be written.

    Nothing is created: call it before any work.

    Args:
        out: The output path.
        inputs: Every file or folder the command reads (None entries are skipped).
        suffixes: The suffixes the command can write (lower case, with the dot; ``""`` for none),
            or None for any.
        kind: Whether the output is a file, a folder written into, or either.

    Raises:
        DataFileError: If the output is, contains or lies inside an input, its suffix is not one
            of ``suffixes``, it is a folder where a file is expected (or the other way round), or
            the folder it goes in is a file or not writable. The message names the path.
    """
    out = Path(out)
    if suffixes is not None and out.suffix.lower() not in suffixes:
        shown = ", ".join(s or "(none)" for s in suffixes)
        msg = f"{out}: cannot write suffix {out.suffix or '(none)'!r}; expected {shown}"
        raise DataFileError(msg)
    _check_not_an_input(out, [Path(p) for p in inputs if p is not None])
    _check_place(out, kind)


def lock_path(out: Path) -> Path:
    """Return the lock file of an output: ``.NAME.lock`` beside it."""
    out = Path(out)
    return out.with_name(f".{out.name}.lock")


def _made_folders(folder: Path) -> list[Path]:
    """Create ``folder`` and its missing parents; return those created, deepest first."""
    missing = []
    p = Path(folder).resolve()
    while not p.exists():
        missing.append(p)
        p = p.parent
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        msg = f"{folder}: cannot create folder: {err.strerror or err}"
        raise DataFileError(msg) from err
    return missing


def _acquire(lock: Path, out: Path) -> int:
    """Open and lock ``lock`` without waiting; return its descriptor."""
    while True:
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as err:
            msg = f"{out}: cannot create lock file {lock.name}: {err.strerror or err}"
            raise DataFileError(msg) from err
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as err:
            os.close(fd)
            if err.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                msg = f"{out}: another legdet run is writing it (lock {lock} is held); try later"
                raise DataFileError(msg) from err
            msg = f"{out}: cannot lock {lock.name}: {err.strerror or err}"
            raise DataFileError(msg) from err
        st = os.fstat(fd)
        if _identity(lock) == (st.st_dev, st.st_ino):
            return fd
        os.close(fd)  # the holder removed it as we opened it: lock the new one


@contextmanager
def claim_output(
    out: Path,
    inputs: Iterable[Path | None] = (),
    *,
    suffixes: Sequence[str] | None = None,
    kind: OutputKind = "file",
) -> Iterator[Path]:
    """Check an output (:func:`check_output`) and hold its lock while the block runs.

    Missing folders above the output are created for the lock and removed again when the block
    leaves them empty; the lock file is removed at the end.

    Args:
        out: The output path.
        inputs: Every file or folder the command reads (None entries are skipped).
        suffixes: The suffixes the command can write, or None for any.
        kind: Whether the output is a file, a folder written into, or either.

    Yields:
        The output path.

    Raises:
        DataFileError: As :func:`check_output`, or if another process holds the output's lock.
    """
    out = Path(out)
    check_output(out, inputs, suffixes=suffixes, kind=kind)
    lock = lock_path(out)
    made = _made_folders(lock.parent)
    try:
        fd = _acquire(lock, out)
    except BaseException:
        _remove_empty(made)
        raise
    try:
        yield out
    finally:
        with suppress(OSError):
            lock.unlink()
        os.close(fd)
        _remove_empty(made)


def _remove_empty(folders: list[Path]) -> None:
    for folder in folders:
        try:
            folder.rmdir()
        except OSError:
            return
