"""The default model that ships with legdet, and the recipes scored against it on real data.

A recipe (:class:`Recipe`) says what a model is trained on and how its threshold is chosen;
:data:`RECIPES` holds the shipped one (``default``) and the alternatives it was chosen over.
``make model`` (``legdet default-model``) runs the shipped recipe on all of the data; ``legdet
bench real --recipe NAME`` scores a recipe by grouped cross-validation on the real recordings
(:func:`legdet.experiments.bench.real.cross_validate`), never testing on a recording it trained
on.

The shipped recipe: XGBoost (depth 6 as the paper, 400 trees) on the ``surround`` features (the
``portable`` ones, free of the scanner's resolution, four of the segment's neighbours in its scan
and the scan's depth profile 6 m across it) of the real ``leg_tracker`` recordings (their
labelled legs, and every segment of ``negative_2.bag``'s three lasers as not legs), of the same
recordings decimated to coarser scanners (every 2nd and 3rd beam, :data:`COARSE_FACTORS`), and
of the standing scanner's recording (:data:`STANDING_BAG`, another scanner, labelled by its
background: walking legs and the static background; each of its rows at half a hand label's
weight, :data:`STANDING_WEIGHT`). The leg threshold is chosen on grouped
validation inside the training data (:func:`choose_threshold`): the best F1 among the thresholds
that keep the validation negatives' false people per scan at most :data:`PEOPLE_CAP`; each
coarser step gets its own by the same rule, never below the recorded step's
(:func:`choose_thresholds`). The manifest records the data, the scanners and the thresholds;
the file is the same on every rebuild (fixed seeds, one thread).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from legdet.config import Config
from legdet.detect.history import HistorySettings, model_rows, smooth_rows
from legdet.errors import ConfigError, DataFileError
from legdet.experiments.bench.real import (
    DEFAULT_FOLDER,
    STANDING_BAG,
    Predict,
    Scoreboard,
    StandingScores,
    cross_validate_steps,
    people_per_scan,
    real_groups,
    scored,
    standing_counts,
    standing_table,
    time_blocks,
)
from legdet.features.table import LABEL_LEG, LABEL_NOT_LEG, LABEL_UNKNOWN, FeatureTable
from legdet.learn import positions
from legdet.model.default import default_model_path
from legdet.sensors.laser import SENSORS
from legdet.sim.labels import labelled_features
from legdet.sim.scenarios import make_scenario
from legdet.sim.simulate import simulate

if TYPE_CHECKING:
    from sklearn.pipeline import Pipeline

__all__ = [
    "COARSE_FACTORS",
    "HISTORY_FEATURE_SCANS",
    "HISTORY_SPEED_SCANS",
    "PEOPLE_CAP",
    "RECIPES",
    "SIM_SCENES",
    "SIM_SENSORS",
    "STANDING_WEIGHT",
    "XGBOOST_PARAMS",
    "Recipe",
    "best_threshold",
    "build_default_model",
    "choose_threshold",
    "choose_thresholds",
    "coarse_tables",
    "fit_recipe_model",
    "recipe_rows",
    "recording_weights",
    "row_weights",
    "score_recipe",
    "shipped_config",
    "simulated_table",
    "training_scenes",
]

SHIPPED_RANGE_MAX_M = 10.0
"""The segmentation range (m) both shipped models were trained and are run with, recorded in their
manifests; the configuration's default became the scanner's own ``range_max`` later."""


def shipped_config(config: Config | None = None) -> Config:
    """Return the settings the shipped models are built with: at their segmentation range.

    Args:
        config: The settings (default: the defaults); a range it sets is kept.

    Returns:
        ``config`` with ``segment.range_max_m`` at :data:`SHIPPED_RANGE_MAX_M` where it is None.
    """
    config = config or Config()
    if config.segment.range_max_m is not None:
        return config
    return config.with_overrides("segment", range_max_m=SHIPPED_RANGE_MAX_M)


SIM_SENSORS: tuple[str, ...] = ("hokuyo_utm30lx", "leg_tracker", "sick_lms200", "rplidar_a1")
"""Scanners the shipped model's simulated scans come from: 0.25, 0.35, 0.5 and 1 degree a beam."""

SIM_SCENES: tuple[tuple[str, int, int, int], ...] = (("random", 0, 40, 25), ("group", 0, 2, 150))
"""Simulated scenes per scanner: (scenario, first seed, seeds, scans per seed)."""

REAL_SENSOR = "leg_tracker"
"""The sensor preset of the real recordings (the leg_tracker bags' scanner)."""

PEOPLE_CAP = 0.04
"""False people per scan allowed on the validation negatives when the threshold is chosen: half
the target (0.05 on every laser), since lasers differ (at a cap of 0.05 the held-out lasers gave
0.025 to 0.074, ``legdet bench real --recipe default``)."""

INNER_FOLDS = 3
"""Inner folds of the threshold's grouped validation (positive recordings and lasers), at most."""

