"""Feature tables on disk: Parquet with a declared schema and provenance in its metadata.

Layout: the row fields of :class:`~legdet.features.table.FeatureTable` (``source``, ``recording``,
``scan_index``, ``segment_index``, ``stamp``, ``x``, ``y``, ``range``, ``label``) followed by the
feature columns in the feature set's order (float64). The schema metadata holds ``legdet.columns``
(the ordered feature columns, JSON), ``legdet.feature_set`` and the table's own metadata under
``legdet.meta`` (JSON).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from legdet.errors import DataFileError, FeatureError, LegdetError, one_line
from legdet.features.table import FeatureTable
from legdet.io.atomic import atomic_write

__all__ = ["read_feature_table", "read_feature_tables", "write_feature_table"]

_ROW_TYPES = {
    "source": pa.string(),
    "recording": pa.string(),
    "scan_index": pa.int64(),
    "segment_index": pa.int64(),
    "stamp": pa.float64(),
    "x": pa.float64(),
    "y": pa.float64(),
    "range": pa.float64(),
    "label": pa.int8(),
}


def _schema(table: FeatureTable) -> pa.Schema:
    fields = [pa.field(name, kind, nullable=False) for name, kind in _ROW_TYPES.items()]
    fields += [pa.field(c, pa.float64(), nullable=False) for c in table.columns]
    return pa.schema(
        fields,
        metadata={
            "legdet.feature_set": table.feature_set,
            "legdet.columns": json.dumps(list(table.columns)),
            "legdet.meta": json.dumps(table.metadata),
        },
    )


def write_feature_table(table: FeatureTable, path: Path) -> None:
    """Write a feature table to a Parquet file, atomically (never a half-written file).

    Args:
        table: The table.
        path: Output file (``.parquet``).
    """
    arrays = [pa.array(getattr(table, name), type=kind) for name, kind in _ROW_TYPES.items()]
    arrays += [pa.array(table.values[:, j]) for j in range(len(table.columns))]
    arrow = pa.Table.from_arrays(arrays, schema=_schema(table))
    with atomic_write(Path(path)) as tmp, tmp.open("wb") as stream:
        pq.write_table(arrow, stream)  # a file object: pyarrow takes only UTF-8 path names


def read_feature_table(path: Path) -> FeatureTable:
    """Read a feature table written by :func:`write_feature_table`.

    Args:
        path: The Parquet file.

    Returns:
        The table.

    Raises:
        DataFileError: If the file is missing, not Parquet, or lacks legdet's columns or metadata;
            the message names the file and the column.
    """
    path = Path(path)
    if not path.is_file():
        msg = f"{path}: no such feature table file"
        raise DataFileError(msg)
    try:
        with path.open("rb") as stream:  # a file object: pyarrow takes only UTF-8 path names
            arrow = pq.read_table(stream)
        return _from_arrow(path, arrow)
    except LegdetError:
        raise
    except Exception as err:  # pyarrow on a corrupt file: ArrowException, OSError, MemoryError...
        msg = f"{path}: not a readable Parquet file: {one_line(str(err)) or type(err).__name__}"
        raise DataFileError(msg) from err


def _from_arrow(path: Path, arrow: pa.Table) -> FeatureTable:
    """Check an Arrow table read from ``path`` and make the feature table of it."""
    meta = arrow.schema.metadata or {}
    try:
        columns = tuple(json.loads(meta[b"legdet.columns"]))
        name = meta[b"legdet.feature_set"].decode()
        extra = json.loads(meta.get(b"legdet.meta", b"{}"))
    except (KeyError, ValueError) as err:
        msg = f"{path}: not a legdet feature table (schema metadata legdet.columns missing or bad)"
        raise DataFileError(msg) from err
    for column in (*_ROW_TYPES, *columns):
        if column not in arrow.column_names:
            msg = f"{path}: column {column!r} is missing"
            raise DataFileError(msg)
        if arrow.column(column).null_count:
            msg = f"{path}: column {column!r} has {arrow.column(column).null_count} null values"
            raise DataFileError(msg)
    rows = {name: arrow.column(name).to_numpy() for name in _ROW_TYPES}
    try:
        values = (
            np.column_stack([arrow.column(c).to_numpy().astype(np.float64) for c in columns])
            if columns
            else np.zeros((arrow.num_rows, 0))
        )
        return FeatureTable(
            feature_set=name,
            columns=columns,
            values=values,
            metadata={str(k): str(v) for k, v in extra.items()},
            **rows,
        )
    except (FeatureError, ValueError, TypeError) as err:
        msg = f"{path}: {err}"
        raise DataFileError(msg) from err


def read_feature_tables(paths: Sequence[Path]) -> FeatureTable:
    """Read several feature tables (positives and negatives, say) as one, rows in path order.

    Args:
        paths: Parquet files written by :func:`write_feature_table`, at least one.

    Returns:
        The rows of all of them; the metadata is the first table's.

    Raises:
        DataFileError: If there is no path, a file cannot be read, or a table has another feature
            set or other columns than the first; the message names both files.
    """
    if not paths:
        msg = "no feature table given; expected at least one .parquet file"
        raise DataFileError(msg)
    first_path = Path(paths[0])
    tables = [read_feature_table(first_path)]
    first = tables[0]
    for path in paths[1:]:
        table = read_feature_table(Path(path))
        if (table.feature_set, table.columns) != (first.feature_set, first.columns):
            msg = (
                f"{path}: feature set {table.feature_set!r} with columns "
                f"{', '.join(table.columns)}; {first_path} has {first.feature_set!r} with columns "
                f"{', '.join(first.columns)}; tables to train on together need the same ones"
            )
            raise DataFileError(msg)
        tables.append(table)
    return FeatureTable.concatenate(tables)
