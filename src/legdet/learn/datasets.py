"""Datasets for learning: labelled rows, class balance and train/test splits of a FeatureTable.

Two evaluation protocols are provided.

* **The paper's protocol** (:func:`paper_protocol`): balance the whole labelled set by random
  undersampling of the larger class, then split it 75/25, stratified by label. Train and test are
  both balanced, and neighbouring scans of one recording (nearly identical segments) land on both
  sides, so the test score is optimistic. It is kept to reproduce the paper's numbers.
* **legdet's honest protocol** (:func:`honest_protocol`): split first, stratified or grouped (no
  recording on both sides), then balance the training side only. The model is scored on the test
  side balanced (comparable with the paper) and on the *natural* test side, with the class ratio
  that a detector meets (:func:`natural_test`).

Every function is pure and deterministic: randomness comes only from the ``seed`` argument. Rows
with an unknown label (-1) are never used for learning: the balance and split functions leave them
out.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from sklearn.model_selection import train_test_split

from legdet.errors import FeatureError
from legdet.features.table import LABEL_LEG, LABEL_NOT_LEG, LABEL_UNKNOWN, FeatureTable

__all__ = [
    "PAPER_TEST_SIZE",
    "Split",
    "balance",
    "class_counts",
    "grouped_split",
    "honest_protocol",
    "labelled",
    "natural_test",
    "paper_protocol",
    "stratified_split",
    "xy",
]

PAPER_TEST_SIZE = 0.25
"""Share of the rows in the test side in the paper (a 75/25 split)."""

MIN_BLOCK_GROUPS = 8
"""Fewest groups that a recording is cut into when splitting by blocks of scans."""

_GROUP_TRIES = 200
"""Random orders of the groups tried by :func:`grouped_split`."""

SplitKind = Literal["stratified", "grouped"]
GroupBy = Literal["recording", "scan_block"]


@dataclass(frozen=True)
class Split:
    """A train/test split of labelled rows.

    Attributes:
        train: Training rows.
        test: Test rows.
        kind: ``stratified`` (rows drawn per class) or ``grouped`` (whole groups on one side).
        seed: Seed that made the split.
        test_groups: Groups on the test side, sorted (grouped splits; empty for stratified).
        is_balanced: Whether both sides were undersampled to equal classes, so that the test side
            is no longer the natural one.
    """

    train: FeatureTable
    test: FeatureTable
    kind: SplitKind
    seed: int
    test_groups: tuple[str, ...] = ()
    is_balanced: bool = False

    def __post_init__(self) -> None:
        if self.kind not in ("stratified", "grouped"):
            msg = f"split: kind {self.kind!r}; expected 'stratified' or 'grouped'"
            raise FeatureError(msg)
        object.__setattr__(self, "test_groups", tuple(self.test_groups))


def labelled(table: FeatureTable) -> FeatureTable:
    """Return the rows labelled leg (1) or not a leg (0), leaving out the unknown ones (-1).

    Args:
        table: Any feature table.

    Returns:
        The labelled rows, in their order.
    """
    return table.select(table.label != LABEL_UNKNOWN)


def class_counts(table: FeatureTable) -> dict[str, int]:
    """Count the rows of each label.

    Args:
        table: Any feature table.

    Returns:
        ``{"legs": ..., "not_legs": ..., "unknown": ...}``.
    """
    return {
        "legs": int(np.count_nonzero(table.label == LABEL_LEG)),
        "not_legs": int(np.count_nonzero(table.label == LABEL_NOT_LEG)),
        "unknown": int(np.count_nonzero(table.label == LABEL_UNKNOWN)),
    }


def _require_both_classes(table: FeatureTable, what: str) -> None:
    """Raise unless ``table`` has rows of both classes.

    Raises:
        FeatureError: Naming the missing class and the counts.
    """
    counts = class_counts(table)
    for name, label in (("legs", LABEL_LEG), ("not_legs", LABEL_NOT_LEG)):
        if counts[name] == 0:
            msg = (
                f"{what}: no rows of class {name} (label {label}) among {table.n_rows} rows "
                f"(legs={counts['legs']}, not_legs={counts['not_legs']}, "
                f"unknown={counts['unknown']}); both classes are needed"
            )
            raise FeatureError(msg)


def balance(table: FeatureTable, seed: int) -> FeatureTable:
    """Undersample the larger class at random to the size of the smaller one.

    Unknown rows (-1) are left out. The rows kept stay in their original order.

    Args:
        table: Feature table with rows of both classes.
        seed: Seed of ``np.random.default_rng``, which draws the rows kept.

    Returns:
        The balanced table: as many legs as non-legs.

    Raises:
        FeatureError: If a class has no rows.
    """
    _require_both_classes(table, "balance")
    legs = np.flatnonzero(table.label == LABEL_LEG)
    not_legs = np.flatnonzero(table.label == LABEL_NOT_LEG)
    small, large = (legs, not_legs) if legs.size <= not_legs.size else (not_legs, legs)
    rng = np.random.default_rng(seed)
    kept = rng.choice(large, size=small.size, replace=False)
    mask = np.zeros(table.n_rows, bool)
    mask[small] = True
    mask[kept] = True
    return table.select(mask)


def _check_test_size(test_size: float, what: str) -> None:
    if not 0.0 < test_size < 1.0:
        msg = f"{what}: test_size {test_size}; expected a share strictly between 0 and 1"
        raise FeatureError(msg)


def stratified_split(table: FeatureTable, test_size: float = 0.25, seed: int = 0) -> Split:
    """Split the labelled rows at random, keeping the class ratio on both sides.

    Uses ``sklearn.model_selection.train_test_split`` with ``stratify`` on the labels. Unknown rows
    (-1) are left out. Both sides keep the original row order.

    Args:
        table: Feature table with rows of both classes.
        test_size: Share of the labelled rows in the test side, in (0, 1).
        seed: ``random_state`` of the split.

    Returns:
        The split (``kind="stratified"``, no test groups).

    Raises:
        FeatureError: If ``test_size`` is not in (0, 1), a class has no rows, or there are too few
            rows to put each class on both sides.
    """
    _check_test_size(test_size, "stratified split")
    rows = labelled(table)
    _require_both_classes(rows, "stratified split")
    try:
        _, test_index = train_test_split(
            np.arange(rows.n_rows), test_size=test_size, stratify=rows.label, random_state=seed
        )
    except ValueError as err:
        counts = class_counts(rows)
        msg = (
            f"stratified split: cannot split {rows.n_rows} rows (legs={counts['legs']}, "
            f"not_legs={counts['not_legs']}) with test_size={test_size}: {err}"
        )
        raise FeatureError(msg) from err
    is_test = np.zeros(rows.n_rows, bool)
    is_test[test_index] = True
    train, test = rows.select(~is_test), rows.select(is_test)
    return Split(train=train, test=test, kind="stratified", seed=seed)


def _scan_blocks(table: FeatureTable) -> NDArray[np.str_]:
    """Name each row's group of contiguous scans: ``recording#block``.

    Each recording is cut into blocks of ``max(1, span // MIN_BLOCK_GROUPS)`` scans, where span is
    the number of scans from its first to its last row, so a recording spanning at least
    ``MIN_BLOCK_GROUPS`` scans gives at least that many blocks.
    """
    block_index = np.zeros(table.n_rows, np.int64)
    for recording in np.unique(table.recording):
        rows = table.recording == recording
        scans = table.scan_index[rows]
        first = int(scans.min())
        span = int(scans.max()) - first + 1
        block_index[rows] = (scans - first) // max(1, span // MIN_BLOCK_GROUPS)
    return np.char.add(np.char.add(table.recording, "#"), block_index.astype(np.str_))


def _groups(table: FeatureTable, group_by: GroupBy) -> NDArray[np.str_]:
    """Name the group of each row (see :func:`grouped_split`)."""
    if group_by == "recording":
        if np.unique(table.recording).size >= 2:
            return table.recording
        return _scan_blocks(table)
    if group_by == "scan_block":
        return _scan_blocks(table)
    msg = f"grouped split: group_by {group_by!r}; expected 'recording' or 'scan_block'"
    raise FeatureError(msg)


def _choose_test_groups(
    inverse: NDArray[np.int64],
    label: NDArray[np.int8],
    n_groups: int,
    test_size: float,
    seed: int,
) -> NDArray[np.int64] | None:
    """Choose the group ids of the test side, or None when no choice keeps both classes apart.

    Tries ``_GROUP_TRIES`` random orders of the groups (one generator seeded with ``seed``); in
    each, every prefix is a candidate test side. Among the candidates that leave both classes on
    both sides, the one whose share of the legs and share of the not-legs are both closest to
    ``test_size`` (smallest larger error) wins; the earliest wins a tie.
    """
    if n_groups < 2:
        return None
    legs = np.bincount(inverse, weights=label == LABEL_LEG, minlength=n_groups)
    not_legs = np.bincount(inverse, weights=label == LABEL_NOT_LEG, minlength=n_groups)
    rng = np.random.default_rng(seed)
    best: NDArray[np.int64] | None = None
    best_error = np.inf
    for _ in range(_GROUP_TRIES):
        order = rng.permutation(n_groups)
        leg_share = np.cumsum(legs[order])[:-1] / legs.sum()
        not_leg_share = np.cumsum(not_legs[order])[:-1] / not_legs.sum()
        is_valid = (leg_share > 0) & (leg_share < 1) & (not_leg_share > 0) & (not_leg_share < 1)
        error = np.maximum(np.abs(leg_share - test_size), np.abs(not_leg_share - test_size))
        error[~is_valid] = np.inf
        k = int(np.argmin(error))
        if error[k] < best_error:
            best_error = float(error[k])
            best = order[: k + 1]
    return best


def grouped_split(
    table: FeatureTable,
    test_size: float = 0.25,
    seed: int = 0,
    group_by: GroupBy = "recording",
) -> Split:
    """Split the labelled rows by whole groups, so that no group lands on both sides.

    Groups are, with ``group_by="recording"``, the recordings; a table of a single recording is
    grouped by blocks of contiguous scans instead, as with ``group_by="scan_block"``: each
    recording is cut into blocks of ``max(1, span // 8)`` scans (span: scans from its first to its
    last row), named ``recording#block``, which gives at least 8 groups per recording. Neighbouring
    blocks still share a boundary of similar scans; recordings do not.

    The test groups are chosen among 200 seeded random orders of the groups (every prefix of each
    is a candidate): among those that leave both classes in train and test, the one whose shares
    of the legs and of the not-legs are both closest to ``test_size`` (so is its share of the
    rows, which lies between them). Unknown rows (-1) are left out. Both sides keep the original
    row order.

    Args:
        table: Feature table with rows of both classes in at least two groups.
        test_size: Target share of the labelled rows in the test side, in (0, 1).
        seed: Seed of the generator that orders the groups.
        group_by: ``recording`` or ``scan_block``.

    Returns:
        The split (``kind="grouped"``, ``test_groups`` sorted).

    Raises:
        FeatureError: If ``test_size`` or ``group_by`` is invalid, a class has no rows, or no
            choice of groups puts both classes on both sides.
    """
    _check_test_size(test_size, "grouped split")
    rows = labelled(table)
    _require_both_classes(rows, "grouped split")
    groups = _groups(rows, group_by)
    names, inverse = np.unique(groups, return_inverse=True)
    chosen = _choose_test_groups(inverse, rows.label, names.size, test_size, seed)
    if chosen is None:
        with_legs = np.unique(groups[rows.label == LABEL_LEG]).tolist()
        with_not_legs = np.unique(groups[rows.label == LABEL_NOT_LEG]).tolist()
        msg = (
            f"grouped split: no choice of test groups among {names.size} groups ({group_by}) "
            f"puts both classes in train and test; groups with legs: {', '.join(with_legs)}; "
            f"groups with not-legs: {', '.join(with_not_legs)}"
        )
        raise FeatureError(msg)
    is_test = np.isin(inverse, chosen)
    train, test = rows.select(~is_test), rows.select(is_test)
    test_groups = tuple(sorted(str(name) for name in names[chosen]))
    return Split(train=train, test=test, kind="grouped", seed=seed, test_groups=test_groups)


def natural_test(split: Split) -> FeatureTable:
    """Return the test side of a split made before any balancing, with its natural class ratio.

    Args:
        split: A split from :func:`stratified_split` or :func:`grouped_split`.

    Returns:
        The test rows, as they are.

    Raises:
        FeatureError: If the split was balanced (the paper's protocol, or the split that
            :func:`honest_protocol` returns): its natural test side is gone.
    """
    if split.is_balanced:
        msg = (
            f"natural test: the {split.kind} split (seed {split.seed}) was balanced, so its test "
            "side is undersampled; take the natural test side of the split before balancing"
        )
        raise FeatureError(msg)
    return split.test


def paper_protocol(table: FeatureTable, seed: int, *, test_size: float = PAPER_TEST_SIZE) -> Split:
    """Make the paper's train/test sets: balance all labelled rows, then split them stratified.

    Args:
        table: Feature table with rows of both classes.
        seed: Seed of the undersampling and of the split.
        test_size: Share of the balanced rows in the test side (the paper: 0.25).

    Returns:
        The split, balanced on both sides (``is_balanced=True``).

    Raises:
        FeatureError: As :func:`balance` and :func:`stratified_split`.
    """
    split = stratified_split(balance(table, seed), test_size=test_size, seed=seed)
    return Split(split.train, split.test, split.kind, seed, is_balanced=True)


def honest_protocol(
    table: FeatureTable,
    seed: int,
    grouped: bool,
    *,
    test_size: float = PAPER_TEST_SIZE,
    group_by: GroupBy = "recording",
) -> tuple[Split, FeatureTable]:
    """Make legdet's train/test sets: split first, then balance each side on its own.

    Args:
        table: Feature table with rows of both classes.
        seed: Seed of the split and of the undersampling.
        grouped: Split by groups (:func:`grouped_split`) rather than stratified by row.
        test_size: Share of the labelled rows in the test side before balancing.
        group_by: The groups of a grouped split: recordings, or blocks of scans.

    Returns:
        The split with balanced train and balanced test sides (``is_balanced=True``), and the
        natural test side (the test rows before balancing).

    Raises:
        FeatureError: As the split functions and :func:`balance` (for example when a side has
            only one class).
    """
    if grouped:
        split = grouped_split(table, test_size=test_size, seed=seed, group_by=group_by)
    else:
        split = stratified_split(table, test_size=test_size, seed=seed)
    natural = natural_test(split)
    balanced = Split(
        train=balance(split.train, seed),
        test=balance(natural, seed),
        kind=split.kind,
        seed=seed,
        test_groups=split.test_groups,
        is_balanced=True,
    )
    return balanced, natural


def xy(table: FeatureTable) -> tuple[NDArray[np.float32], NDArray[np.int8]]:
    """Return the feature matrix and labels of a labelled table, as estimators take them.

    Args:
        table: Feature table without unknown rows (see :func:`labelled`).

    Returns:
        ``X``, shape (n_rows, n_columns), float32, and ``y``, shape (n_rows,), int8 (1 leg,
        0 not a leg); both fresh, writable arrays.

    Raises:
        FeatureError: If a row has an unknown label or a value does not fit float32.
    """
    n_unknown = int(np.count_nonzero(table.label == LABEL_UNKNOWN))
    if n_unknown:
        msg = (
            f"xy: {n_unknown} of {table.n_rows} rows have the unknown label (-1); "
            "take labelled(table) first"
        )
        raise FeatureError(msg)
    with np.errstate(over="ignore"):  # reported below, with the column
        X = table.values.astype(np.float32)
    if not np.isfinite(X).all():
        row, col = np.argwhere(~np.isfinite(X))[0]
        msg = f"xy: {table.columns[col]}={table.values[row, col]} in row {row} does not fit float32"
        raise FeatureError(msg)
    return X, table.label.astype(np.int8)