CV_THREADS = 2
"""Threads of each fit in cross-validation (the shipped file itself is fitted with one)."""

COARSE_FACTORS: tuple[int, ...] = (2, 3)
"""Decimation factors of the real recordings that set the thresholds of coarser scanners: every
2nd and 3rd beam of the leg_tracker scanner, 0.70 and 1.05 degrees a beam."""

SIM_ONLY_THRESHOLD = 0.5
"""The threshold of a recipe that never sees real data (it has no real validation)."""

XGBOOST_PARAMS: dict[str, float | int] = {
    "max_depth": 6,
    "n_estimators": 200,
    "learning_rate": 0.05,
    "min_child_weight": 5,
    "subsample": 0.8,
    "colsample_bytree": 0.8,
}
"""XGBoost settings of every recipe: the paper's depth and trees (6, 200), regularised. A smaller
step (0.05; XGBoost's default is 0.3), a minimum leaf weight and rows and features sampled per
tree generalise better to recordings not trained on: grouped by recording, held-out PR-AUC 0.473
against 0.427 with the paper's settings, precision at recall 0.8 0.333 against 0.288, with no more
trees (the shipped file is 283 KB against 406 KB). (A one-off comparison of 12 settings on the
grouped folds of ``legdet bench real``, described in the issue's note; the figures of the shipped
recipe come from ``legdet bench real --recipe default``.) The shipped recipe fits 400 trees
(:attr:`Recipe.trees`): on its two scanners' data with the ``surround`` features, 200 trees of
step 0.05 underfit (held-out F1 0.599 against 0.666, PR-AUC 0.836 against 0.863; a one-off
comparison on the same folds, also of 400 trees of step 0.1 and of depth 8)."""


def _pipeline_params(params: Mapping[str, float | int]) -> dict[str, float | int]:
    """XGBoost's settings as the pipeline's parameters (and the manifest's hyper-parameters)."""
    return {f"clf__{name}": value for name, value in params.items()}


@dataclass(frozen=True)
class Recipe:
    """How a leg model is trained.

    Attributes:
        name: Its name in :data:`RECIPES`.
        description: One line, for reports.
        feature_set: The feature set.
        sim_sensors: Scanners of the simulated scans added to the real data (none: real only).
        uses_real: Whether the real recordings are trained on (False: the simulator alone).
        standing: Whether the standing scanner's recording (:data:`STANDING_BAG`), labelled by
            its background (:func:`legdet.learn.background.background_table`), is trained on.
        history_features: Scans each feature is also averaged over, as extra columns
            (:func:`legdet.detect.history.with_history_means`); 0: one scan's features only.
        history_speed: Scans the segment's speed is measured over, a last column
            (:func:`legdet.detect.history.with_history_speed`); 0: no speed.
        decimated: Whether the real recordings decimated to coarser scanners
            (:data:`COARSE_FACTORS`: every 2nd and 3rd beam, the same hand labels by position)
            are trained on too, so that a coarser scanner's legs are no stranger than its own.
        trees: XGBoost's trees (the rest of :data:`XGBOOST_PARAMS` is the same for every
            recipe).
        standing_weight: Weight of each row of the standing scanner's recording in every fit
            (the hand-labelled rows weigh 1): its labels come from its background, not a hand.
    """

    name: str
    description: str
    feature_set: str = "portable"
    sim_sensors: tuple[str, ...] = SIM_SENSORS
    uses_real: bool = True
    standing: bool = False
    history_features: int = 0
    history_speed: int = 0
    decimated: bool = False
    trees: int = 200
    standing_weight: float = 1.0

    @property
    def params(self) -> dict[str, float | int]:
        """Its XGBoost settings: :data:`XGBOOST_PARAMS` with its number of trees."""
        return XGBOOST_PARAMS | {"n_estimators": self.trees}


STANDING_WEIGHT = 0.5
"""Weight of the standing scanner's rows in the shipped recipe's fits (a hand label weighs 1).
Its labels come from its background (:func:`legdet.learn.background.background_table`), and its
one recording's 3,859 walking legs outnumber the 1,833 hand-labelled legs of the six leg_tracker
bags.
At weight 1 the held-out precision at recall 0.8 was 0.891, at 0.5 it is 0.918 (``legdet bench
real --recipe default-unweighted --recipe default``); the standing recording's walkers held out
fell from 971 to 964 of 1,095 scans. 0.5 came from a one-off harness on the same folds (without
the decimated copies); it is the only other value scored by the bench."""


HISTORY_FEATURE_SCANS = 8
"""Scans the ``real-history`` recipe averages each feature over (its ``history_`` columns): about
a second at the leg_tracker scanner's 7.5 Hz, as the probability's ``detect.history_scans``. Not
the shipped recipe: its gain on the leg_tracker recordings does not carry to another scanner
(the README's model card)."""


HISTORY_SPEED_SCANS = 8
"""Scans a recipe's speed column is measured over: about a second at 7.5 Hz, as the probability's
``detect.history_scans``."""


