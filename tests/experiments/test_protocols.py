"""Experiments: the paper's Table 1 protocol, the honest splits and training on one set, testing on
another."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from legdet.config import Config
from legdet.errors import ConfigError, FeatureError
from legdet.experiments.protocols import (
    ModelResult,
    TransferResult,
    held_out,
    natural_fit,
    paper_table,
    transfer,
    within,
)
from legdet.features.table import FeatureTable
from legdet.learn.datasets import Split, class_counts, honest_protocol, labelled, stratified_split
from legdet.learn.evaluate import Metrics
from legdet.sim.labels import labelled_features
from legdet.sim.scenarios import make_scenario
from legdet.sim.simulate import simulate


def _scene(name: str, seed: int, n_scans: int) -> FeatureTable:
    """A simulated recording's labelled features, its recording named after scenario and seed."""
    config = Config()
    table = labelled_features(simulate(make_scenario(name, seed, n_scans), config.sim), config)
    return replace(table, recording=np.full(table.n_rows, f"{name}{seed}"))


@pytest.fixture(scope="module")
def scenes() -> FeatureTable:
    """Five recordings: three group scenes (legs and chairs), two objects scenes (no legs)."""
    parts = [_scene("group", seed, 20) for seed in (0, 1, 2)]
    parts += [_scene("objects", seed, 20) for seed in (0, 1)]
    table = FeatureTable.concatenate(parts)
    counts = class_counts(table)
    assert counts["legs"] > 200
    assert counts["not_legs"] > 200
    assert counts["unknown"] > 0  # the unknown rows must be left out
    return table


@pytest.fixture(scope="module")
def table1(scenes: FeatureTable) -> tuple[dict[str, ModelResult], Split]:
    return paper_table(scenes, ["knn", "xgboost"], quick=True, n_jobs=1)


def _check_metrics(m: Metrics) -> None:
    for value in (m.accuracy, m.precision, m.recall, m.f1):
        assert 0.0 <= value <= 1.0
    (tn, fp), (fn, tp) = m.confusion
    assert tn + fp + fn + tp == m.n
    assert tp + fn == m.positives


def test_paper_table_has_one_result_per_model_in_order(
    table1: tuple[dict[str, ModelResult], Split],
) -> None:
    results, _ = table1
    assert list(results) == ["knn", "xgboost"]
    assert [r.fit.label for r in results.values()] == ["KNN", "XGBoost"]


def test_paper_table_tests_on_balanced_rows(
    scenes: FeatureTable, table1: tuple[dict[str, ModelResult], Split]
) -> None:
    results, split = table1
    assert split.is_balanced
    smaller = min(class_counts(scenes)["legs"], class_counts(scenes)["not_legs"])
    for side in (split.train, split.test):
        counts = class_counts(side)
        assert abs(counts["legs"] - counts["not_legs"]) <= 1  # 25% of an even count may be odd
        assert counts["unknown"] == 0
    assert split.train.n_rows + split.test.n_rows == 2 * smaller
    assert split.test.n_rows == pytest.approx(0.25 * 2 * smaller, abs=2)
    for r in results.values():
        assert r.metrics.n == split.test.n_rows
        assert r.metrics.positives == class_counts(split.test)["legs"]
        assert r.fit.train_rows == split.train.n_rows


def test_paper_table_metrics_are_sane(table1: tuple[dict[str, ModelResult], Split]) -> None:
    results, _ = table1
    for r in results.values():
        _check_metrics(r.metrics)
        assert r.metrics.f1 > 0.7  # legs and furniture are separable enough
        assert r.metrics.roc_auc is not None
        assert r.metrics.roc_auc > 0.8
        assert r.precision.shape == r.recall.shape
        assert np.all((r.precision >= 0.0) & (r.precision <= 1.0))
        assert np.all((r.recall >= 0.0) & (r.recall <= 1.0))


