"""Feature tables on disk: a damaged file is a DataFileError naming it, whatever pyarrow raises."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from legdet.errors import DataFileError
from legdet.features.table import FeatureTable
from legdet.io.tables import read_feature_table, write_feature_table


def _table() -> FeatureTable:
    n = 6
    return FeatureTable(
        feature_set="paper",
        columns=("width",),
        values=np.linspace(0.0, 1.0, n)[:, None],
        metadata={},
        source=np.array(["file"] * n),
        recording=np.array(["r"] * n),
        scan_index=np.arange(n),
        segment_index=np.zeros(n, np.int64),
        stamp=np.zeros(n),
        x=np.zeros(n),
        y=np.zeros(n),
        range=np.ones(n),
        label=np.array([0, 1] * 3, np.int8),
    )


def test_round_trip(tmp_path: Path) -> None:
    path = tmp_path / "t.parquet"
    write_feature_table(_table(), path)
    assert read_feature_table(path).n_rows == 6


def test_flipped_bits_are_read_errors_naming_the_file(tmp_path: Path) -> None:
    path = tmp_path / "t.parquet"
    write_feature_table(_table(), path)
    data = path.read_bytes()
    refused: list[str] = []
    for offset in range(0, len(data), max(1, len(data) // 200)):
        flipped = bytearray(data)
        flipped[offset] ^= 0xFF
        path.write_bytes(bytes(flipped))
        try:
            read_feature_table(path)
        except DataFileError as err:
            refused.append(str(err))
    assert refused
    assert all(m.startswith(f"{path}: ") for m in refused), refused


def test_garbage_is_not_parquet(tmp_path: Path) -> None:
    path = tmp_path / "t.parquet"
    path.write_bytes(b"PAR1" + b"\0" * 40 + b"PAR1")
    with pytest.raises(DataFileError, match=r"t\.parquet: not a readable Parquet file"):
        read_feature_table(path)