RECIPES: dict[str, Recipe] = {
    r.name: r
    for r in (
        Recipe(
            "default",
            "real leg_tracker recordings, also decimated to 0.70 and 1.05 deg, + the standing "
            "scanner's background labels (weight 0.5), surround features, 400 trees",
            feature_set="surround",
            sim_sensors=(),
            standing=True,
            decimated=True,
            trees=400,
            standing_weight=STANDING_WEIGHT,
        ),
        Recipe(
            "default-unweighted",
            "the default recipe with the standing scanner's rows at weight 1 (shipped before)",
            feature_set="surround",
            sim_sensors=(),
            standing=True,
            decimated=True,
            trees=400,
        ),
        Recipe(
            "real-surround",
            "real leg_tracker recordings, surround features",
            feature_set="surround",
            sim_sensors=(),
        ),
        Recipe(
            "real-context+standing+decimated",
            "the default recipe on the context features (the shipped recipe before surround)",
            feature_set="context",
            sim_sensors=(),
            standing=True,
            decimated=True,
        ),
        Recipe(
            "real-context+standing",
            "the context recipe without the decimated copies",
            feature_set="context",
            sim_sensors=(),
            standing=True,
        ),
        Recipe(
            "real-context",
            "real leg_tracker recordings, context features (portable and the segment's neighbours)",
            feature_set="context",
            sim_sensors=(),
        ),
        Recipe(
            "real-portable",
            "real leg_tracker recordings, portable features (the shipped recipe before context)",
            sim_sensors=(),
        ),
        Recipe(
            "real-speed",
            "real leg_tracker recordings, portable features and the speed over 8 scans",
            sim_sensors=(),
            history_speed=HISTORY_SPEED_SCANS,
        ),
        Recipe(
            "real-history",
            "real leg_tracker recordings, portable features and their means over 8 scans",
            sim_sensors=(),
            history_features=HISTORY_FEATURE_SCANS,
        ),
        Recipe(
            "real+standing",
            "real leg_tracker recordings + the standing scanner's background labels, portable",
            sim_sensors=(),
            standing=True,
        ),
        Recipe("real+sim", "real recordings + simulated scans of 4 scanners, portable features"),
        Recipe(
            "real-combined",
            "real recordings, combined features (resolution-dependent)",
            feature_set="combined",
            sim_sensors=(),
        ),
        Recipe(
            "sim", "simulated scans of 4 scanners only, portable, threshold 0.5", uses_real=False
        ),
    )
}
"""The shipped recipe and the alternatives it is compared with (``legdet bench real``)."""


def recipe_rows(recipe: Recipe, table: FeatureTable, config: Config) -> FeatureTable:
    """A whole-scan table with the recipe's columns (its history means, where it has them)."""
    return model_rows(table, recipe.history_features, config.detect, recipe.history_speed)


def training_scenes(seed: int = 0) -> list[tuple[str, int, int]]:
    """List the simulated scenes of the shipped recipe (each seen by every scanner).

    Args:
        seed: Seed of the build; every scene's seed is offset by it.

    Returns:
        (scenario, seed, scans) of each scene, in training order.
    """
    return [
        (name, seed + first + k, n_scans)
        for name, first, n_seeds, n_scans in SIM_SCENES
        for k in range(n_seeds)
    ]


def simulated_table(
    recipe: Recipe, config: Config, seed: int = 0, say: Callable[[str], None] | None = None
) -> FeatureTable | None:
    """Simulate the recipe's scenes for each of its scanners; their labelled features.

    Args:
        recipe: The recipe (its scanners and feature set).
        config: Simulation and segmentation settings.
        seed: Offset of every scene's seed.
        say: Called with a short message per scanner.

    Returns:
        One table (unknown labels dropped), or None when the recipe simulates nothing.
    """
    config = config.with_overrides("features", feature_set=recipe.feature_set)
    parts = []
    for sensor_name in recipe.sim_sensors:
        if say is not None:
            say(f"simulating {sensor_name}")
        for name, scene_seed, n_scans in training_scenes(seed):
            scenario = make_scenario(name, scene_seed, n_scans, sensor_name)
            table = recipe_rows(
                recipe, labelled_features(simulate(scenario, config.sim), config), config
            )
            parts.append(table.select(table.label >= 0))
    return FeatureTable.concatenate(parts) if parts else None


