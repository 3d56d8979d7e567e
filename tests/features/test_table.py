from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from legdet.errors import FeatureError
from legdet.features.table import LABEL_LEG, LABEL_NOT_LEG, LABEL_UNKNOWN, FeatureTable

COLUMNS = ("a", "b")


def _table(n: int = 3, **overrides: Any) -> FeatureTable:
    fields: dict[str, Any] = {
        "feature_set": "test",
        "columns": COLUMNS,
        "values": np.arange(2.0 * n).reshape(n, 2),
        "source": ["sim"] * n,
        "recording": ["room"] * n,
        "scan_index": np.arange(n) // 2,
        "segment_index": np.arange(n) % 2,
        "stamp": np.arange(n) * 0.1,
        "x": np.ones(n),
        "y": np.zeros(n),
        "range": np.ones(n),
        "label": np.full(n, LABEL_UNKNOWN),
        "metadata": {"seed": "3"},
    }
    fields.update(overrides)
    return FeatureTable(**fields)


def test_valid_table() -> None:
    table = _table(4)
    assert table.n_rows == 4
    assert table.values.shape == (4, 2)
    assert table.label.dtype == np.int8
    assert table.scan_index.dtype == np.int64
    assert table.source.tolist() == ["sim"] * 4
    assert not table.values.flags.writeable
    assert not table.label.flags.writeable
    assert (LABEL_LEG, LABEL_NOT_LEG, LABEL_UNKNOWN) == (1, 0, -1)


def test_empty_table() -> None:
    table = _table(0)
    assert table.n_rows == 0
    assert table.values.shape == (0, 2)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_values_are_rejected(bad: float) -> None:
    values = np.ones((3, 2))
    values[2, 1] = bad
    with pytest.raises(FeatureError, match=rf"non-finite b={bad} in row 2"):
        _table(values=values)


@pytest.mark.parametrize("bad", [2, -2, 5])
def test_bad_labels_are_rejected(bad: int) -> None:
    with pytest.raises(FeatureError, match=rf"label {bad} in row 1; expected -1, 0 or 1"):
        _table(label=[1, bad, 0])


def test_labels_out_of_the_int8_range_are_rejected_not_wrapped() -> None:
    # 257 would wrap to 1 (leg) in int8.
    with pytest.raises(FeatureError, match="label 257 in row 1"):
        _table(label=np.array([0, 257, 1], np.int64))


@pytest.mark.parametrize(
    "field",
    ["source", "recording", "scan_index", "segment_index", "stamp", "x", "y", "range", "label"],
)
def test_row_count_mismatch_is_rejected(field: str) -> None:
    overrides: dict[str, Any] = {field: np.zeros(2)}
    with pytest.raises(FeatureError, match=f"feature table: {field} has 2 rows, values has 3"):
        _table(**overrides)


def test_values_with_another_column_count_are_rejected() -> None:
    # Six values in 2 rows of 3 columns, for a table declaring 2 columns and 3 rows.
    with pytest.raises(FeatureError, match="column"):
        _table(values=np.arange(6.0).reshape(2, 3))


def test_values_that_do_not_fill_the_columns_are_rejected() -> None:
    with pytest.raises(FeatureError, match="column"):
        _table(values=np.arange(9.0).reshape(3, 3))


def test_select_keeps_matching_rows() -> None:
    table = _table(4, label=[1, 0, -1, 1])
    picked = table.select(np.array([True, False, False, True]))
    assert picked.n_rows == 2
    np.testing.assert_array_equal(picked.values, table.values[[0, 3]])
    np.testing.assert_array_equal(picked.label, [1, 1])
    np.testing.assert_array_equal(picked.scan_index, [0, 1])
    np.testing.assert_array_equal(picked.segment_index, [0, 1])
    np.testing.assert_array_equal(picked.stamp, table.stamp[[0, 3]])
    assert picked.columns == COLUMNS
    assert picked.metadata == {"seed": "3"}


def test_with_labels_replaces_labels_and_validates() -> None:
    table = _table(3)
    labelled = table.with_labels(np.array([1, 0, 1], np.int8))
    np.testing.assert_array_equal(labelled.label, [1, 0, 1])
    np.testing.assert_array_equal(table.label, [-1, -1, -1])
    np.testing.assert_array_equal(labelled.values, table.values)
    with pytest.raises(FeatureError, match="label 3"):
        table.with_labels(np.array([1, 3, 0], np.int8))
    with pytest.raises(FeatureError, match="label has 2 rows"):
        table.with_labels(np.array([1, 0], np.int8))


def test_concatenate_stacks_rows() -> None:
    first, second = _table(2), _table(3, metadata={"seed": "4"}, source=["bag"] * 3)
    joined = FeatureTable.concatenate([first, second])
    assert joined.n_rows == 5
    np.testing.assert_array_equal(joined.values, np.vstack([first.values, second.values]))
    assert joined.source.tolist() == ["sim", "sim", "bag", "bag", "bag"]
    np.testing.assert_array_equal(joined.scan_index, [0, 0, 0, 0, 1])
    assert joined.metadata == {"seed": "3"}


def test_concatenate_nothing_is_rejected() -> None:
    with pytest.raises(FeatureError, match="nothing to concatenate"):
        FeatureTable.concatenate([])


def test_concatenate_different_columns_is_rejected() -> None:
    other = _table(2, columns=("a", "c"))
    with pytest.raises(FeatureError, match=r"columns \('a', 'c'\) differ from \('a', 'b'\)"):
        FeatureTable.concatenate([_table(2), other])
