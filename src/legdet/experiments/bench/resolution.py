"""Does a model carry to another scanner's resolution? (``legdet bench resolution``).

The issue "Real robots first" asks that a model lose at most :data:`MAX_LOSS` F1 on scans of an
angular resolution it was not trained on, and that the choice between resolution-free features
and one model per scanner class be made by measurement. This bench makes that measurement on
the simulator, where only the scanner changes:

1. The same ``random`` rooms (furniture, walkers; the paper's scenario generator) are simulated
   once per scanner of :data:`SENSORS` (0.25, 0.35, 0.5 and 1 degree a beam), with seeds for
   training and other seeds for testing.
2. For each feature set (default :data:`FEATURE_SETS`), a model (XGBoost, the paper's depth 6
   and 200 trees) is trained on each scanner's training rooms and tested on every scanner's
   test rooms, natural class distribution, leg threshold 0.5.
3. The **loss** of a model on another scanner is the F1 of the model trained on that scanner
   (the diagonal) minus its own F1 there; the worst loss over all pairs is the figure compared
   with :data:`MAX_LOSS`.
4. The same with **a threshold per resolution**, as the shipped model has
   (``thresholds_by_step``): a model fitted on the first two thirds of scanner ``i``'s training
   rooms predicts the last third of those rooms as scanner ``j`` sees them (the same rooms at
   another resolution, as the real recordings decimated), and the best F1 threshold there is
   the one the model trained on all of ``i``'s rooms uses on ``j``'s test rooms. Needs two
   training rooms or more.
5. **One scanner left out**, as the shipped model is built (it trains on several resolutions,
   the recorded one and its decimated copies): for each scanner ``j`` a model trained on the
   training rooms of every other scanner is tested on ``j``'s test rooms, against a model
   trained on every scanner's training rooms, ``j``'s included. The loss is the second's F1
   minus the first's, at threshold 0.5, and the same for PR-AUC (which no threshold moves).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from sklearn.metrics import average_precision_score, f1_score, precision_recall_curve
from sklearn.pipeline import Pipeline

from legdet.config import Config
from legdet.errors import ConfigError
from legdet.experiments.default_model import fit_recipe_model
from legdet.features.table import FeatureTable
from legdet.io.atomic import atomic_write
from legdet.sensors.laser import SENSORS as SENSOR_PRESETS
from legdet.sim.labels import labelled_features
from legdet.sim.scenarios import make_scenario
from legdet.sim.simulate import simulate

__all__ = [
    "FEATURE_SETS",
    "MAX_LOSS",
    "SENSORS",
    "ResolutionResult",
    "bench_resolution",
    "resolution_markdown",
    "write_resolution",
]

SENSORS: tuple[str, ...] = ("hokuyo_utm30lx", "leg_tracker", "sick_lms200", "rplidar_a1")
"""Scanners compared: 0.25, 0.35, 0.5 and 1 degree a beam."""

FEATURE_SETS: tuple[str, ...] = ("surround", "portable")
"""Compared by default: the shipped models' features, and the resolution-free ones."""

MAX_LOSS = 0.03
"""Largest F1 a model may lose on a resolution it was not trained on (the issue's target)."""

THRESHOLD = 0.5
"""Leg threshold of every model (simulator-trained: no real validation to choose another)."""


