"""The default model that ships with the package, and the recipes behind it."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from unittest.mock import ANY

import numpy as np
import pytest

from legdet.config import Config
from legdet.detect.history import model_rows
from legdet.errors import ConfigError, DataFileError
from legdet.experiments import default_model
from legdet.experiments.bench.real import STANDING_BAG
from legdet.experiments.default_model import (
    COARSE_FACTORS,
    HISTORY_FEATURE_SCANS,
    HISTORY_SPEED_SCANS,
    PEOPLE_CAP,
    RECIPES,
    SIM_SENSORS,
    STANDING_WEIGHT,
    XGBOOST_PARAMS,
    best_threshold,
    build_default_model,
    choose_threshold,
    choose_thresholds,
    fit_recipe_model,
    recording_weights,
    row_weights,
)
from legdet.features import feature_set
from legdet.features.table import FeatureTable
from legdet.learn.datasets import labelled, xy
from legdet.learn.evaluate import evaluate
from legdet.learn.export import manifest_for, save_model
from legdet.learn.train import FitResult
from legdet.model.default import default_model_path, load_default_model
from legdet.sensors.laser import SENSORS
from legdet.sim.labels import labelled_features
from legdet.sim.scenarios import make_scenario
from legdet.sim.simulate import simulate


def test_the_default_model_ships_and_describes_itself() -> None:
    assert default_model_path().is_file()
    model = load_default_model()
    manifest = model.manifest
    assert manifest.model_name == "xgboost"
    assert manifest.feature_set == "surround"  # portable, the neighbours and the profile
    assert manifest.columns == feature_set("surround").columns
    assert manifest.history_features == 0  # one scan's features: they carry to other scanners
    assert manifest.sensor == "leg_tracker"  # the real scanner; portable: warned by resolution
    params = XGBOOST_PARAMS | {"n_estimators": RECIPES["default"].trees}
    assert manifest.hyper_parameters == {f"clf__{k}": v for k, v in params.items()}
    assert 0.0 < manifest.threshold <= 1.0
    training = manifest.training
    assert training["recipe"] == "default"
    assert training["sim_sensors"] == list(RECIPES["default"].sim_sensors)
    assert 0.3516 in training["angle_increments_deg"]
    assert len(training["real_recordings"]) == 9  # six positive bags, three negative lasers
    assert all(name in training["recordings"] for name in training["real_recordings"])
    # the second scanner, labelled by its background, and the coarser copies of the first
    assert training["standing_recordings"] == [f"{STANDING_BAG}:/scan"]
    assert training["standing_weight"] == STANDING_WEIGHT == 0.5  # its labels: its background
    assert training["decimated_factors"] == list(COARSE_FACTORS)
    steps = [step for step, _ in manifest.thresholds_by_step]
    assert steps == sorted(steps)
    assert len(steps) == 1 + len(COARSE_FACTORS)


def test_the_recipes_name_the_shipped_one_and_its_alternatives() -> None:
    assert set(RECIPES) >= {"default", "real+sim", "sim"}
    default = RECIPES["default"]
    assert default.feature_set == "surround"
    assert default.uses_real
    assert default.sim_sensors == ()  # simulated scans lower the real scores today
    assert default.standing  # a second scanner's legs: the demo bag's walkers are found
    assert default.decimated  # the coarser copies: thresholds that carry to coarser scanners
    assert default.trees == 400  # the other recipes keep XGBOOST_PARAMS' 200
    assert default.params == XGBOOST_PARAMS | {"n_estimators": 400}
    shipped = {"default", "default-unweighted"}
    assert all(r.params == XGBOOST_PARAMS for r in RECIPES.values() if r.name not in shipped)
    # the standing recording's rows weigh half; the shipped recipe before weighed them as hand
    # labels
    assert default.standing_weight == STANDING_WEIGHT
    assert RECIPES["default-unweighted"] == replace(
        default, name="default-unweighted", description=ANY, standing_weight=1.0
    )
    assert all(r.standing_weight == 1.0 for r in RECIPES.values() if r.name != "default")
    # the shipped recipe before, on the features before
    assert RECIPES["real-context+standing+decimated"] == replace(
        default,
        name="real-context+standing+decimated",
        description=ANY,
        feature_set="context",
        trees=200,
        standing_weight=1.0,
    )
    assert RECIPES["real-context+standing"] == replace(
        RECIPES["real-context+standing+decimated"],
        name="real-context+standing",
        description=ANY,
        decimated=False,
    )
    assert not RECIPES["real-context"].standing
    assert not RECIPES["real-surround"].standing
    assert RECIPES["real-surround"].feature_set == "surround"
    decimated = {"default", "default-unweighted", "real-context+standing+decimated"}
    assert all(not r.decimated for r in RECIPES.values() if r.name not in decimated)
    assert RECIPES["real-portable"].feature_set == "portable"  # the shipped recipe before
    assert RECIPES["real+standing"].standing
    assert RECIPES["real+sim"].sim_sensors == SIM_SENSORS
    steps = sorted(np.degrees(SENSORS[s].angle_increment) for s in SIM_SENSORS)
    assert steps[0] <= 0.25 + 1e-9
    assert steps[-1] >= 1.0 - 1e-9  # the scanners span 0.25 to 1 degree a beam
    assert not RECIPES["sim"].uses_real
    assert RECIPES["real-history"].history_features == HISTORY_FEATURE_SCANS == 8
    assert all(r.history_features == 0 for r in RECIPES.values() if r.name != "real-history")
    assert RECIPES["real-speed"].history_speed == HISTORY_SPEED_SCANS == 8
    assert all(r.history_speed == 0 for r in RECIPES.values() if r.name != "real-speed")


def test_a_model_is_built_only_by_a_recipe_of_real_recordings(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="recipe 'sim' trains on no real recordings"):
        build_default_model(tmp_path / "m.legdet.onnx", folder=tmp_path, recipe_name="sim")
    recipes = "recipes: default, default-unweighted, real-surround, real-context\\+standing"
    with pytest.raises(DataFileError, match=f"no recipe 'nope'; {recipes}"):
        build_default_model(tmp_path / "m.legdet.onnx", folder=tmp_path, recipe_name="nope")
    assert not (tmp_path / "m.legdet.onnx").exists()


def test_the_threshold_keeps_the_validation_false_people_under_the_cap(
    real_like_table: FeatureTable,
) -> None:
    table = labelled(real_like_table)
    config = Config()
    strict, strict_f1 = choose_threshold(table, None, config, cap=0.0)
    loose, loose_f1 = choose_threshold(table, None, config, cap=10.0)
    assert 0.0 < loose <= strict <= 1.0
    assert 0.0 <= strict_f1 <= loose_f1 <= 1.0  # the cap only removes thresholds
    # under the target (0.05), which the held-out lasers must meet: the inner folds hold out
    # whole lasers, so their estimate is that of a laser never seen
    assert PEOPLE_CAP == 0.04


def test_the_inner_folds_hold_out_whole_lasers(
    real_like_table: FeatureTable, monkeypatch: pytest.MonkeyPatch
) -> None:
    # As the outer folds of legdet bench real: a laser a fold is validated on is never in its fit.
    fitted: list[set[str]] = []

    class Logistic:
        def predict_proba(self, values: np.ndarray) -> np.ndarray:
            p = 1.0 / (1.0 + np.exp(-8.0 * (values[:, 0] - 0.5)))
            return np.column_stack([1.0 - p, p])

    def fit(rows: FeatureTable, *args: object, **kwargs: object) -> Logistic:
        fitted.append(set(rows.recording.tolist()))
        return Logistic()

    monkeypatch.setattr(default_model, "fit_recipe_model", fit)
    table = labelled(real_like_table)
    lasers = sorted({r for r in table.recording.tolist() if r.startswith("negative")})
    assert len(lasers) == 3
    choose_thresholds(table, None, Config())
    assert len(fitted) == 3  # one inner fold per laser (and per third of the positives)
    for j, seen in enumerate(fitted):
        assert lasers[j] not in seen
        assert set(lasers) - {lasers[j]} <= seen
    # with one negative recording only, its time blocks take turns instead
    fitted.clear()
    one = table.select(~np.isin(table.recording, lasers[1:]))
    choose_thresholds(one, None, Config())
    assert len(fitted) == 3
    assert all(lasers[0] in seen for seen in fitted)


def _negatives(recording: str, n_scans: int, p_pair: float) -> FeatureTable:
    """Two rows a scan 0.3 m apart (a person if both are legs), of probability ``p_pair``."""
    n = 2 * n_scans
    return FeatureTable(
        feature_set="test",
        columns=("a",),
        values=np.zeros((n, 1)),
        source=np.full(n, "bag"),
        recording=np.full(n, recording),
        scan_index=np.repeat(np.arange(n_scans), 2),
        segment_index=np.tile(np.arange(2), n_scans),
        stamp=np.repeat(np.arange(n_scans) * 0.1, 2),
        x=np.tile([2.0, 2.3], n_scans),
        y=np.zeros(n),
        range=np.full(n, 2.0),
        label=np.zeros(n, np.int8),
    )


def test_the_cap_holds_on_every_laser_not_only_on_all_of_them_pooled() -> None:
    noisy = _negatives("bag:/rear_scan", 10, 0.8)  # a person in every scan at thresholds <= 0.8
    quiet = _negatives("bag:/left_scan", 90, 0.1)
    y = np.r_[np.ones(100, np.int8), noisy.label, quiet.label]
    p_noisy, p_quiet = np.full(noisy.n_rows, 0.8), np.full(quiet.n_rows, 0.1)
    p = np.r_[[0.9] * 50, [0.7] * 50, p_noisy, p_quiet]
    first = np.arange(noisy.n_rows) < 10  # the rear laser in two parts (two inner folds)
    held = [(noisy.select(first), p_noisy[:10]), (noisy.select(~first), p_noisy[10:])]
    held.append((quiet, p_quiet))
    # pooled, 10 people in 100 scans (0.1) would pass a cap of 0.2 at 0.7; the rear laser has 1.0
    assert best_threshold(y, p, held, Config(), cap=0.2)[0] == 0.9
    assert best_threshold(y, p, held, Config(), cap=1.0)[0] == 0.7  # every laser under it
    # not below a floor: the best F1 above 0.75 is at 0.9 (0.75 itself calls no more legs)
    assert best_threshold(y, p, held, Config(), cap=1.0, floor=0.75) == (0.9, 2 / 3)
    assert best_threshold(y, p, held, Config(), cap=1.0, floor=0.7)[0] == 0.7


def test_each_coarser_table_gets_its_threshold_by_the_same_rule(
    real_like_table: FeatureTable,
) -> None:
    table = labelled(real_like_table)
    config = Config()
    alike = choose_thresholds(table, None, config, coarse={2: table})
    assert alike[2] == alike[1] == choose_threshold(table, None, config)  # the same rows
    shifted = replace(table, values=table.values * np.float32(0.5))  # legs look less like legs
    chosen = choose_thresholds(table, None, config, coarse={2: shifted}, at_least_recorded=False)
    assert chosen[1] == alike[1]
    assert chosen[2][0] < chosen[1][0]
    # by default a coarser step's threshold is never below the recorded one's
    floored = choose_thresholds(table, None, config, coarse={2: shifted})
    assert floored[1] == alike[1]
    assert floored[2][0] >= floored[1][0]


def test_training_on_the_coarser_copies_makes_their_legs_familiar(
    real_like_table: FeatureTable,
) -> None:
    table = labelled(real_like_table)
    config = Config()
    shifted = replace(table, values=table.values * np.float32(0.5))  # a coarser scanner's legs
    plain = choose_thresholds(table, None, config, coarse={2: shifted}, at_least_recorded=False)
    trained = choose_thresholds(
        table, None, config, coarse={2: shifted}, decimated=True, at_least_recorded=False
    )
    # trained on the shifted copies too (of the inner folds' training side), the held-out shifted
    # legs get probabilities nearer the recorded ones': their threshold is higher
    assert trained[2][0] > plain[2][0]
    assert trained[1][1] > 0.8  # and the recorded scans still separate
    assert trained[2][1] > 0.8


def test_a_recording_s_weight_tips_the_fit_where_the_labels_disagree(
    real_like_table: FeatureTable,
) -> None:
    # the same segments labelled legs by hand and not legs by a background: the fit follows
    # the weights, as a weighted mean of the labels
    rows = labelled(real_like_table)
    rows = rows.select(np.arange(rows.n_rows) < 120)
    n = rows.n_rows
    hand = replace(rows, label=np.ones(n, np.int8), recording=np.array(["hand"] * n))
    background = replace(hand, label=np.zeros(n, np.int8), recording=np.array(["bg"] * n))
    both = FeatureTable.concatenate([hand, background])
    params = XGBOOST_PARAMS | {"n_estimators": 60, "learning_rate": 0.3}

    def mean_probability(weights: dict[str, float] | None) -> float:
        model = fit_recipe_model(both, params=params, weights=weights)
        return float(model.predict_proba(rows.values)[:, 1].mean())

    assert mean_probability(None) == pytest.approx(0.5, abs=0.02)
    assert mean_probability({"bg": 0.25}) == pytest.approx(0.8, abs=0.03)  # 1 / (1 + 0.25)
    assert mean_probability({"bg": 4.0}) == pytest.approx(0.2, abs=0.03)
    assert mean_probability({"nobody": 4.0}) == pytest.approx(0.5, abs=0.02)


def test_the_weights_are_the_standing_recording_s_and_must_be_positive(
    real_like_table: FeatureTable,
) -> None:
    rows = labelled(real_like_table)
    names = sorted(set(rows.recording.tolist()))
    assert recording_weights(RECIPES["default"], None) == {}  # nothing to weigh
    assert recording_weights(RECIPES["default-unweighted"], rows) == {}  # all weigh 1
    assert recording_weights(RECIPES["default"], rows) == dict.fromkeys(names, STANDING_WEIGHT)
    w = row_weights(rows, {names[0]: 0.5})
    assert w.shape == (rows.n_rows,)
    np.testing.assert_array_equal(w, np.where(rows.recording == names[0], 0.5, 1.0))
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ConfigError, match=f"weight of recording '{names[0]}': {bad}"):
            row_weights(rows, {names[0]: bad})


def test_a_recipe_fit_is_the_same_file_every_time(
    real_like_table: FeatureTable, tmp_path: Path
) -> None:
    table = replace(labelled(real_like_table), metadata={"feature_set_version": "1"})
    files = []
    for k in range(2):
        estimator = fit_recipe_model(table, seed=0)
        fit = FitResult(
            "xgboost", "XGBoost", estimator, {}, 0.0, 1, table.n_rows, table.n_rows, 0.0
        )
        manifest = manifest_for(fit, table, Config(), None, {}, 0, threshold=0.5)
        files.append(save_model(estimator, manifest, tmp_path / f"m{k}").read_bytes())
    assert files[0] == files[1]


def test_the_default_model_finds_simulated_legs_of_several_scanners() -> None:
    model = load_default_model()
    config = Config().with_overrides("features", feature_set=model.manifest.feature_set)
    for sensor_name in ("sick_lms200", "rplidar_a2"):
        tables = [
            labelled_features(
                simulate(make_scenario(name, 99, 40, sensor_name), config.sim), config
            )
            for name in ("group", "random")
        ]
        whole = model_rows(
            FeatureTable.concatenate(tables), model.manifest.history_features, config.detect
        )
        table = labelled(whole)
        X, y = xy(table)
        proba = model.predict_proba(X)
        assert np.all((proba >= 0.0) & (proba <= 1.0))
        metrics = evaluate(y, proba, table.range, model.manifest.threshold)
        assert metrics.roc_auc is not None
        # trained on real scans: simulated legs rank well but are rounder than real ones, and
        # the simulated rooms' surroundings are not real ones. Version 2 of the profile, 6 m
        # across, ranks the real legs far better and these worse: 0.71 on the LMS200, 0.92 on
        # the RPLIDAR (version 1, 1.6 m across: 0.88 and 0.93; the one-segment model before the
        # neighbours: 0.91 and 0.92). The bar is what a model that still finds simulated legs
        # clears, well above chance.
        assert metrics.roc_auc > 0.68, sensor_name


def test_a_recipe_of_the_standing_recording_needs_it(tmp_path: Path) -> None:
    import pytest

    from legdet.errors import DataFileError
    from legdet.experiments.default_model import standing_rows

    assert standing_rows(RECIPES["real-portable"], tmp_path, Config()) is None  # not read
    for name in ("default", "real+standing"):
        with pytest.raises(DataFileError, match=r"environment\.bag: no such file"):
            standing_rows(RECIPES[name], tmp_path, Config())
