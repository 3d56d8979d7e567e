"""How far the simulator is from real scans (``legdet bench realism``): a domain classifier's AUC.

A small gradient-boosted model (XGBoost, depth 4, 100 trees) on the ``combined`` features tries to
tell simulated segments from real ones; its stratified 5-fold cross-validated ROC-AUC is the gap:
0.5 means the two cannot be told apart, 1 that every segment gives itself away. Two gaps:

* **legs**: the hand-labelled legs of the leg_tracker positive bags against the legs (label 1) of
  the ``group`` and ``random`` scenes simulated with the same scanner (``leg_tracker`` preset);
* **clutter**: every segment of ``negative_2.bag`` (nobody present; its three lasers) against the
  non-leg segments (label 0) of ``random`` rooms with furniture, same scanner.

Range is taken out first (:func:`legdet.experiments.bench.domain.range_weights`): both sides
are cut into 0.5 m range bands and weighted so that each band has the same total weight on both
sides (bands one side lacks get weight 0), so where the segments lie cannot give the simulator
away, only their shape. Each feature alone is scored the same way (weighted ROC-AUC as a
sim-vs-real score, max(AUC, 1 - AUC)), which says which feature gives the simulator away.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from legdet.config import Config
from legdet.errors import FeatureError
from legdet.experiments.bench.domain import (
    N_FOLDS,
    RANGE_BAND_M,
    DomainGap,
    DomainSample,
    measure_gap,
)
from legdet.features.table import LABEL_LEG, LABEL_NOT_LEG, FeatureTable
from legdet.io.atomic import atomic_write
from legdet.learn.positions import leg_tracker_table
from legdet.plot.realism import plot_feature_histograms
from legdet.sim.labels import labelled_features
from legdet.sim.scenarios import make_scenario
from legdet.sim.simulate import simulate

__all__ = [
    "CLUTTER_SCENES",
    "FEATURE_SET",
    "LEG_SCENES",
    "SENSOR",
    "TARGETS",
    "RealismResult",
    "bench_realism",
    "realism_markdown",
    "simulated_table",
    "write_realism",
]

FEATURE_SET = "combined"
"""Features the domain classifier sees (paper + Leigh et al., 20 columns)."""

SENSOR = "leg_tracker"
"""Sensor preset of the simulated scans: the geometry of the real recordings."""

SCANS_PER_SEED = 50
"""Scans simulated from each seed of a scene (more seeds: more varied rooms and people)."""

LEG_SCENES = ("group", "random")
"""Scenes whose legs (label 1) are compared with the real legs."""

CLUTTER_SCENES = ("random",)
"""Scenes whose non-leg segments (label 0) are compared with ``negative_2.bag``."""

TARGETS: dict[str, float] = {"legs": 0.65, "clutter": 0.70}
"""The issue's targets: domain classifier ROC-AUC at most this, per comparison."""

NEGATIVE_PREFIX = "negative_2"
"""Recordings of the real table whose every segment is clutter (nobody present)."""


def simulated_table(
    scenes: tuple[str, ...], n_scans: int, seed: int, config: Config
) -> FeatureTable:
    """Simulate scenes with the leg_tracker scanner and label their segments.

    Each scene gets ``n_scans`` scans, :data:`SCANS_PER_SEED` from each of the seeds
    ``seed * 1000 + i`` (varied rooms and people).

    Args:
        scenes: Scenario names.
        n_scans: Scans per scene, > 0.
        seed: Base seed.
        config: Sensor model, segmentation and feature settings.

    Returns:
        The labelled rows of every scene.

    Raises:
        FeatureError: If ``n_scans`` is not positive.
    """
    if n_scans <= 0:
        msg = f"simulated_table: n_scans is {n_scans}; expected > 0"
        raise FeatureError(msg)
    tables = []
    for name in scenes:
        done, i = 0, 0
        while done < n_scans:
            count = min(SCANS_PER_SEED, n_scans - done)
            scenario = make_scenario(name, seed * 1000 + i, count, SENSOR)
            tables.append(labelled_features(simulate(scenario, config.sim), config))
            done, i = done + count, i + 1
    return FeatureTable.concatenate(tables)


@dataclass(frozen=True)
class RealismResult:
    """The two gaps between the simulator and the real leg_tracker recordings.

    Attributes:
        legs: Simulated legs against the hand-labelled real legs.
        clutter: Simulated non-legs of furnished rooms against ``negative_2.bag``.
        n_scans: Scans simulated per scene.
        seed: Base seed of the scenes, the folds and the classifier.
        folder: The folder of real recordings.
    """

    legs: DomainGap
    clutter: DomainGap
    n_scans: int
    seed: int
    folder: str

    def as_dict(self) -> dict[str, object]:
        """Every figure, JSON-ready."""
        return {
            "feature_set": FEATURE_SET,
            "sensor": SENSOR,
            "range_band_m": RANGE_BAND_M,
            "n_scans": self.n_scans,
            "seed": self.seed,
            "folder": self.folder,
            "leg_scenes": list(LEG_SCENES),
            "clutter_scenes": list(CLUTTER_SCENES),
            "legs": self.legs.as_dict(),
            "clutter": self.clutter.as_dict(),
        }


