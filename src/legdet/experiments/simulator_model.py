"""The simulator model that ships with legdet: XGBoost on varied simulated scenes.

For scans of legdet's own simulator (``legdet detect --model simulator``, ``legdet bench
people``); real scanners get the default model (:mod:`legdet.experiments.default_model`): the
simulator's legs are not yet like real ones, and each model does poorly on the other's scans
(``legdet bench real``: F1 0.18 on the real recordings for this one). It was legdet's default
model until the real recordings were trained on. Rebuilt reproducibly by ``make model``
(``legdet default-model --simulator``): simulate the training scenes
(:data:`TRAINING_SCENES`: the paper's three scenarios, seed 0, at their full size; then 200
randomized rooms of 25 scans each and four more ``group`` crowds), extract the
:data:`FEATURE_SET` features, balance, split 75/25 as the paper does, fit XGBoost with the paper's
settings (depth 6, 200 trees; no search, so the file is the same every time), and save it as ONNX
with its manifest inside the package.

Why more than the paper's scenes: trained on those alone, the model took bins and poles of the
randomized rooms for legs; on held-out scenes (``legdet bench people``, seeds 2000-2007) people
AP@0.5 was 0.54 in the rooms and 0.77 in the crowds. The varied scenes and the detection defaults
chosen with them (``docs/detection.md``) raise that to 0.66 and 0.86, and to 0.90 on the paper's
own ``group`` scene (0.86 before). The benchmark's held-out seeds
(:data:`legdet.experiments.bench.people.HELD_OUT_SEEDS`) are never trained on.

The leg threshold written into the manifest, :data:`DEFAULT_THRESHOLD` (0.3, not the usual 0.5),
is chosen for finding people: segments the classifier is unsure of are still legs, with their low
probability, and the pairing and the tracker rank them by it (people AP@0.5 on held-out crowds
0.87 against 0.84 at 0.5, seeds 1000-1007).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np

from legdet.config import Config
from legdet.experiments.default_model import shipped_config
from legdet.features.table import FeatureTable
from legdet.model.default import simulator_model_path
from legdet.sim.scenarios import DEFAULT_SCANS, make_scenario

__all__ = [
    "DEFAULT_THRESHOLD",
    "FEATURE_SET",
    "TRAINING_SCENES",
    "build_simulator_model",
    "training_scenes",
]

FEATURE_SET = "surround"
"""The simulator model's features: the ``portable`` ones, the segment's neighbours in its scan
and the scan's depth profile across it (:mod:`legdet.features.surround`). On held-out scenes
(``legdet bench people``, seeds 2000-2007) the neighbours lifted the randomized rooms' tracks from
AP@0.5 0.656 to 0.739 and MOTA 0.164 to 0.273 over the paper's nine features (crowds: 0.838 to
0.852, MOTA 0.789 to 0.802), and the profile lifts them to AP@0.5 0.753 and MOTA 0.371 (crowds:
0.858, MOTA 0.807). On the seeds models are chosen on (1000-1007) the neighbours raised the
rooms' MOTA from -0.205 to 0.151 and the profile leaves it at 0.138 (crowds 0.810 to 0.822): a
pole or a chair leg has no partner leg beside it, or has its table's other legs. Version 2 of the
profile (6 m across, chosen on the real recordings) raises the choice seeds' rooms to 0.230
(crowds 0.803) and lowers the held-out rooms to 0.192 (AP@0.5 0.717; crowds 0.808)."""

DEFAULT_THRESHOLD = 0.3
"""Leg probability at or above which the default model calls a segment a leg."""

TRAINING_SCENES: tuple[tuple[str, int, int, int], ...] = (
    ("single", 0, 1, DEFAULT_SCANS["single"]),
    ("group", 0, 1, DEFAULT_SCANS["group"]),
    ("objects", 0, 1, DEFAULT_SCANS["objects"]),
    ("random", 0, 200, 25),
    ("group", 1, 4, 300),
)
"""What the default model is trained on: (scenario, first seed, seeds, scans per seed).

Seeds count from the build's ``seed`` plus the first seed: with seed 0, the paper's three
scenarios with seed 0 (as in the paper), randomized rooms 0-199 and crowds 1-4.
"""


def _scene_runs(seed: int, scale: float) -> list[tuple[str, int, int, int]]:
    """:data:`TRAINING_SCENES` with the build's seed added and the scans scaled."""
    return [
        (name, seed + first, n_seeds, max(1, round(n_scans * scale)))
        for name, first, n_seeds, n_scans in TRAINING_SCENES
    ]


