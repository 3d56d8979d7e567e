"""The ``FeatureTable``: one row per segment, with provenance, position, features and label."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from legdet.errors import FeatureError

__all__ = ["LABEL_LEG", "LABEL_NOT_LEG", "LABEL_UNKNOWN", "FeatureTable"]

LABEL_LEG = 1
LABEL_NOT_LEG = 0
LABEL_UNKNOWN = -1

_ROW_FIELDS: dict[str, type[np.generic]] = {
    "source": np.str_,
    "recording": np.str_,
    "scan_index": np.int64,
    "segment_index": np.int64,
    "stamp": np.float64,
    "x": np.float64,
    "y": np.float64,
    "range": np.float64,
    "label": np.int8,
}


@dataclass(frozen=True)
class FeatureTable:
    """Features of many segments, one row each.

    Attributes:
        feature_set: Name of the feature set the columns come from.
        columns: Feature column names, in order.
        values: Feature values, shape (n_rows, n_columns), finite.
        source: Kind of source of each row (``sim``, ``bag``, ``file``).
        recording: Recording (file or scenario) of each row.
        scan_index: Index of the scan in its recording.
        segment_index: Index of the segment in its scan.
        stamp: Scan time (s).
        x: Segment centroid x in the laser frame (m).
        y: Segment centroid y (m).
        range: Distance of the centroid from the sensor (m).
        label: 1 leg, 0 not a leg, -1 unknown.
        metadata: Provenance of the whole table (legdet version, config, seed), as strings.
    """

    feature_set: str
    columns: tuple[str, ...]
    values: NDArray[np.float64]
    source: NDArray[np.str_]
    recording: NDArray[np.str_]
    scan_index: NDArray[np.int64]
    segment_index: NDArray[np.int64]
    stamp: NDArray[np.float64]
    x: NDArray[np.float64]
    y: NDArray[np.float64]
    range: NDArray[np.float64]
    label: NDArray[np.int8]
    metadata: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        values = np.array(self.values, dtype=np.float64)
        if values.ndim != 2 or values.shape[1] != len(self.columns):
            msg = (
                f"feature table: values must have shape (n_rows, {len(self.columns)}) for columns "
                f"{self.columns}, got {values.shape}"
            )
            raise FeatureError(msg)
        n = values.shape[0]
        values.flags.writeable = False
        object.__setattr__(self, "values", values)
        object.__setattr__(self, "columns", tuple(self.columns))
        raw_label = np.asarray(self.label).reshape(-1)
        bad = ~np.isin(raw_label, (LABEL_UNKNOWN, LABEL_NOT_LEG, LABEL_LEG))
        if bad.any():
            msg = (
                f"feature table: label {raw_label[bad][0]} in row {np.argmax(bad)}; "
                "expected -1, 0 or 1"
            )
            raise FeatureError(msg)
        for name, dtype in _ROW_FIELDS.items():
            column = np.array(getattr(self, name), dtype=dtype).reshape(-1)
            if column.size != n:
                msg = f"feature table: {name} has {column.size} rows, values has {n}"
                raise FeatureError(msg)
            column.flags.writeable = False
            object.__setattr__(self, name, column)
        if not np.isfinite(values).all():
            row, col = np.argwhere(~np.isfinite(values))[0]
            msg = f"feature table: non-finite {self.columns[col]}={values[row, col]} in row {row}"
            raise FeatureError(msg)

    @property
    def n_rows(self) -> int:
        """Number of rows (segments)."""
        return int(self.values.shape[0])

    def with_labels(self, label: NDArray[np.int8]) -> FeatureTable:
        """Return a copy with new labels (1 leg, 0 not a leg, -1 unknown), one per row."""
        return replace(self, label=label)

    def select(self, mask: NDArray[np.bool_]) -> FeatureTable:
        """Return the rows where ``mask`` is True."""
        fields: dict[str, Any] = {name: getattr(self, name)[mask] for name in _ROW_FIELDS}
        return replace(self, values=self.values[mask], **fields)

    @classmethod
    def concatenate(cls, tables: list[FeatureTable]) -> FeatureTable:
        """Stack tables of the same feature set and columns.

        Args:
            tables: At least one table.

        Returns:
            One table; its metadata is the first table's.

        Raises:
            FeatureError: If the list is empty or the columns differ.
        """
        if not tables:
            msg = "feature table: nothing to concatenate"
            raise FeatureError(msg)
        first = tables[0]
        for t in tables[1:]:
            if t.columns != first.columns:
                msg = f"feature table: columns {t.columns} differ from {first.columns}"
                raise FeatureError(msg)
        fields: dict[str, Any] = {
            name: np.concatenate([getattr(t, name) for t in tables]) for name in _ROW_FIELDS
        }
        return replace(first, values=np.concatenate([t.values for t in tables]), **fields)