def test_paper_table_times_inference_on_19_splits(
    table1: tuple[dict[str, ModelResult], Split],
) -> None:
    results, _ = table1
    for r in results.values():
        assert r.timing is not None
        assert r.timing.model == r.fit.label
        assert r.timing.n_splits == 19
        assert r.timing.batch == 1000
        assert r.timing.mean_ms > 0.0
        assert r.timing.std_ms >= 0.0


def test_paper_table_importances_for_trees_only(
    scenes: FeatureTable, table1: tuple[dict[str, ModelResult], Split]
) -> None:
    results, _ = table1
    assert results["knn"].importance is None
    imp = results["xgboost"].importance
    assert imp is not None
    assert tuple(imp) == scenes.columns
    assert sum(imp.values()) == pytest.approx(1.0)


def test_paper_table_without_timing(scenes: FeatureTable) -> None:
    messages: list[str] = []
    results, _ = paper_table(
        scenes, ["knn"], quick=True, n_jobs=1, time_inference=False, progress=messages.append
    )
    assert results["knn"].timing is None
    assert messages
    assert not any("inference time" in m for m in messages)


def test_paper_table_is_deterministic(
    scenes: FeatureTable, table1: tuple[dict[str, ModelResult], Split]
) -> None:
    results, split = table1
    again, split_again = paper_table(scenes, ["knn"], quick=True, n_jobs=1, time_inference=False)
    np.testing.assert_array_equal(split.test.values, split_again.test.values)
    assert again["knn"].metrics == results["knn"].metrics


def test_paper_table_without_legs_is_a_clear_error(scenes: FeatureTable) -> None:
    no_legs = scenes.select(scenes.label != 1)
    with pytest.raises(FeatureError, match="no rows of class legs"):
        paper_table(no_legs, ["knn"], quick=True, n_jobs=1)


def test_paper_table_of_an_unknown_model_is_a_clear_error(scenes: FeatureTable) -> None:
    with pytest.raises(ConfigError, match=r"no model 'nope'; models: xgboost"):
        paper_table(scenes, ["nope"], quick=True, n_jobs=1)


def test_transfer_tests_on_the_natural_ratio(scenes: FeatureTable) -> None:
    train = scenes.select(np.isin(scenes.recording, ["group0", "objects0"]))
    test = scenes.select(np.isin(scenes.recording, ["group1", "group2", "objects1"]))
    result = transfer("one scene to others", train, test, "knn", quick=True, n_jobs=1)
    assert isinstance(result, TransferResult)
    assert (result.title, result.model) == ("one scene to others", "KNN")
    natural = class_counts(labelled(test))
    assert result.test_counts == natural
    assert natural["legs"] != natural["not_legs"]  # the test keeps its own ratio
    assert result.natural.n == natural["legs"] + natural["not_legs"]
    assert result.natural.positives == natural["legs"]
    balanced = 2 * min(natural["legs"], natural["not_legs"])
    assert result.balanced.n == balanced
    assert result.balanced.positives == balanced // 2
    train_counts = class_counts(labelled(train))
    smaller = min(train_counts["legs"], train_counts["not_legs"])
    assert result.train_counts == {"legs": smaller, "not_legs": smaller, "unknown": 0}


def test_transfer_scores_are_in_range(scenes: FeatureTable) -> None:
    train = scenes.select(np.isin(scenes.recording, ["group0", "objects0"]))
    test = scenes.select(np.isin(scenes.recording, ["group1", "objects1"]))
    result = transfer("t", train, test, "knn", quick=True, n_jobs=1)
    _check_metrics(result.balanced)
    _check_metrics(result.natural)
    assert 0.0 <= result.natural_best_f1 <= 1.0
    assert 0.0 <= result.natural_best_threshold <= 1.0
    assert result.natural_best_f1 >= result.natural.f1 - 1e-12  # the peak over thresholds
    assert result.precision.shape == result.recall.shape
    assert result.natural.threshold == 0.5


def test_transfer_onto_a_table_without_legs_is_a_clear_error(scenes: FeatureTable) -> None:
    test = scenes.select(np.char.startswith(scenes.recording, "objects"))
    with pytest.raises(FeatureError, match="no rows of class legs"):
        transfer("t", scenes, test, "knn", quick=True, n_jobs=1)