def bench_realism(folder: Path, n_scans: int, seed: int, config: Config) -> RealismResult:
    """Measure how far simulated legs and clutter are from the real leg_tracker recordings.

    Args:
        folder: The leg_tracker bags (:func:`legdet.learn.positions.leg_tracker_table`).
        n_scans: Scans simulated per scene.
        seed: Base seed of the scenes, the folds and the classifier.
        config: Settings; its feature set is replaced by :data:`FEATURE_SET`.

    Returns:
        The two gaps.

    Raises:
        DataFileError: If the folder is not of the leg_tracker layout or a bag cannot be read.
        FeatureError: If a comparison has fewer than 5 rows on a side in shared range bands.
    """
    config = config.with_overrides("features", feature_set=FEATURE_SET)
    real = leg_tracker_table(Path(folder), config)
    is_negative = np.char.startswith(real.recording.astype(str), NEGATIVE_PREFIX)
    real_legs = real.select(~is_negative & (real.label == LABEL_LEG))
    real_clutter = real.select(is_negative)
    sim_legs = simulated_table(LEG_SCENES, n_scans, seed, config)
    sim_clutter = simulated_table(CLUTTER_SCENES, n_scans, seed, config)
    legs = DomainSample.of(sim_legs.select(sim_legs.label == LABEL_LEG), real_legs, RANGE_BAND_M)
    clutter = DomainSample.of(
        sim_clutter.select(sim_clutter.label == LABEL_NOT_LEG), real_clutter, RANGE_BAND_M
    )
    return RealismResult(
        legs=measure_gap("legs", legs, TARGETS["legs"], seed),
        clutter=measure_gap("clutter", clutter, TARGETS["clutter"], seed),
        n_scans=n_scans,
        seed=seed,
        folder=str(folder),
    )


def realism_markdown(result: RealismResult, top: int = 5) -> str:
    """Render the gaps as Markdown: the domain classifier, then the most telling features.

    Args:
        result: The gaps.
        top: Features listed per comparison.

    Returns:
        Two tables and a note on the method.
    """
    gaps = (result.legs, result.clutter)
    lines = [
        "| compared | simulated | real | range (m) | domain ROC-AUC | folds | target |",
        "|---|---:|---:|---|---:|---|---|",
    ]
    for g in gaps:
        folds = ", ".join(f"{a:.3f}" for a in g.fold_aucs)
        lo, hi = g.range_span_m
        lines.append(
            f"| {g.name} | {g.n_sim} of {g.n_sim_all} | {g.n_real} of {g.n_real_all} | "
            f"{lo:.1f}-{hi:.1f} | {g.auc:.3f} | {folds} | <= {g.target} "
            f"{'met' if g.is_met else 'NOT met'} |"
        )
    for g in gaps:
        lines += [
            "",
            f"| {g.name}: feature | ROC-AUC alone | simulated median | real median |",
            "|---|---:|---:|---:|",
        ]
        lines += [
            f"| {f.name} | {f.auc:.3f} | {f.sim_median:.4g} | {f.real_median:.4g} |"
            for f in g.features[:top]
        ]
    lines += [
        "",
        f"Domain classifier: XGBoost (depth 4, 100 trees) on the {FEATURE_SET} features, "
        f"stratified {N_FOLDS}-fold ROC-AUC (0.5: indistinguishable); both sides weighted to the "
        f"same total in every {RANGE_BAND_M} m range band. Simulated: {result.n_scans} scans per "
        f"scene of the {SENSOR} scanner, seed {result.seed}.",
    ]
    return "\n".join(lines) + "\n"


def write_realism(result: RealismResult, out: Path) -> tuple[Path, Path]:
    """Write the figures as JSON and the leg histograms (simulated against real) as one PNG.

    Args:
        result: The gaps.
        out: Folder to write ``realism.json`` and ``realism_legs.png`` into (created if missing).

    Returns:
        The JSON file and the PNG file.

    Raises:
        DataFileError: If a file cannot be written.
    """
    out = Path(out)
    json_path = out / "realism.json"
    with atomic_write(json_path) as tmp:
        tmp.write_text(json.dumps(result.as_dict(), indent=2), encoding="utf-8")
    s = result.legs.sample
    used = s.weight > 0
    sim, real = used & s.is_sim, used & ~s.is_sim
    png = plot_feature_histograms(
        s.columns,
        s.values[sim],
        s.values[real],
        out / "realism_legs.png",
        sim_weight=s.weight[sim],
        real_weight=s.weight[real],
        title=f"legs, simulated against real (range-matched); domain ROC-AUC {result.legs.auc:.3f}",
    )
    return json_path, png
