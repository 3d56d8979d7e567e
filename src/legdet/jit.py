"""Typed wrapper around numba's compiler for the hot kernels.

Every compiled kernel of legdet goes through :func:`compiled`, so the compile options live in one
place and mypy keeps the kernel's signature.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar, cast

import numba

__all__ = ["compiled"]

F = TypeVar("F", bound=Callable[..., Any])


def compiled(fn: F) -> F:
    """Compile ``fn`` to machine code with numba (no Python objects, cached on disk).

    Args:
        fn: A function written in the numba subset of Python (numpy arrays, scalars, loops).

    Returns:
        The compiled function, with the same signature.
    """
    return cast("F", numba.njit(cache=True, nogil=True)(fn))
