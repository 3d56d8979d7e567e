from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray

from legdet.errors import FeatureError
from legdet.features.table import FeatureTable
from legdet.learn.datasets import (
    Split,
    balance,
    class_counts,
    grouped_split,
    honest_protocol,
    labelled,
    natural_test,
    paper_protocol,
    stratified_split,
    xy,
)


def make_table(
    label: Sequence[int] | NDArray[np.int8],
    recording: Sequence[str] | None = None,
    scan_index: Sequence[int] | NDArray[np.int64] | None = None,
) -> FeatureTable:
    """A table whose first column is the row id, so rows can be followed through selections."""
    label = np.asarray(label, np.int8)
    n = label.size
    rec = np.asarray(["rec"] * n if recording is None else recording)
    scans = np.arange(n) if scan_index is None else np.asarray(scan_index)
    return FeatureTable(
        feature_set="test",
        columns=("row_id", "width"),
        values=np.column_stack([np.arange(n, dtype=np.float64), np.linspace(0.1, 0.3, n)]),
        source=np.full(n, "file"),
        recording=rec,
        scan_index=scans,
        segment_index=np.zeros(n, np.int64),
        stamp=np.asarray(scans, np.float64) * 0.1,
        x=np.ones(n),
        y=np.zeros(n),
        range=np.ones(n),
        label=label,
    )


def ids(table: FeatureTable) -> NDArray[np.int64]:
    return table.values[:, 0].astype(np.int64)


def imbalanced(n_legs: int = 100, n_not_legs: int = 300, n_unknown: int = 50) -> FeatureTable:
    label = np.array([1] * n_legs + [0] * n_not_legs + [-1] * n_unknown, np.int8)
    return make_table(np.random.default_rng(3).permutation(label))


def per_recording_table(spec: dict[str, tuple[int, int]]) -> FeatureTable:
    """A table with, for each recording, (legs, not legs) rows over consecutive scans."""
    label: list[int] = []
    recording: list[str] = []
    for name, (n_legs, n_not_legs) in spec.items():
        label += [1] * n_legs + [0] * n_not_legs
        recording += [name] * (n_legs + n_not_legs)
    scan_index = np.concatenate([np.arange(a + b) for a, b in spec.values()])
    return make_table(label, recording, scan_index)


# --- labelled, class counts ------------------------------------------------------------------


def test_labelled_drops_unknown_rows_in_order() -> None:
    table = make_table([1, -1, 0, -1, 1])
    rows = labelled(table)
    assert ids(rows).tolist() == [0, 2, 4]
    assert rows.label.tolist() == [1, 0, 1]


def test_class_counts() -> None:
    assert class_counts(make_table([1, -1, 0, 0, 1, 0])) == {
        "legs": 2,
        "not_legs": 3,
        "unknown": 1,
    }


# --- balance ---------------------------------------------------------------------------------


def test_balance_exact_counts_keeps_every_minority_row_and_order() -> None:
    table = imbalanced()
    out = balance(table, seed=1)
    assert class_counts(out) == {"legs": 100, "not_legs": 100, "unknown": 0}
    kept = ids(out)
    assert (np.diff(kept) > 0).all()
    assert set(np.flatnonzero(table.label == 1)) <= set(kept.tolist())


def test_balance_undersamples_legs_when_they_are_the_larger_class() -> None:
    out = balance(imbalanced(n_legs=40, n_not_legs=10), seed=0)
    assert class_counts(out) == {"legs": 10, "not_legs": 10, "unknown": 0}


def test_balance_is_deterministic_per_seed() -> None:
    table = imbalanced()
    a, b, c = balance(table, seed=5), balance(table, seed=5), balance(table, seed=6)
    np.testing.assert_array_equal(ids(a), ids(b))
    assert not np.array_equal(ids(a), ids(c))


@settings(max_examples=50, deadline=None)
@given(st.lists(st.sampled_from([-1, 0, 1]), min_size=2, max_size=60), st.integers(0, 2**32 - 1))
def test_balance_always_gives_equal_classes(labels: list[int], seed: int) -> None:
    table = make_table(labels)
    n_legs, n_not = labels.count(1), labels.count(0)
    if not (n_legs and n_not):
        with pytest.raises(FeatureError, match="both classes are needed"):
            balance(table, seed)
        return
    counts = class_counts(balance(table, seed))
    assert counts == {"legs": min(n_legs, n_not), "not_legs": min(n_legs, n_not), "unknown": 0}


