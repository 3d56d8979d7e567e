from __future__ import annotations

import re
from collections.abc import Callable

import numpy as np
import pytest

from legdet.errors import FeatureError
from legdet.features import registry
from legdet.features.feature import KERNELS
from legdet.features.registry import (
    Feature,
    FeatureSet,
    compute_features,
    feature_set,
    feature_sets,
    register_feature_set,
)
from legdet.segment import Segments

MakeSegments = Callable[..., Segments]

UNITS = {"1", "m", "m^2", "rad", "1/m"}
PARTS = [
    [[1.0, 0.0], [1.1, 0.05], [1.2, 0.0], [1.3, 0.1]],
    [[2.0, 1.0], [2.0, 1.1], [2.05, 1.2]],
    [[0.5, -0.5]],
]


def _feature(name: str, kernel: str = "shape", measure: str = "n_points") -> Feature:
    return Feature(name=name, unit="1", kernel=kernel, measure=measure, definition="A test.")


def test_builtin_sets_are_registered() -> None:
    sets = feature_sets()
    assert {"paper", "leigh"} <= set(sets)
    assert sets["paper"] is feature_set("paper")
    assert len(feature_set("paper").columns) == 9
    assert len(feature_set("leigh").columns) == 17


@pytest.mark.parametrize("name", ["paper", "leigh"])
def test_every_feature_has_a_definition_and_a_unit(name: str) -> None:
    fs = feature_set(name)
    assert fs.version >= 1
    assert fs.description
    for f in fs.features:
        assert re.fullmatch(r"[a-z][a-z0-9_]*", f.name), f.name
        assert f.unit in UNITS, f.name
        assert f.definition.strip(), f.name
        assert "\n" not in f.definition, f.name
        assert f.definition.endswith("."), f.name
        assert f.measure in KERNELS[f.kernel].columns, f.name
    assert len(set(fs.columns)) == len(fs.columns)


def test_unknown_set_lists_the_sets() -> None:
    with pytest.raises(
        FeatureError, match=r"no feature set 'nope'; feature sets: combined, context, leigh, paper"
    ):
        feature_set("nope")


def test_duplicate_registration_is_rejected() -> None:
    with pytest.raises(FeatureError, match="feature set 'paper' is already registered"):
        register_feature_set(feature_set("paper"))


def test_repeated_column_is_rejected(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(registry, "_REGISTRY", dict(registry._REGISTRY))
    fs = FeatureSet("twice", 1, "a test", (_feature("a"), _feature("a", measure="centroid_x")))
    with pytest.raises(FeatureError, match=r"feature set 'twice' repeats a column: \('a', 'a'\)"):
        register_feature_set(fs)
    assert "twice" not in registry._REGISTRY


def test_new_set_can_be_registered_and_found(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(registry, "_REGISTRY", dict(registry._REGISTRY))
    fs = FeatureSet("mine", 1, "a test", (_feature("count"),))
    assert register_feature_set(fs) is fs
    assert feature_set("mine") is fs
    assert "mine" in feature_sets()


def test_feature_with_unknown_kernel_is_rejected() -> None:
    with pytest.raises(
        FeatureError, match=r"feature 'a': no kernel 'shapes'; kernels: shape, leigh"
    ):
        _feature("a", kernel="shapes")


def test_feature_with_unknown_measure_is_rejected() -> None:
    with pytest.raises(FeatureError, match=r"feature 'a': kernel 'shape' has no measure 'size'"):
        _feature("a", measure="size")


def test_compute_features_equals_the_set(make_segments: MakeSegments) -> None:
    seg = make_segments(PARTS)
    for name in ("paper", "leigh"):
        values = compute_features(seg, name)
        assert values.shape == (3, len(feature_set(name).columns))
        np.testing.assert_array_equal(values, feature_set(name).compute(seg))
    np.testing.assert_array_equal(compute_features(seg), feature_set("paper").compute(seg))


def test_set_mixing_kernels_puts_columns_in_its_order(make_segments: MakeSegments) -> None:
    seg = make_segments(PARTS)
    paper, leigh = feature_set("paper"), feature_set("leigh")
    picks = [leigh.features[3], paper.features[3], leigh.features[0], paper.features[8]]
    mixed = FeatureSet("mixed", 1, "a test", tuple(picks))
    values = mixed.compute(seg)
    expected = np.column_stack(
        [
            leigh.compute(seg)[:, 3],
            paper.compute(seg)[:, 3],
            leigh.compute(seg)[:, 0],
            paper.compute(seg)[:, 8],
        ]
    )
    np.testing.assert_array_equal(values, expected)
    assert mixed.columns == ("width_first_last", "radius", "num_points", "angles")


def test_subset_of_one_kernel_in_any_order(make_segments: MakeSegments) -> None:
    seg = make_segments(PARTS)
    paper = feature_set("paper")
    reordered = FeatureSet("rev", 1, "a test", tuple(reversed(paper.features)))
    np.testing.assert_array_equal(reordered.compute(seg), paper.compute(seg)[:, ::-1])


def test_no_segments_give_an_empty_matrix() -> None:
    for name in ("paper", "leigh"):
        values = compute_features(Segments.empty(), name)
        assert values.shape == (0, len(feature_set(name).columns))


def test_non_finite_values_raise(make_segments: MakeSegments) -> None:
    seg = make_segments([[[1.0, 0.0], [np.nan, 0.1], [1.2, 0.0]]])
    with pytest.raises(FeatureError, match=r"feature set paper: non-finite \w+ in segment 0"):
        compute_features(seg, "paper")
