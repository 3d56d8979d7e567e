"""The default model that ships with the package."""

from __future__ import annotations

import numpy as np

from legdet.config import Config
from legdet.experiments.default_model import DEFAULT_THRESHOLD, TRAINING_SCENES, training_scenes
from legdet.features import feature_set
from legdet.learn.datasets import labelled, xy
from legdet.learn.evaluate import evaluate
from legdet.model.default import default_model_path, load_default_model
from legdet.sim.labels import labelled_features
from legdet.sim.scenarios import make_scenario
from legdet.sim.simulate import simulate


def test_the_default_model_ships_and_describes_itself() -> None:
    assert default_model_path().is_file()
    model = load_default_model()
    manifest = model.manifest
    assert manifest.model_name == "xgboost"
    assert manifest.feature_set == "paper"
    assert manifest.columns == feature_set("paper").columns
    assert manifest.sensor == "sick_lms200"
    assert manifest.hyper_parameters == {"clf__max_depth": 6, "clf__n_estimators": 200}
    assert manifest.training["legs"] == manifest.training["not_legs"]  # balanced
    assert manifest.threshold == DEFAULT_THRESHOLD == 0.3
    assert manifest.training["scenes"] == [list(scene) for scene in TRAINING_SCENES]
    assert manifest.training["recordings"] == ["group", "objects", "random", "single"]


def test_training_scenes_are_the_paper_scenes_then_varied_ones() -> None:
    scenes = training_scenes()
    assert scenes[:3] == [("single", 0, 4900), ("group", 0, 1200), ("objects", 0, 770)]
    rooms = [seed for name, seed, _ in scenes if name == "random"]
    assert rooms == list(range(200))
    assert [seed for name, seed, _ in scenes if name == "group"] == [0, 1, 2, 3, 4]
    shifted = training_scenes(seed=7, scale=0.01)
    assert shifted[0] == ("single", 7, 49)
    assert shifted[3] == ("random", 7, 1)  # at least one scan per scene
    assert len(shifted) == len(scenes)


def test_the_default_model_finds_simulated_legs() -> None:
    config = Config()
    tables = [
        labelled_features(simulate(make_scenario(name, 99, 40), config.sim), config)
        for name in ("group", "objects", "random")
    ]
    from legdet.features.table import FeatureTable

    table = labelled(FeatureTable.concatenate(tables))
    X, y = xy(table)
    model = load_default_model()
    proba = model.predict_proba(X)
    assert np.all((proba >= 0.0) & (proba <= 1.0))
    metrics = evaluate(y, proba, table.range, model.manifest.threshold)
    assert metrics.f1 > 0.85
    assert metrics.roc_auc is not None
    assert metrics.roc_auc > 0.95