def fit_recipe_model(
    rows: FeatureTable,
    seed: int = 0,
    n_jobs: int = 1,
    params: Mapping[str, float | int] = XGBOOST_PARAMS,
    weights: Mapping[str, float] | None = None,
) -> Pipeline:
    """Fit XGBoost (default: :data:`XGBOOST_PARAMS`, depth 6, 200 trees, regularised) on rows.

    Args:
        rows: Rows; the labelled ones (0 and 1) are fitted on, unknown ones (-1) skipped.
        seed: Seed of the fit.
        n_jobs: Threads (the shipped file is fitted with one, so that it is the same every time).
        params: XGBoost's settings (a recipe's :attr:`Recipe.params`).
        weights: Weight of each row of the named recordings (:func:`recording_weights`; the
            rows of any other recording weigh 1), or None: every row weighs 1.

    Returns:
        The fitted pipeline.
    """
    from legdet.learn.datasets import xy  # noqa: PLC0415 - the training stack
    from legdet.learn.models import model_spec  # noqa: PLC0415

    spec = model_spec("xgboost")
    fitted = rows.select(rows.label != LABEL_UNKNOWN)
    X, y = xy(fitted)
    build = spec.build(seed).set_params(**_pipeline_params(params), clf__n_jobs=n_jobs)
    if not weights:
        return build.fit(X, y)
    return build.fit(X, y, clf__sample_weight=row_weights(fitted, weights))


def recording_weights(recipe: Recipe, standing: FeatureTable | None) -> dict[str, float]:
    """The weight of each recording's rows in a recipe's fits: the standing recording's.

    Args:
        recipe: The recipe (its :attr:`Recipe.standing_weight`).
        standing: The standing scanner's rows, or None (the recipe does not train on them).

    Returns:
        Recording name to weight; empty when every row weighs 1.
    """
    if standing is None or recipe.standing_weight == 1.0:
        return {}
    return dict.fromkeys(sorted(set(standing.recording.tolist())), recipe.standing_weight)


def row_weights(rows: FeatureTable, weights: Mapping[str, float]) -> NDArray[np.float64]:
    """Each row's weight: its recording's in ``weights``, 1 for a recording not named there.

    Args:
        rows: Rows.
        weights: Recording name to weight (positive and finite).

    Returns:
        One weight per row.

    Raises:
        ConfigError: If a weight is not positive and finite.
    """
    for name, w in weights.items():
        if not (math.isfinite(w) and w > 0.0):
            msg = f"weight of recording {name!r}: {w} (must be positive and finite)"
            raise ConfigError(msg)
    names, inverse = np.unique(np.asarray(rows.recording).astype(str), return_inverse=True)
    per_name = np.array([weights.get(str(n), 1.0) for n in names], dtype=np.float64)
    out: NDArray[np.float64] = per_name[inverse.reshape(-1)]
    return out


def _predictor(estimator: Pipeline) -> Predict:
    def predict(table: FeatureTable) -> NDArray[np.float64]:
        out: NDArray[np.float64] = estimator.predict_proba(table.values)[:, 1].astype(np.float64)
        return out

    return predict


Held = tuple[FeatureTable, NDArray[np.float64]]
"""Held-out negative rows and their leg probabilities."""


def choose_threshold(
    real: FeatureTable,
    extra: FeatureTable | None,
    config: Config,
    seed: int = 0,
    cap: float = PEOPLE_CAP,
    n_jobs: int = 1,
    params: Mapping[str, float | int] = XGBOOST_PARAMS,
) -> tuple[float, float]:
    """Choose a leg threshold on grouped validation inside a real training table.

    Inner fold ``j`` (of :data:`INNER_FOLDS`, at most one per negative recording) holds out
    every ``j``-th positive recording and every ``j``-th negative recording (laser) whole, as
    the outer folds of ``legdet bench real`` hold out a laser, so that the false alarms the
    threshold is held to are those of a laser the model never saw; with one negative recording
    only, its time block ``j`` instead. The model is fitted on the rest (and the extra rows:
    simulated scans, the standing scanner's background labels). Over the pooled
    held-out predictions (averaged over each recording's scans as the detector averages them,
    ``detect.history_*``), the threshold is the best F1 among those whose false people per scan
    on the held-out negatives is at most ``cap`` on every negative recording (laser).

    Args:
        real: Real rows of whole scans (positive and negative recordings; the unknown rows
            take part in the scan history, :func:`legdet.experiments.bench.real.scored`).
        extra: Rows added to every fit (never validated on), or None.
        config: Settings (its ``detect`` section pairs legs into people).
        seed: Seed of the fits.
        cap: False people per scan allowed.
        n_jobs: Threads of each fit.
        params: XGBoost's settings of the fits (:attr:`Recipe.params`).

    Returns:
        The threshold, in (0, 1], and the held-out F1 there.
    """
    return choose_thresholds(real, extra, config, seed, cap, n_jobs, params=params)[1]


