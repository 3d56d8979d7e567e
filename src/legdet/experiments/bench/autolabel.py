"""``legdet bench autolabel``: auto-label quality against the simulator's truth, and its speed.

Simulates :data:`~legdet.experiments.label_quality.QUALITY_SCENARIOS` (``n_scans`` scans in
all), then
runs :func:`quality_sweep`: precision, recall of the legs in view and
wrong negatives for the defaults, an ideal pose model, growing keypoint noise and growing
rotation and translation errors of the labeller's calibration. Also times the labeller per scan
(segmentation, features, synthetic keypoints and the rule) at the defaults.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

from legdet.config import Config
from legdet.experiments.bench.machine import machine
from legdet.experiments.label_quality import (
    QUALITY_SCENARIOS,
    LabelQuality,
    autolabel_simulated,
    label_quality,
    quality_markdown,
    quality_recordings,
)
from legdet.sim.camera import perturb_calibration, sim_calibration
from legdet.sim.recording import Recording

__all__ = [
    "AutolabelBenchmark",
    "SweepRow",
    "bench_autolabel",
    "quality_sweep",
    "sweep_markdown",
]

GOAL_PRECISION = 0.99
"""Issue 5's goal: precision of the auto-labelled legs at least this ..."""
GOAL_RECALL = 0.9
"""... with a recall of the legs in view at least this."""


@dataclass(frozen=True)
class SweepRow:
    """One setting of the sweep and its label quality."""

    setting: str
    noise_px: float
    rotation_error_deg: float
    translation_error_cm: float
    quality: LabelQuality

    def as_dict(self) -> dict[str, object]:
        """Return the row as plain data."""
        return {
            "setting": self.setting,
            "noise_px": self.noise_px,
            "rotation_error_deg": self.rotation_error_deg,
            "translation_error_cm": self.translation_error_cm,
            **self.quality.as_dict(),
        }


SWEEP_NOISE_PX = (0.0, 2.0, 4.0, 8.0, 16.0)
SWEEP_ROTATION_DEG = (0.5, 1.0, 2.0, 4.0)
SWEEP_TRANSLATION_CM = (2.0, 5.0, 10.0, 20.0)
SWEEP_BOTH = ((1.0, 2.0), (2.0, 5.0), (4.0, 10.0))
"""Rotation (deg) and translation (cm) errors together."""


def quality_sweep(
    recordings: Sequence[Recording],
    config: Config,
    *,
    noise_px: Sequence[float] = SWEEP_NOISE_PX,
    rotation_error_deg: Sequence[float] = SWEEP_ROTATION_DEG,
    translation_error_cm: Sequence[float] = SWEEP_TRANSLATION_CM,
    both: Sequence[tuple[float, float]] = SWEEP_BOTH,
    seed: int = 0,
) -> list[SweepRow]:
    """Measure the label quality as keypoint noise and calibration errors grow.

    Rows: the defaults; an ideal pose model (no noise, misses or false people); each keypoint
    noise (other settings at their defaults); each rotation error, each translation error and
    each pair of both of the labeller's extrinsics (at the default noise). The error directions
    are drawn once from ``seed`` and kept, so only their size changes along a sweep.

    Args:
        recordings: The recordings (see :func:`quality_recordings`).
        config: The settings the sweep starts from.
        noise_px: Values of ``keypoint_noise_px``.
        rotation_error_deg: Rotation errors of the labeller's calibration (deg).
        translation_error_cm: Translation errors of the labeller's calibration (cm).
        both: (rotation deg, translation cm) errors together.
        seed: Seed of the backend and of the error directions.

    Returns:
        One row per setting.
    """
    true = sim_calibration()
    base = config.autolabel
    ideal = config.with_overrides(
        "autolabel",
        keypoint_noise_px=0.0,
        keypoint_miss_prob=0.0,
        person_miss_prob=0.0,
        false_people_per_frame=0.0,
    )
    runs: list[tuple[str, Config, float, float]] = [
        ("defaults", config, 0.0, 0.0),
        ("ideal pose model", ideal, 0.0, 0.0),
    ]
    runs += [
        (f"noise {v:g} px", config.with_overrides("autolabel", keypoint_noise_px=v), 0.0, 0.0)
        for v in noise_px
        if v != base.keypoint_noise_px
    ]
    runs += [(f"rotation {v:g} deg", config, v, 0.0) for v in rotation_error_deg]
    runs += [(f"translation {v:g} cm", config, 0.0, v) for v in translation_error_cm]
    runs += [(f"rotation {r:g} deg + translation {v:g} cm", config, r, v) for r, v in both]
    rows = []
    for setting, cfg, rot, trans in runs:
        believed = perturb_calibration(true, rot, trans / 100.0, seed) if rot or trans else true
        quality = label_quality(
            recordings, cfg, calibration=true, labeller_calibration=believed, seed=seed
        )
        rows.append(SweepRow(setting, cfg.autolabel.keypoint_noise_px, rot, trans, quality))
    return rows


def sweep_markdown(rows: Sequence[SweepRow]) -> str:
    """The sweep as a Markdown table (noise in px at 3 m; errors of the labeller's extrinsics)."""
    return quality_markdown([(r.setting, r.quality) for r in rows], first="setting")


@dataclass(frozen=True)
class AutolabelBenchmark:
    """Result of ``legdet bench autolabel``."""

    scans: int
    scenarios: tuple[str, ...]
    rows: list[SweepRow]
    ms_per_scan: float
    machine: dict[str, str]

    @property
    def meets_goal(self) -> bool:
        """Whether the defaults reach the goal (precision and recall)."""
        q = self.rows[0].quality
        return bool(q.precision >= GOAL_PRECISION and q.recall >= GOAL_RECALL)

    def as_dict(self) -> dict[str, object]:
        """Return the result as plain data, for JSON."""
        return {
            "scans": self.scans,
            "scenarios": list(self.scenarios),
            "goal": {"precision": GOAL_PRECISION, "recall": GOAL_RECALL},
            "meets_goal": self.meets_goal,
            "ms_per_scan": self.ms_per_scan,
            "rows": [r.as_dict() for r in self.rows],
            "machine": self.machine,
        }


def bench_autolabel(
    n_scans: int = 600, seed: int = 0, config: Config | None = None
) -> AutolabelBenchmark:
    """Measure the auto-labels' quality over the sweep, and the labeller's time per scan.

    Args:
        n_scans: Simulated scans in all (shared by the scenarios).
        seed: Seed of the scenarios, the synthetic backend and the error directions.
        config: Settings (default: the defaults).

    Returns:
        The figures.
    """
    config = config or Config()
    recordings = quality_recordings(n_scans, seed)
    autolabel_simulated(recordings[0], config, seed=seed)  # compile and warm up
    start = time.perf_counter()
    for recording in recordings:
        autolabel_simulated(recording, config, seed=seed)
    scans = sum(r.n_scans for r in recordings)
    ms = (time.perf_counter() - start) * 1e3 / scans
    rows = quality_sweep(recordings, config, seed=seed)
    return AutolabelBenchmark(scans, QUALITY_SCENARIOS, rows, ms, machine())