@dataclass(frozen=True)
class ResolutionResult:
    """F1 of models trained on one scanner and tested on each.

    Attributes:
        sensors: The scanners, in order.
        angle_steps_deg: Their angle steps (degrees).
        f1: ``f1[feature_set][i][j]``: trained on scanner ``i``, tested on scanner ``j``.
        f1_by_step: The same with the threshold chosen for scanner ``j``'s resolution on scanner
            ``i``'s validation rooms (step 4 of the module's description); empty with fewer
            than two training rooms.
        thresholds: ``thresholds[feature_set][i][j]``: those thresholds.
        f1_pooled: ``f1_pooled[feature_set][j]``: trained on every scanner, tested on ``j``.
        f1_without: ``f1_without[feature_set][j]``: trained on every scanner but ``j``.
        ap_pooled: PR-AUC of the first, ``ap_pooled[feature_set][j]``.
        ap_without: PR-AUC of the second.
        train_rows: Labelled training rows of each scanner (the first feature set's).
        test_rows: Labelled test rows of each scanner.
        rooms: (training rooms, test rooms, scans per room).
        seed: Seed of the rooms and the fits.
    """

    sensors: list[str]
    angle_steps_deg: list[float]
    f1: dict[str, list[list[float]]]
    f1_by_step: dict[str, list[list[float]]]
    thresholds: dict[str, list[list[float]]]
    f1_pooled: dict[str, list[float]]
    f1_without: dict[str, list[float]]
    ap_pooled: dict[str, list[float]]
    ap_without: dict[str, list[float]]
    train_rows: list[int]
    test_rows: list[int]
    rooms: tuple[int, int, int]
    seed: int

    def loss(self, feature_set: str, *, by_step: bool = False) -> list[list[float]]:
        """F1 lost against the model trained on the test scanner (0 on the diagonal).

        Args:
            feature_set: The feature set.
            by_step: Of :attr:`f1_by_step` (a threshold per resolution) instead of :attr:`f1`.

        Returns:
            ``loss[i][j]``, trained on ``i`` and tested on ``j``.
        """
        f1 = (self.f1_by_step if by_step else self.f1)[feature_set]
        n = len(self.sensors)
        return [[f1[j][j] - f1[i][j] for j in range(n)] for i in range(n)]

    def worst_loss(self, feature_set: str, *, by_step: bool = False) -> float:
        """The largest loss over all (trained, tested) pairs of different scanners."""
        loss = self.loss(feature_set, by_step=by_step)
        n = len(self.sensors)
        return max(loss[i][j] for i in range(n) for j in range(n) if i != j)

    def loss_left_out(self, feature_set: str, *, ap: bool = False) -> list[float]:
        """F1 (or PR-AUC) lost on each scanner when it is left out of the training rooms."""
        pooled = (self.ap_pooled if ap else self.f1_pooled)[feature_set]
        without = (self.ap_without if ap else self.f1_without)[feature_set]
        return [a - b for a, b in zip(pooled, without, strict=True)]

    def as_dict(self) -> dict[str, object]:
        """The result as plain JSON data, with each feature set's loss and worst loss."""
        data = asdict(self)
        data["loss"] = {name: self.loss(name) for name in self.f1}
        data["worst_loss"] = {name: self.worst_loss(name) for name in self.f1}
        data["worst_loss_by_step"] = {
            name: self.worst_loss(name, by_step=True) for name in self.f1_by_step
        }
        data["loss_left_out"] = {name: self.loss_left_out(name) for name in self.f1_pooled}
        data["worst_loss_left_out"] = {
            name: max(self.loss_left_out(name)) for name in self.f1_pooled
        }
        data["max_loss"] = MAX_LOSS
        return data


def _rooms(
    sensor: str, seeds: range, n_scans: int, configs: dict[str, Config]
) -> dict[str, list[FeatureTable]]:
    """Simulate rooms seen by one scanner; labelled rows of each room per feature set."""
    parts: dict[str, list[FeatureTable]] = {name: [] for name in configs}
    sim = next(iter(configs.values())).sim  # the feature set is all that differs
    for seed in seeds:
        recording = simulate(make_scenario("random", seed, n_scans, sensor), sim)
        for name, config in configs.items():
            table = labelled_features(recording, config)
            parts[name].append(table.select(table.label >= 0))
    return parts


def _best_f1_threshold(y: NDArray[np.int8], p: NDArray[np.float64]) -> float:
    """The threshold of the best F1 over the precision-recall curve (0.5 without legs)."""
    if not np.any(y == 1):
        return THRESHOLD
    precision, recall, thresholds = precision_recall_curve(y, p)
    f1 = 2 * precision[:-1] * recall[:-1] / np.maximum(precision[:-1] + recall[:-1], 1e-12)
    return float(thresholds[int(np.argmax(f1))])


def _scores(model: Pipeline, table: FeatureTable) -> tuple[float, float]:
    """F1 at :data:`THRESHOLD` and PR-AUC (average precision) of a model on labelled rows."""
    p = model.predict_proba(table.values)[:, 1]
    f1 = float(f1_score(table.label, p >= THRESHOLD, zero_division=0))
    ap = float(average_precision_score(table.label, p)) if np.any(table.label == 1) else 0.0
    return f1, ap


