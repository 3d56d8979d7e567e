"""Feature units and feature sets: named, ordered lists of small feature units.

A feature unit has a stable snake_case column name (renaming one breaks saved models), a one-line
definition, a unit, and the compiled kernel column that computes it for all segments at once (one
pass per kernel, however many of its columns a set uses). A feature set is an ordered tuple of
units; its order is the column order of every table and model.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from legdet.errors import FeatureError
from legdet.features.kernels import (
    CONTEXT_COLUMNS,
    CUTOUT_COLUMNS,
    DENSITY_COLUMNS,
    LEIGH_COLUMNS,
    SHAPE_COLUMNS,
    context_table,
    cutout_table,
    density_table,
    leigh_table,
    shape_table,
)
from legdet.jit import compiled
from legdet.segment.segments import Segments

__all__ = ["KERNELS", "Feature", "FeatureSet", "MeasureKernel"]


@compiled
def _all_finite(values: NDArray[np.float64]) -> bool:
    for v in values.flat:  # noqa: SIM110 - numba compiles loops, not all(generator)
        if not math.isfinite(v):
            return False
    return True


@dataclass(frozen=True)
class MeasureKernel:
    """A compiled pass over all segments that returns one column per measure."""

    name: str
    columns: tuple[str, ...]
    run: Callable[[Segments, NDArray[np.int64]], NDArray[np.float64]]
    """Compute the measures at the given column indices, in that order: (n_segments, k)."""


KERNELS: dict[str, MeasureKernel] = {
    kernel.name: kernel
    for kernel in (
        MeasureKernel("shape", SHAPE_COLUMNS, lambda s, c: shape_table(s.x, s.y, s.offsets, c)),
        MeasureKernel(
            "leigh",
            LEIGH_COLUMNS,
            lambda s, c: leigh_table(s.x, s.y, s.offsets, s.occluded_before, s.occluded_after, c),
        ),
        MeasureKernel(
            "density", DENSITY_COLUMNS, lambda s, c: density_table(s.x, s.y, s.beam, s.offsets, c)
        ),
        MeasureKernel(
            "context",
            CONTEXT_COLUMNS,
            lambda s, c: context_table(s.x, s.y, s.offsets, s.scan_index, c),
        ),
        MeasureKernel(
            "cutout",
            CUTOUT_COLUMNS,
            lambda s, c: cutout_table(s.x, s.y, s.offsets, s.scan_index, c),
        ),
    )
}
"""The measure kernels by name; a feature is one column of one of them."""


@dataclass(frozen=True)
class Feature:
    """One registered feature: a named column with its one-line definition and unit.

    Attributes:
        name: Stable snake_case column name (renaming it breaks saved models).
        unit: Unit of the values (``m``, ``m^2``, ``rad``, ``1`` for counts and flags).
        kernel: Name of the measure kernel that computes it (see :data:`KERNELS`).
        measure: Column of that kernel.
        definition: One-line definition, also shown by ``legdet features --list``.
    """

    name: str
    unit: str
    kernel: str
    measure: str
    definition: str

    def __post_init__(self) -> None:
        if self.kernel not in KERNELS:
            msg = f"feature {self.name!r}: no kernel {self.kernel!r}; kernels: {', '.join(KERNELS)}"
            raise FeatureError(msg)
        if self.measure not in KERNELS[self.kernel].columns:
            msg = f"feature {self.name!r}: kernel {self.kernel!r} has no measure {self.measure!r}"
            raise FeatureError(msg)


@dataclass(frozen=True)
class FeatureSet:
    """An ordered list of features: the columns of a table and of a model's input."""

    name: str
    version: int
    description: str
    features: tuple[Feature, ...]
    is_resolution_free: bool = False
    """Whether its values do not depend on the scanner's angular resolution."""

    @property
    def columns(self) -> tuple[str, ...]:
        """Column names, in order."""
        return tuple(f.name for f in self.features)

    @cached_property
    def _plan(self) -> tuple[tuple[MeasureKernel, NDArray[np.int64], NDArray[np.int64]], ...]:
        """For each kernel used: the kernel, the kernel columns to take, and where they go."""
        plan = []
        for name, kernel in KERNELS.items():
            picks = [
                (j, kernel.columns.index(f.measure))
                for j, f in enumerate(self.features)
                if f.kernel == name
            ]
            if picks:
                targets, sources = zip(*picks, strict=True)
                plan.append((kernel, np.array(sources, np.int64), np.array(targets, np.int64)))
        return tuple(plan)

    def compute(self, segments: Segments) -> NDArray[np.float64]:
        """Compute every feature of this set for every segment; each kernel runs once.

        Args:
            segments: Segments of one scan or a batch.

        Returns:
            Matrix of shape (n_segments, n_features), columns in :attr:`columns` order.

        Raises:
            FeatureError: If a value is not finite (a bug: every feature documents finite values).
        """
        plan = self._plan
        if len(plan) == 1:
            kernel, sources, _ = plan[0]  # one kernel: its targets are 0..n-1 in order
            out = kernel.run(segments, sources)
        else:
            out = np.empty((segments.n_segments, len(self.features)), np.float64)
            for kernel, sources, targets in plan:
                out[:, targets] = kernel.run(segments, sources)
        if not _all_finite(out):
            rows, cols = np.nonzero(~np.isfinite(out))
            msg = (
                f"feature set {self.name}: non-finite {self.columns[cols[0]]} in segment "
                f"{rows[0]} ({rows.size} values)"
            )
            raise FeatureError(msg)
        return out