def test_within_grouped_keeps_recordings_apart(scenes: FeatureTable) -> None:
    split, natural = honest_protocol(labelled(scenes), 0, True)
    assert set(np.unique(split.train.recording)).isdisjoint(np.unique(natural.recording))
    result = within("grouped", scenes, "knn", grouped=True, quick=True, n_jobs=1)
    assert result.test_counts == class_counts(natural)
    legs = class_counts(split.train)["legs"]
    assert result.train_counts == {"legs": legs, "not_legs": legs, "unknown": 0}
    counts = class_counts(labelled(scenes))
    total = counts["legs"] + counts["not_legs"]
    test_rows = result.test_counts["legs"] + result.test_counts["not_legs"]
    assert 0.0 < test_rows / total < 0.6
    assert result.natural.n == test_rows
    _check_metrics(result.natural)
    _check_metrics(result.balanced)


def test_within_stratified_keeps_the_class_ratio(scenes: FeatureTable) -> None:
    result = within("stratified", scenes, "knn", grouped=False, quick=True, n_jobs=1)
    counts = class_counts(labelled(scenes))
    share = counts["legs"] / (counts["legs"] + counts["not_legs"])
    test = result.test_counts
    n_test = test["legs"] + test["not_legs"]
    assert n_test == pytest.approx(0.25 * (counts["legs"] + counts["not_legs"]), abs=2)
    assert test["legs"] / n_test == pytest.approx(share, abs=0.01)
    assert result.train_counts["legs"] == result.train_counts["not_legs"]
    small = "legs" if counts["legs"] <= counts["not_legs"] else "not_legs"
    assert result.train_counts[small] + test[small] == counts[small]  # all of the smaller class


def test_within_grouped_on_one_recording_of_legs_only_is_a_clear_error(
    scenes: FeatureTable,
) -> None:
    one = scenes.select(np.isin(scenes.recording, ["objects0", "objects1"]))
    with pytest.raises(FeatureError, match="no rows of class legs"):
        within("t", one, "knn", grouped=True, quick=True, n_jobs=1)


def test_held_out_splits_by_recording_where_it_can(scenes: FeatureTable) -> None:
    result = held_out(scenes, "knn", quick=True, n_jobs=1)
    assert result.title == "held out by recording"
    _, natural = honest_protocol(labelled(scenes), 0, True)
    assert result.test_counts == class_counts(natural)  # the same split as within(grouped)


def test_held_out_falls_back_to_blocks_of_scans(scenes: FeatureTable) -> None:
    # legs in one recording, not-legs in another: no choice of whole recordings tests both
    legs = scenes.select((scenes.recording == "group0") & (scenes.label == 1))
    others = scenes.select((scenes.recording == "objects0") & (scenes.label == 0))
    with pytest.raises(FeatureError, match="no choice of test groups"):
        within("t", FeatureTable.concatenate([legs, others]), "knn", grouped=True, quick=True)
    result = held_out(FeatureTable.concatenate([legs, others]), "knn", quick=True, n_jobs=1)
    assert result.title == "held out by blocks of scans"
    assert result.test_counts["legs"] > 0
    assert result.test_counts["not_legs"] > 0
    one = held_out(scenes.select(scenes.recording == "group1"), "knn", quick=True, n_jobs=1)
    assert one.title == "held out by blocks of scans"  # a single recording


def test_natural_training_keeps_the_training_ratio_and_one_threshold(
    scenes: FeatureTable,
) -> None:
    split = stratified_split(labelled(scenes), seed=0)
    result = natural_fit("natural", scenes, "knn", grouped=False, quick=True, n_jobs=1).scores
    assert result.train_counts == class_counts(split.train)  # not balanced
    assert result.train_counts["legs"] != result.train_counts["not_legs"]
    assert result.test_counts == class_counts(split.test)
    assert 0.0 <= result.natural.threshold <= 1.0
    assert result.balanced.threshold == result.natural.threshold
    _check_metrics(result.natural)
    _check_metrics(result.balanced)