@pytest.mark.parametrize(
    ("labels", "missing"), [([0, 0, -1], "legs"), ([1, 1], "not_legs"), ([-1, -1], "legs")]
)
def test_balance_needs_both_classes(labels: list[int], missing: str) -> None:
    with pytest.raises(FeatureError, match=rf"balance: no rows of class {missing} .*"):
        balance(make_table(labels), seed=0)


# --- stratified split ------------------------------------------------------------------------


def test_stratified_split_proportions_and_disjoint_sides() -> None:
    table = imbalanced()
    split = stratified_split(table, test_size=0.25, seed=0)
    assert split.kind == "stratified"
    assert split.test_groups == ()
    assert not split.is_balanced
    assert class_counts(split.test) == {"legs": 25, "not_legs": 75, "unknown": 0}
    assert class_counts(split.train) == {"legs": 75, "not_legs": 225, "unknown": 0}
    train, test = ids(split.train), ids(split.test)
    assert not set(train.tolist()) & set(test.tolist())
    np.testing.assert_array_equal(np.sort(np.concatenate([train, test])), ids(labelled(table)))
    assert (np.diff(train) > 0).all()
    assert (np.diff(test) > 0).all()


def test_stratified_split_is_deterministic_per_seed() -> None:
    table = imbalanced()
    a, b = stratified_split(table, seed=3), stratified_split(table, seed=3)
    c = stratified_split(table, seed=4)
    np.testing.assert_array_equal(ids(a.test), ids(b.test))
    assert not np.array_equal(ids(a.test), ids(c.test))


@pytest.mark.parametrize("test_size", [0.0, 1.0, -0.1, 1.5])
def test_stratified_split_rejects_bad_test_size(test_size: float) -> None:
    with pytest.raises(FeatureError, match=rf"test_size {test_size}; expected a share"):
        stratified_split(imbalanced(), test_size=test_size)


def test_stratified_split_too_few_rows() -> None:
    with pytest.raises(FeatureError, match=r"stratified split: cannot split 5 rows \(legs=1"):
        stratified_split(make_table([1, 0, 0, 0, 0]))


def test_stratified_split_needs_both_classes() -> None:
    with pytest.raises(FeatureError, match="stratified split: no rows of class legs"):
        stratified_split(make_table([0] * 10))


# --- grouped split ---------------------------------------------------------------------------


SPEC = {f"run{k}": (10 + 3 * k, 40 + 7 * k) for k in range(8)}


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_grouped_split_never_shares_a_recording_and_keeps_both_classes(seed: int) -> None:
    table = per_recording_table(SPEC)
    split = grouped_split(table, test_size=0.25, seed=seed)
    assert split.kind == "grouped"
    train_recs = set(split.train.recording.tolist())
    test_recs = set(split.test.recording.tolist())
    assert not train_recs & test_recs
    assert train_recs | test_recs == set(SPEC)
    assert split.test_groups == tuple(sorted(test_recs))
    for side in (split.train, split.test):
        counts = class_counts(side)
        assert counts["legs"] > 0
        assert counts["not_legs"] > 0
    share = split.test.n_rows / table.n_rows
    assert 0.15 < share < 0.35


def test_grouped_split_is_deterministic_per_seed() -> None:
    table = per_recording_table(SPEC)
    a, b = grouped_split(table, seed=7), grouped_split(table, seed=7)
    assert a.test_groups == b.test_groups
    np.testing.assert_array_equal(ids(a.test), ids(b.test))


def test_grouped_split_of_single_class_recordings() -> None:
    # as in leg_tracker: recordings of legs only and recordings of not-legs only
    spec = {"pos1": (30, 0), "pos2": (25, 0), "pos3": (35, 0), "pos4": (30, 0)}
    spec |= {"neg1": (0, 200), "neg2": (0, 220), "neg3": (0, 180), "neg4": (0, 210)}
    split = grouped_split(per_recording_table(spec), test_size=0.25, seed=0)
    test_recs = set(split.test_groups)
    assert any(r.startswith("pos") for r in test_recs)
    assert any(r.startswith("neg") for r in test_recs)
    assert not set(split.train.recording.tolist()) & test_recs
    legs_share = class_counts(split.test)["legs"] / 120
    not_legs_share = class_counts(split.test)["not_legs"] / 810
    assert abs(legs_share - 0.25) < 0.05
    assert abs(not_legs_share - 0.25) < 0.05