def choose_thresholds(
    real: FeatureTable,
    extra: FeatureTable | None,
    config: Config,
    seed: int = 0,
    cap: float = PEOPLE_CAP,
    n_jobs: int = 1,
    coarse: Mapping[int, FeatureTable] | None = None,
    decimated: bool = False,
    at_least_recorded: bool = True,
    params: Mapping[str, float | int] = XGBOOST_PARAMS,
    weights: Mapping[str, float] | None = None,
) -> dict[int, tuple[float, float]]:
    """Choose the leg threshold at the real data's resolution and at coarser ones.

    As :func:`choose_threshold`, whose inner folds' models (fitted on ``real`` and ``extra``
    only) also predict the same held-out recordings and time blocks of each ``coarse`` table
    (the same recordings decimated, :func:`legdet.learn.positions.leg_tracker_table`); each
    table gets its own threshold by the same rule, among the candidates at or above the recorded
    resolution's threshold (unless ``at_least_recorded`` is False). The floor was added when the
    inner folds still saw every negative laser (in time blocks) and so underestimated a laser
    never seen, more so on coarser scans: with version 1 of the ``surround`` features the
    per-step thresholds of the shipped recipe (0.63 and 0.53 at 0.70 and 1.05 degrees, against
    0.761) gave 0.078 and 0.083 false people per scan on the held-out lasers (``legdet bench
    real``), against 0.032 and 0.009 at the recorded one's.

    Args:
        real: Real rows of whole scans (positive and negative recordings; the unknown rows
            take part in the scan history, :func:`legdet.experiments.bench.real.scored`).
        extra: Rows added to every fit (never validated on), or None.
        config: Settings (its ``detect`` section pairs legs into people).
        seed: Seed of the fits.
        cap: False people per scan allowed.
        n_jobs: Threads of each fit.
        coarse: Labelled rows of the same recordings by decimation factor (2, 3, ...).
        decimated: Whether each inner fold also trains on the training side of every ``coarse``
            table (the recipe's :attr:`Recipe.decimated`).
        at_least_recorded: Whether a coarser table's threshold is at least ``real``'s.
        params: XGBoost's settings of the fits (:attr:`Recipe.params`).
        weights: Weights of the rows of named recordings in the fits (:func:`recording_weights`).

    Returns:
        (threshold, held-out F1) by decimation factor, 1 for ``real`` itself.
    """
    groups = {1: real_groups(real)} | {k: real_groups(t) for k, t in (coarse or {}).items()}
    positives, negatives = groups[1]
    names = list(positives)
    lasers = list(negatives)
    by_laser = len(lasers) >= 2
    n_folds = min(INNER_FOLDS, len(names), len(lasers) if by_laser else INNER_FOLDS)

    def held_out(laser: str, table: FeatureTable, j: int) -> NDArray[np.bool_]:
        """Rows of a negative recording that inner fold ``j`` holds out."""
        if by_laser:
            return np.full(table.n_rows, lasers.index(laser) % n_folds == j)
        in_block: NDArray[np.bool_] = time_blocks(table, n_folds) == j
        return in_block

    pooled: dict[int, tuple[list[NDArray[np.int8]], list[NDArray[np.float64]], list[Held]]] = {
        k: ([], [], []) for k in groups
    }
    for j in range(n_folds):
        held = {name for i, name in enumerate(names) if i % n_folds == j}
        train = []
        for k_positives, k_negatives in groups.values() if decimated else [groups[1]]:
            train += [t for n, t in k_positives.items() if n not in held]
            for laser, table in k_negatives.items():
                train.append(table.select(~held_out(laser, table, j)))
        if extra is not None:
            train.append(extra)
        predict = _predictor(
            fit_recipe_model(FeatureTable.concatenate(train), seed, n_jobs, params, weights)
        )
        for k, (k_positives, k_negatives) in groups.items():
            ys, ps, held_negatives = pooled[k]
            for whole in (t for n, t in k_positives.items() if n in held):
                part, q = scored(whole, predict(whole), config.detect)
                ys.append(part.label)
                ps.append(q)
            for laser, table in k_negatives.items():
                whole = table.select(held_out(laser, table, j))
                if whole.n_rows == 0:
                    continue
                part, q = scored(whole, predict(whole), config.detect)
                ys.append(part.label)
                ps.append(q)
                held_negatives.append((part, q))

    def pick(k: int, floor: float) -> tuple[float, float]:
        ys, ps, negs = pooled[k]
        return best_threshold(np.concatenate(ys), np.concatenate(ps), negs, config, cap, floor)

    recorded = pick(1, 0.0)
    floor = recorded[0] if at_least_recorded else 0.0
    return {k: recorded if k == 1 else pick(k, floor) for k in pooled}


