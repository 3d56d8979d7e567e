"""Checked compiled trees are kept under the file's SHA-256 and used without onnxruntime."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pytest

from legdet.model.cache import cache_dir, cached_trees, has_trees
from legdet.model.default import simulator_model_path
from legdet.model.file import load_model
from legdet.model.trees import CompiledTrees, compiled_classifier

ROWS = np.random.default_rng(0).normal(
    size=(64, len(load_model(simulator_model_path()).manifest.columns))
)


def test_cache_folder_follows_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("LEGDET_CACHE_DIR", "/x/y")
    assert cache_dir() == Path("/x/y")
    monkeypatch.delenv("LEGDET_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", "/c")
    assert cache_dir() == Path("/c/legdet")


def test_second_use_needs_neither_the_trees_nor_onnxruntime(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    first = load_model(simulator_model_path())
    assert not has_trees(first.sha256)
    built = compiled_classifier(first)
    assert isinstance(built, CompiledTrees)
    assert has_trees(first.sha256)

    def refuse(*_: object) -> None:
        msg = "not needed on a cached file"
        raise AssertionError(msg)

    monkeypatch.setattr("legdet.model.file.open_session", refuse)
    monkeypatch.setattr("legdet.model.trees.tree_ensemble", refuse)
    again = load_model(simulator_model_path())
    cached = compiled_classifier(again)
    assert isinstance(cached, CompiledTrees)
    np.testing.assert_array_equal(cached.predict_proba(ROWS), built.predict_proba(ROWS))
    for name in ("feature", "threshold", "leaf"):
        np.testing.assert_array_equal(getattr(cached.trees, name), getattr(built.trees, name))
    assert cached.trees.feature.dtype == np.uint16


def test_a_damaged_entry_is_ignored(caplog: pytest.LogCaptureFixture) -> None:
    model = load_model(simulator_model_path())
    compiled_classifier(model)
    (entry,) = cache_dir().glob("trees-v1-*.npz")
    entry.write_bytes(b"not a zip")
    with caplog.at_level(logging.WARNING):
        assert cached_trees(model.sha256) is None
    assert "unreadable compiled-trees cache entry" in caplog.text
    assert isinstance(compiled_classifier(model), CompiledTrees)  # rebuilt, checked, kept again
    assert cached_trees(model.sha256) is not None


def test_an_unwritable_cache_keeps_nothing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    monkeypatch.setenv("LEGDET_CACHE_DIR", str(blocker / "sub"))
    model = load_model(simulator_model_path())
    assert isinstance(compiled_classifier(model), CompiledTrees)
    assert not has_trees(model.sha256)


def test_trees_that_disagree_are_not_kept(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr("legdet.model.trees.AGREEMENT_TOLERANCE", -1.0)
    model = load_model(simulator_model_path())
    assert compiled_classifier(model) is model
    assert not has_trees(model.sha256)