def test_grouped_split_of_one_recording_uses_blocks_of_scans() -> None:
    rng = np.random.default_rng(0)
    n_scans = 100
    scan_index = np.repeat(np.arange(n_scans), 4)
    label = rng.choice([0, 0, 1], size=scan_index.size)
    split = grouped_split(make_table(label, scan_index=scan_index), seed=0)
    assert all(g.startswith("rec#") for g in split.test_groups)
    blocks_test = set((split.test.scan_index // (n_scans // 8)).tolist())
    blocks_train = set((split.train.scan_index // (n_scans // 8)).tolist())
    assert not blocks_test & blocks_train
    assert len(blocks_test | blocks_train) >= 8
    assert not set(split.test.scan_index.tolist()) & set(split.train.scan_index.tolist())


def test_grouped_split_by_scan_block_across_recordings() -> None:
    table = per_recording_table({"a": (40, 60), "b": (50, 50)})
    split = grouped_split(table, seed=1, group_by="scan_block")
    assert len(split.test_groups) >= 1
    assert all("#" in g for g in split.test_groups)
    for side in (split.train, split.test):
        assert class_counts(side)["legs"] > 0
        assert class_counts(side)["not_legs"] > 0


def test_grouped_split_impossible() -> None:
    table = per_recording_table({"legs_only": (20, 0), "not_legs_only": (0, 30)})
    with pytest.raises(
        FeatureError,
        match=r"no choice of test groups among 2 groups \(recording\).*groups with legs: legs_only",
    ):
        grouped_split(table)


def test_grouped_split_rejects_bad_group_by() -> None:
    with pytest.raises(FeatureError, match="group_by 'scan'; expected 'recording'"):
        grouped_split(per_recording_table(SPEC), group_by="scan")  # type: ignore[arg-type]


# --- natural test and the protocols ----------------------------------------------------------


def test_natural_test_keeps_the_class_ratio() -> None:
    table = imbalanced(n_legs=60, n_not_legs=540, n_unknown=10)
    natural = natural_test(stratified_split(table, test_size=0.25, seed=0))
    counts = class_counts(natural)
    assert counts == {"legs": 15, "not_legs": 135, "unknown": 0}


def test_natural_test_of_a_balanced_split_raises() -> None:
    with pytest.raises(FeatureError, match="was balanced, so its test side is undersampled"):
        natural_test(paper_protocol(imbalanced(), seed=0))


def test_paper_protocol_balances_then_splits() -> None:
    split = paper_protocol(imbalanced(), seed=0)
    assert split.is_balanced
    assert split.kind == "stratified"
    assert class_counts(split.test) == {"legs": 25, "not_legs": 25, "unknown": 0}
    assert class_counts(split.train) == {"legs": 75, "not_legs": 75, "unknown": 0}


@pytest.mark.parametrize("grouped", [False, True])
def test_honest_protocol_splits_then_balances(grouped: bool) -> None:
    table = per_recording_table(SPEC)
    split, natural = honest_protocol(table, seed=0, grouped=grouped)
    assert split.is_balanced
    assert split.kind == ("grouped" if grouped else "stratified")
    for side in (split.train, split.test):
        counts = class_counts(side)
        assert counts["legs"] == counts["not_legs"] > 0
    assert set(ids(split.test).tolist()) <= set(ids(natural).tolist())
    assert not set(ids(split.train).tolist()) & set(ids(natural).tolist())
    n = class_counts(natural)
    assert n["not_legs"] > n["legs"]
    if grouped:
        assert not set(split.train.recording.tolist()) & set(natural.recording.tolist())
        assert split.test_groups == tuple(sorted(set(natural.recording.tolist())))


# --- xy and Split ----------------------------------------------------------------------------


def test_xy_gives_float32_and_int8() -> None:
    table = make_table([1, 0, 0])
    X, y = xy(table)
    assert X.dtype == np.float32
    assert X.shape == (3, 2)
    assert y.dtype == np.int8
    assert y.tolist() == [1, 0, 0]
    assert X.flags.writeable
    assert y.flags.writeable


def test_xy_rejects_unknown_rows() -> None:
    with pytest.raises(FeatureError, match=r"xy: 1 of 3 rows have the unknown label"):
        xy(make_table([1, -1, 0]))


def test_xy_rejects_values_beyond_float32() -> None:
    table = make_table([1, 0])
    big = FeatureTable(**{**table.__dict__, "values": np.array([[0.0, 1e300], [1.0, 0.2]])})
    with pytest.raises(FeatureError, match=r"xy: width=1e\+300 in row 0 does not fit float32"):
        xy(big)


def test_split_rejects_unknown_kind() -> None:
    table = make_table([1, 0])
    with pytest.raises(FeatureError, match="split: kind 'random'"):
        Split(table, table, "random", 0)  # type: ignore[arg-type]