def best_threshold(
    y: NDArray[np.int8],
    p: NDArray[np.float64],
    held_negatives: list[Held],
    config: Config,
    cap: float,
    floor: float = 0.0,
) -> tuple[float, float]:
    """The best F1 among thresholds with at most ``cap`` false people per scan on every laser.

    Candidates are the legs' probabilities (rounded to 0.001), and ``floor``, high to low, down
    to ``floor`` or until a laser's false people per scan exceed the cap (people paired as the
    detector pairs them).

    Args:
        y: Labels (1 leg, 0 not) of the held-out rows.
        p: Their leg probabilities.
        held_negatives: The held-out negative rows and their probabilities, in parts; the parts
            of one recording (laser, its first row's) are counted together.
        config: Settings (its ``detect`` section pairs legs into people).
        cap: False people per scan allowed on each laser.
        floor: The lowest threshold allowed.

    Returns:
        The threshold (1 when none is under the cap) and the F1 there.
    """
    by_laser: dict[str, list[Held]] = {}
    for part, q in held_negatives:
        by_laser.setdefault(str(part.recording[0]) if part.n_rows else "", []).append((part, q))
    best, best_f1 = 1.0, -1.0
    candidates = np.unique(np.r_[np.round(p[y == LABEL_LEG], 3), floor])
    for t in candidates[candidates >= floor][::-1]:  # high to low: alarms only grow
        worst = max(people_per_scan(parts, float(t), config.detect) for parts in by_laser.values())
        if worst > cap:
            break
        called = p >= t
        tp = int(np.sum(called & (y == LABEL_LEG)))
        fp = int(np.sum(called & (y == LABEL_NOT_LEG)))
        fn = int(np.sum(~called & (y == LABEL_LEG)))
        f1 = 2 * tp / (2 * tp + fp + fn) if tp else 0.0
        if f1 > best_f1:
            best, best_f1 = float(t), f1
    return best, max(best_f1, 0.0)


def _fit_recipe(
    recipe: Recipe,
    real: dict[int, FeatureTable],
    extra: FeatureTable | None,
    config: Config,
    seed: int,
    weights: Mapping[str, float] | None = None,
) -> tuple[Predict, float]:
    """Fit a recipe on real rows (by decimation factor) plus extra rows; its model and threshold."""
    predict, thresholds = _fit_recipe_steps(recipe, real, extra, config, seed, weights)
    return predict, thresholds[1]


def _fit_recipe_steps(
    recipe: Recipe,
    train: dict[int, FeatureTable],
    extra: FeatureTable | None,
    config: Config,
    seed: int,
    weights: Mapping[str, float] | None = None,
) -> tuple[Predict, dict[int, float]]:
    """Fit a recipe on real rows plus extra rows; its model and a threshold per factor.

    The model is fitted on ``train[1]`` (the recordings as recorded; and the decimated tables of
    ``train`` for a recipe that trains on them, :attr:`Recipe.decimated`) and the extra rows,
    the rows of the recordings named in ``weights`` weighted so; each decimation factor of
    ``train`` gets its threshold by :func:`choose_thresholds`. A recipe that never sees real
    data is fitted on the extra rows alone, at :data:`SIM_ONLY_THRESHOLD` for every factor.
    """
    if not recipe.uses_real:
        if extra is None:
            msg = f"recipe {recipe.name}: trains on nothing (no real data, no scanner)"
            raise DataFileError(msg)
        predict = _predictor(fit_recipe_model(extra, seed, CV_THREADS, recipe.params, weights))
        return predict, dict.fromkeys(train, SIM_ONLY_THRESHOLD)
    coarse = {k: t for k, t in train.items() if k != 1}
    chosen = choose_thresholds(
        train[1],
        extra,
        config,
        seed,
        n_jobs=CV_THREADS,
        coarse=coarse,
        decimated=recipe.decimated,
        params=recipe.params,
        weights=weights,
    )
    rows = FeatureTable.concatenate(_training_parts(recipe, train[1], coarse, extra))
    return _predictor(fit_recipe_model(rows, seed, CV_THREADS, recipe.params, weights)), {
        k: t for k, (t, _) in chosen.items()
    }


def _training_parts(
    recipe: Recipe,
    real: FeatureTable,
    coarse: Mapping[int, FeatureTable],
    extra: FeatureTable | None,
) -> list[FeatureTable]:
    """The tables a recipe's model is fitted on.

    The real rows, their decimated copies where the recipe trains on them, and the extra rows.
    """
    parts = [real]
    if recipe.decimated:
        parts += [coarse[k] for k in sorted(coarse)]
    return parts if extra is None else [*parts, extra]


def coarse_tables(folder: Path, config: Config, recipe: Recipe) -> dict[int, FeatureTable]:
    """The real recordings as coarser scanners would have seen them, whole (unknown rows too).

    Args:
        folder: The leg_tracker recordings.
        config: Segmentation and feature settings.
        recipe: The recipe (its columns: :func:`recipe_rows`).

    Returns:
        By factor of :data:`COARSE_FACTORS`: every ``k``-th beam of every scan
        (:func:`legdet.learn.positions.leg_tracker_table`).
    """
    out = {}
    for k in COARSE_FACTORS:
        table = positions.leg_tracker_table(folder, config, decimate=k)
        out[k] = recipe_rows(recipe, table, config)
    return out


def _joined(*tables: FeatureTable | None) -> FeatureTable | None:
    parts = [t for t in tables if t is not None and t.n_rows]
    return FeatureTable.concatenate(parts) if parts else None