def training_scenes(seed: int = 0, scale: float = 1.0) -> list[tuple[str, int, int]]:
    """List the scenes the default model is trained on (:data:`TRAINING_SCENES`).

    Args:
        seed: Seed of the build; every scene's seed is offset by it.
        scale: Fraction of the scans of each scene (at least one scan each).

    Returns:
        (scenario, seed, scans) of each scene, in training order.
    """
    return [
        (name, first + k, n_scans)
        for name, first, n_seeds, n_scans in _scene_runs(seed, scale)
        for k in range(n_seeds)
    ]


def _training_table(
    scenes: list[tuple[str, int, int]], config: Config, say: Callable[[str], None]
) -> FeatureTable:
    """Simulate the scenes and return their labelled features, one table."""
    from legdet.sim.labels import labelled_features  # noqa: PLC0415 - training only
    from legdet.sim.simulate import simulate  # noqa: PLC0415

    parts = []
    for k, (name, scene_seed, n_scans) in enumerate(scenes):
        if k == 0 or scenes[k - 1][0] != name:
            run = next((j for j in range(k, len(scenes)) if scenes[j][0] != name), len(scenes))
            say(f"simulating {name}: {run - k} scene(s) from seed {scene_seed}, {n_scans} scans")
        recording = simulate(make_scenario(name, scene_seed, n_scans), config.sim)
        parts.append(labelled_features(recording, config))
    return FeatureTable.concatenate(parts)


def build_simulator_model(
    out: Path | None = None,
    *,
    seed: int = 0,
    scale: float = 1.0,
    progress: Callable[[str], None] | None = None,
    feature_set: str = FEATURE_SET,
) -> Path:
    """Train the simulator model and save it.

    Args:
        out: Output file (default: the package's own copy, :func:`simulator_model_path`).
        seed: Seed of the simulation, balancing and split.
        scale: Fraction of the scans of every training scene (:func:`training_scenes`).
        progress: Called with a short message before each step.
        feature_set: The features (``paper``: the paper's nine, as ``legdet bench detect``'s
            plain reference computes them).

    Returns:
        The file written.
    """
    # The training stack loads only here, so detection (which loads the shipped model) starts fast.
    from sklearn.base import clone  # noqa: PLC0415
    from sklearn.model_selection import StratifiedKFold, cross_val_score  # noqa: PLC0415

    from legdet.learn.datasets import labelled, paper_protocol, xy  # noqa: PLC0415
    from legdet.learn.evaluate import evaluate  # noqa: PLC0415
    from legdet.learn.export import manifest_for, save_model  # noqa: PLC0415
    from legdet.learn.models import model_spec  # noqa: PLC0415
    from legdet.learn.train import FitResult  # noqa: PLC0415

    say = progress or (lambda _m: None)
    config = shipped_config().with_overrides("features", feature_set=feature_set)
    scenes = training_scenes(seed, scale)
    table = _training_table(scenes, config, say)
    split = paper_protocol(labelled(table), seed)
    X, y = xy(split.train)
    spec = model_spec("xgboost")
    say(f"fitting XGBoost (depth 6, 200 trees) on {len(y)} rows")
    build = spec.build(seed).set_params(**spec.paper_params)
    folds = StratifiedKFold(n_splits=5, shuffle=True, random_state=seed)
    cv_f1 = float(np.mean(cross_val_score(clone(build), X, y, cv=folds, scoring="f1")))
    estimator = build.fit(X, y)
    fit = FitResult(
        name=spec.name,
        label=spec.label,
        estimator=estimator,
        best_params=dict(spec.paper_params),
        cv_f1=cv_f1,
        grid_size=1,
        search_rows=len(y),
        train_rows=len(y),
        seconds=0.0,  # not recorded, so that the shipped file is the same on every rebuild
    )
    Xt, yt = xy(split.test)
    proba = estimator.predict_proba(Xt)[:, 1]
    metrics = evaluate(yt, proba, split.test.range, DEFAULT_THRESHOLD)
    manifest = manifest_for(fit, table, config, split, metrics, seed, threshold=DEFAULT_THRESHOLD)
    runs = [list(run) for run in _scene_runs(seed, scale)]  # scenario, first seed, seeds, scans
    described = {**manifest.training, "scenes": runs}
    return save_model(
        estimator, replace(manifest, training=described), out or simulator_model_path()
    )
