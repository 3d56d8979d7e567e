"""Typed wrapper around numba's compiler for the hot kernels, and how kernels take parameters.

Every compiled kernel of legdet goes through :func:`compiled`, so the compile options live in one
place and mypy keeps the kernel's signature.

A kernel takes its settings and its state as ``typing.NamedTuple`` s (``CutSettings``,
``TrackTable``, ...), built once by the object that owns them (``Segmenter``, ``Tracker``); inside
numba a field is read by name. At the call from Python, though, numba reads the type of a
NamedTuple argument much more slowly than that of a plain tuple of the same values (its type
fingerprint names the class and every field), a real share of a scan's few tens of microseconds.
So the owner hands the kernel :func:`packed` (the same values as a plain tuple, built once with
the NamedTuple) and the kernel's first line names the fields again, e.g.
``settings = CutSettings(*settings)``: free in compiled code, and the field order is the class's,
never counted by hand.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar, cast

import numba

__all__ = ["compiled", "packed"]

F = TypeVar("F", bound=Callable[..., Any])
P = TypeVar("P", bound=tuple[Any, ...])


def compiled(fn: F) -> F:
    """Compile ``fn`` to machine code with numba (no Python objects, cached on disk).

    Args:
        fn: A function written in the numba subset of Python (numpy arrays, scalars, loops).

    Returns:
        The compiled function, with the same signature.
    """
    return cast("F", numba.njit(cache=True, nogil=True)(fn))


def packed(params: P) -> P:
    """Return a kernel's NamedTuple of parameters as the plain tuple numba reads fast.

    The values and their order are those of ``params``; it is typed as ``params`` because the
    kernel it goes to rebuilds the NamedTuple first thing (see the module docstring).

    Args:
        params: A NamedTuple of kernel settings or state.

    Returns:
        A plain tuple of the same values, to pass to the kernel (not to read fields from).
    """
    return cast("P", tuple(params))