def standing_rows(recipe: Recipe, folder: Path, config: Config) -> FeatureTable | None:
    """The standing scanner's recording labelled by its background, when the recipe uses it.

    Args:
        recipe: The recipe.
        folder: The folder of real recordings.
        config: Settings (the recipe's feature set is applied here).

    Returns:
        Every segment (labels 1, 0, -1), or None when the recipe does not use it.

    Raises:
        DataFileError: If the recipe uses it and the folder lacks :data:`STANDING_BAG`.
    """
    if not recipe.standing:
        return None
    bag = Path(folder) / STANDING_BAG
    if not bag.is_file():
        msg = f"{bag}: no such file; recipe {recipe.name} trains on this standing recording"
        raise DataFileError(msg)
    table = standing_table(bag, config.with_overrides("features", feature_set=recipe.feature_set))
    return recipe_rows(recipe, table, config)


def _labelled(table: FeatureTable | None) -> FeatureTable | None:
    return None if table is None else table.select(table.label >= 0)


def _recipe(name: str) -> Recipe:
    if name not in RECIPES:
        msg = f"no recipe {name!r}; recipes: {', '.join(RECIPES)}"
        raise DataFileError(msg)
    return RECIPES[name]


def score_recipe(
    name: str,
    folder: Path = DEFAULT_FOLDER,
    config: Config | None = None,
    *,
    seed: int = 0,
    progress: Callable[[str], None] | None = None,
    with_standing: bool = True,
    with_coarser: bool = True,
) -> tuple[Scoreboard, StandingScores | None, list[Scoreboard]]:
    """Score a recipe of :data:`RECIPES` by grouped cross-validation on real recordings.

    The leg_tracker recordings are scored by :func:`cross_validate_steps` (every fit also takes the
    recipe's simulated scans and, for a recipe that uses it, the whole standing recording).
    The standing recording (when the folder has it) is scored in two time halves: each half by
    a model whose real training data are the leg_tracker recordings and, for a recipe that
    uses it, the other half, so that no scan is tested by a model that saw it.

    Args:
        name: The recipe.
        folder: A folder of the leg_tracker layout.
        config: Settings.
        seed: Seed of the fits and the simulation.
        progress: Called with a short message before each step.
        with_standing: Whether to score the standing recording too (four more fits).
        with_coarser: Whether to score the recordings decimated to coarser scanners too (each
            fold chooses a threshold for each: about twice the time of the folds).

    The same folds also score the recordings decimated to coarser scanners
    (:data:`COARSE_FACTORS`), at the recipe's threshold for that resolution and at its own.

    Returns:
        The scoreboard of its held-out predictions, the standing recording's scores (None
        when the folder has no standing recording, or with ``with_standing`` False), and the
        coarser resolutions' scoreboards (per factor: at its threshold, at the recorded one's).

    Raises:
        DataFileError: If there is no such recipe, or the folder cannot be read.
    """
    recipe = _recipe(name)
    config = shipped_config(config)
    featured = config.with_overrides("features", feature_set=recipe.feature_set)
    if progress is not None:
        progress(f"{name}: real recordings")
    real = positions.leg_tracker_table(folder, featured)  # whole: the history needs every row
    real = recipe_rows(recipe, real, config)
    coarse = coarse_tables(folder, featured, recipe) if with_coarser or recipe.decimated else {}
    sim = simulated_table(recipe, config, seed, progress)
    standing = standing_rows(recipe, folder, config)
    extra = _joined(sim, _labelled(standing))
    weights = recording_weights(recipe, standing)
    boards = cross_validate_steps(
        f"recipe {name}",
        lambda train: _fit_recipe_steps(recipe, train, extra, config, seed, weights),
        {1: real, **coarse},
        config,
        progress,
    )
    board = boards[1][0]
    coarser = [b for k in sorted(boards) if k != 1 for b in boards[k]] if with_coarser else []
    bag = Path(folder) / STANDING_BAG
    if not with_standing or not bag.is_file():
        return board, None, coarser
    if standing is None:
        standing = recipe_rows(recipe, standing_table(bag, featured), config)
    halves = standing.scan_index >= (int(standing.scan_index.max()) + 1) // 2
    scores: StandingScores | None = None
    for half in (False, True):
        if progress is not None:
            progress(f"{name}: {STANDING_BAG}, {'second' if half else 'first'} half held out")
        tested = standing.select(halves == half)
        other = _labelled(standing.select(halves != half)) if recipe.standing else None
        trained = {1: real, **(coarse if recipe.decimated else {})}
        predict, threshold = _fit_recipe(
            recipe, trained, _joined(sim, other), config, seed, weights
        )
        p = smooth_rows(tested, predict(tested), HistorySettings.of(config.detect))
        part = standing_counts(tested, p, threshold, config.detect)
        scores = part if scores is None else scores + part
    return board, scores, coarser