def bench_resolution(
    config: Config | None = None,
    *,
    train_rooms: int = 24,
    test_rooms: int = 12,
    scans: int = 40,
    seed: int = 0,
    sensors: tuple[str, ...] = SENSORS,
    feature_sets: tuple[str, ...] = FEATURE_SETS,
    progress: Callable[[str], None] | None = None,
) -> ResolutionResult:
    """Train on each scanner's simulated rooms, test on every scanner's; F1 of each pair.

    Args:
        config: Simulation and segmentation settings (the feature set is set here).
        train_rooms: Rooms (seeds) simulated for training, per scanner.
        test_rooms: Other rooms simulated for testing, per scanner.
        scans: Scans per room.
        seed: First room seed; the fits are seeded with it too.
        sensors: Scanner presets compared (at least two).
        feature_sets: Feature sets compared (at least one, each registered).
        progress: Called with a short message before each step.

    Returns:
        The F1 matrix of each feature set.
    """
    if len(sensors) < 2:
        msg = f"bench resolution: {len(sensors)} scanner(s) given; compare at least two"
        raise ConfigError(msg)
    unknown = [s for s in sensors if s not in SENSOR_PRESETS]
    if unknown:
        presets = ", ".join(SENSOR_PRESETS)
        msg = f"bench resolution: no sensor preset {unknown[0]!r}; presets: {presets}"
        raise ConfigError(msg)
    if not feature_sets:
        msg = "bench resolution: no feature set given"
        raise ConfigError(msg)
    config = config or Config()
    configs = {name: config.with_overrides("features", feature_set=name) for name in feature_sets}
    rooms: dict[str, dict[str, list[FeatureTable]]] = {}
    test: dict[str, dict[str, FeatureTable]] = {}
    for sensor in sensors:
        if progress is not None:
            progress(f"simulating {sensor}")
        rooms[sensor] = _rooms(sensor, range(seed, seed + train_rooms), scans, configs)
        first_test = seed + train_rooms
        tested = _rooms(sensor, range(first_test, first_test + test_rooms), scans, configs)
        test[sensor] = {name: FeatureTable.concatenate(t) for name, t in tested.items()}
    train = {
        sensor: {name: FeatureTable.concatenate(t) for name, t in by_set.items()}
        for sensor, by_set in rooms.items()
    }
    n_fit = train_rooms - max(1, train_rooms // 3)  # the rest validates the thresholds
    f1: dict[str, list[list[float]]] = {}
    f1_by_step: dict[str, list[list[float]]] = {}
    chosen: dict[str, list[list[float]]] = {}
    pooled_f1: dict[str, list[float]] = {}
    without_f1: dict[str, list[float]] = {}
    pooled_ap: dict[str, list[float]] = {}
    without_ap: dict[str, list[float]] = {}
    for name in feature_sets:
        rows, rows_by_step, threshold_rows = [], [], []
        for sensor in sensors:
            if progress is not None:
                progress(f"{name}: training on {sensor}")
            model = fit_recipe_model(train[sensor][name], seed, n_jobs=2)
            thresholds = [THRESHOLD] * len(sensors)
            if n_fit >= 1:
                fitted = FeatureTable.concatenate(rooms[sensor][name][:n_fit])
                validator = fit_recipe_model(fitted, seed, n_jobs=2)
                for j, other in enumerate(sensors):
                    held = FeatureTable.concatenate(rooms[other][name][n_fit:])
                    q = validator.predict_proba(held.values)[:, 1].astype(np.float64)
                    thresholds[j] = _best_f1_threshold(held.label, q)
            row, row_by_step = [], []
            for j, other in enumerate(sensors):
                table = test[other][name]
                p = model.predict_proba(table.values)[:, 1]
                row.append(float(f1_score(table.label, p >= THRESHOLD, zero_division=0)))
                row_by_step.append(
                    float(f1_score(table.label, p >= thresholds[j], zero_division=0))
                )
            rows.append(row)
            rows_by_step.append(row_by_step)
            threshold_rows.append(thresholds)
        f1[name] = rows
        if n_fit >= 1:
            f1_by_step[name] = rows_by_step
            chosen[name] = threshold_rows
        if progress is not None:
            progress(f"{name}: leaving one scanner out")
        everyone = fit_recipe_model(
            FeatureTable.concatenate([train[s][name] for s in sensors]), seed, n_jobs=2
        )
        pooled = [_scores(everyone, test[s][name]) for s in sensors]
        without = []
        for j, left_out in enumerate(sensors):
            others = [train[s][name] for k, s in enumerate(sensors) if k != j]
            model = fit_recipe_model(FeatureTable.concatenate(others), seed, n_jobs=2)
            without.append(_scores(model, test[left_out][name]))
        pooled_f1[name], pooled_ap[name] = [a for a, _ in pooled], [b for _, b in pooled]
        without_f1[name], without_ap[name] = [a for a, _ in without], [b for _, b in without]
    first_set = feature_sets[0]
    return ResolutionResult(
        sensors=list(sensors),
        angle_steps_deg=[
            round(math.degrees(SENSOR_PRESETS[s].angle_increment), 4) for s in sensors
        ],
        f1=f1,
        f1_by_step=f1_by_step,
        thresholds=chosen,
        f1_pooled=pooled_f1,
        f1_without=without_f1,
        ap_pooled=pooled_ap,
        ap_without=without_ap,
        train_rows=[train[s][first_set].n_rows for s in sensors],
        test_rows=[test[s][first_set].n_rows for s in sensors],
        rooms=(train_rooms, test_rooms, scans),
        seed=seed,
    )


def resolution_markdown(result: ResolutionResult) -> str:
    """Render the F1 matrices and the worst loss of each feature set as Markdown."""
    steps = [
        f"{s} ({d:g} deg)" for s, d in zip(result.sensors, result.angle_steps_deg, strict=True)
    ]
    lines = []
    for name, f1 in result.f1.items():
        lines += [
            f"**{name}** features: F1 trained on (row) and tested on (column), threshold "
            f"{THRESHOLD}",
            "",
            "| trained on | " + " | ".join(steps) + " |",
            "|---|" + "---:|" * len(steps),
        ]
        lines += [
            f"| {steps[i]} | " + " | ".join(f"{v:.3f}" for v in row) + " |"
            for i, row in enumerate(f1)
        ]
        worst = result.worst_loss(name)
        verdict = "met" if worst <= MAX_LOSS else "NOT met"
        lines += [
            "",
            f"Worst F1 lost on another resolution: {worst:.3f} ({verdict}, target <= {MAX_LOSS}).",
            "",
        ]
        if name in result.f1_by_step:
            lines += [
                f"**{name}** features, a threshold per resolution (chosen on the training "
                "rooms' last third as the tested scanner sees them):",
                "",
                "| trained on | " + " | ".join(steps) + " |",
                "|---|" + "---:|" * len(steps),
            ]
            lines += [
                f"| {steps[i]} | "
                + " | ".join(
                    f"{v:.3f} ({t:.2f})"
                    for v, t in zip(row, result.thresholds[name][i], strict=True)
                )
                + " |"
                for i, row in enumerate(result.f1_by_step[name])
            ]
            worst = result.worst_loss(name, by_step=True)
            verdict = "met" if worst <= MAX_LOSS else "NOT met"
            lines += [
                "",
                f"Worst F1 lost on another resolution, a threshold per resolution: {worst:.3f} "
                f"({verdict}, target <= {MAX_LOSS}).",
                "",
            ]
    for name in result.f1_pooled:
        lost, lost_ap = result.loss_left_out(name), result.loss_left_out(name, ap=True)
        lines += [
            f"**{name}** features, one scanner left out: trained on every scanner's rooms, and "
            "on every scanner's but the tested one (threshold 0.5)",
            "",
            "| tested on | F1, all trained on | F1, it left out | F1 lost "
            "| PR-AUC, all | PR-AUC, it left out | PR-AUC lost |",
            "|---|---:|---:|---:|---:|---:|---:|",
        ]
        lines += [
            f"| {steps[j]} | {result.f1_pooled[name][j]:.3f} | {result.f1_without[name][j]:.3f} "
            f"| {lost[j]:+.3f} | {result.ap_pooled[name][j]:.3f} | "
            f"{result.ap_without[name][j]:.3f} | {lost_ap[j]:+.3f} |"
            for j in range(len(steps))
        ]
        worst = max(lost)
        verdict = "met" if worst <= MAX_LOSS else "NOT met"
        lines += [
            "",
            f"Worst F1 lost on a resolution left out: {worst:.3f} ({verdict}, target <= "
            f"{MAX_LOSS}).",
            "",
        ]
    train_rooms, test_rooms, scans = result.rooms
    lines.append(
        f"{train_rooms} training and {test_rooms} test rooms of {scans} scans per scanner "
        f"(seed {result.seed}); labelled test rows: "
        + ", ".join(f"{s} {n}" for s, n in zip(result.sensors, result.test_rows, strict=True))
        + "."
    )
    return "\n".join(lines) + "\n"


def write_resolution(result: ResolutionResult, out: Path) -> Path:
    """Write the result as JSON, atomically.

    Args:
        result: The result.
        out: The JSON file.

    Returns:
        The path written.
    """
    with atomic_write(out) as tmp:
        tmp.write_text(json.dumps(result.as_dict(), indent=2), encoding="utf-8")
    return out