def build_default_model(
    out: Path | None = None,
    *,
    folder: Path = DEFAULT_FOLDER,
    seed: int = 0,
    progress: Callable[[str], None] | None = None,
    recipe_name: str = "default",
) -> Path:
    """Train the shipped model by its recipe (or another) on all of the data and save it.

    Args:
        out: Output file (default: the package's own copy, :func:`default_model_path`).
        folder: The leg_tracker recordings.
        seed: Seed of the simulation and the fit.
        progress: Called with a short message before each step.
        recipe_name: A name of :data:`RECIPES` but ``sim`` (e.g. ``real-history``).

    Returns:
        The file written.

    Raises:
        DataFileError: If the folder of real recordings cannot be read, or the recipe is unknown.
        ConfigError: If the recipe trains on no real recordings (``sim``).
    """
    from legdet.learn.export import manifest_for, save_model  # noqa: PLC0415 - the training stack
    from legdet.learn.models import model_spec  # noqa: PLC0415
    from legdet.learn.train import FitResult  # noqa: PLC0415

    say = progress or (lambda _m: None)
    if not Path(folder).is_dir():
        msg = f"{folder}: no such folder of real recordings (the leg_tracker bags)"
        raise DataFileError(msg)
    recipe = _recipe(recipe_name)
    if not recipe.uses_real:
        msg = f"recipe {recipe.name!r} trains on no real recordings: it is scored, not built"
        raise ConfigError(msg)
    config = shipped_config()
    featured = config.with_overrides("features", feature_set=recipe.feature_set)
    say("real recordings")
    real = positions.leg_tracker_table(folder, featured)  # whole: the history needs every row
    real = recipe_rows(recipe, real, config)
    sim = simulated_table(recipe, config, seed, say)
    say("labelling the standing recording by its background")
    standing = _labelled(standing_rows(recipe, folder, config))
    extra = _joined(sim, standing)
    weights = recording_weights(recipe, standing)
    say("the real recordings decimated to coarser scanners")
    coarse = coarse_tables(folder, featured, recipe)
    say("choosing the thresholds on grouped folds")
    chosen = choose_thresholds(
        real,
        extra,
        config,
        seed,
        coarse=coarse,
        decimated=recipe.decimated,
        params=recipe.params,
        weights=weights,
    )
    threshold, inner_f1 = chosen[1]
    step = math.degrees(SENSORS[REAL_SENSOR].angle_increment)
    by_step = tuple((round(k * step, 4), t) for k, (t, _) in sorted(chosen.items()))
    labelled = real.select(real.label != LABEL_UNKNOWN)
    coarse_labelled = {k: t.select(t.label != LABEL_UNKNOWN) for k, t in coarse.items()}
    rows = FeatureTable.concatenate(_training_parts(recipe, labelled, coarse_labelled, extra))
    say(f"fitting XGBoost (depth 6, {recipe.trees} trees, regularised) on {rows.n_rows} rows")
    estimator = fit_recipe_model(rows, seed, params=recipe.params, weights=weights)
    spec = model_spec("xgboost")
    fit = FitResult(
        name=spec.name,
        label=spec.label,
        estimator=estimator,
        best_params=_pipeline_params(recipe.params),
        cv_f1=inner_f1,
        grid_size=1,
        search_rows=rows.n_rows,
        train_rows=rows.n_rows,
        seconds=0.0,  # not recorded, so that the shipped file is the same on every rebuild
    )
    increments = sorted(
        {
            round(math.degrees(SENSORS[s].angle_increment), 4)
            for s in (REAL_SENSOR, *recipe.sim_sensors)
        }
    )
    history = HistorySettings.of(config.detect)
    metrics = {
        "threshold_rule": f"best F1 with false people per scan <= {PEOPLE_CAP} on every "
        "negative laser (grouped), on probabilities averaged over the scan history",
        "scan_history": f"detect.history_scans {history.scans}, history_radius_m "
        f"{history.radius_m}, history_gap_s {history.gap_s}",
        "thresholds_by_step_rule": "the same rule on the real recordings decimated by "
        + ", ".join(str(k) for k in COARSE_FACTORS),
    }
    manifest = manifest_for(fit, rows, config, None, metrics, seed, threshold=threshold)
    described = {
        **manifest.training,
        "recipe": recipe.name,
        "real_recordings": sorted(set(labelled.recording.tolist())),
        **(
            {
                "standing_recordings": sorted(set(standing.recording.tolist())),
                "standing_weight": recipe.standing_weight,
            }
            if standing is not None
            else {}
        ),
        "decimated_factors": list(COARSE_FACTORS) if recipe.decimated else [],
        "sim_sensors": list(recipe.sim_sensors),
        "sim_scenes": [list(s) for s in SIM_SCENES] if recipe.sim_sensors else [],
        "angle_increments_deg": increments,
    }
    manifest = replace(
        manifest,
        sensor=REAL_SENSOR,
        training=described,
        thresholds_by_step=by_step,
        history_features=recipe.history_features,
        history_speed=recipe.history_speed,
    )
    out = out or default_model_path()
    return save_model(estimator, manifest, out, check_rows=rows.values[:512])
