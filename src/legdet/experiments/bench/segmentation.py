"""``legdet bench segmentation``: how well each segmentation setting cuts legs out of scans.

Two measurements, the basis of the segmentation defaults:

* **simulated** (exact ground truth): the group and random scenarios (people standing, sitting
  and walking among furniture and leg-like clutter, scanned with the full sensor model); see
  :func:`score_simulated` for when a leg is whole, merged or split.
* **real** (the leg_tracker bags, when given): the share of hand-checked leg positions
  (``/leg_cluster_positions``) that have a segment centroid within 5 cm, and segments per scan.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from legdet.config import SegmentConfig, SimConfig
from legdet.io.bags import read_messages, read_scans
from legdet.segment.segmenter import segment_scans
from legdet.sensors.laser import Scan
from legdet.sim.labels import majority_objects
from legdet.sim.scenarios import make_scenario
from legdet.sim.simulate import simulate

__all__ = [
    "SegmentationScore",
    "bench_segmentation",
    "default_grid",
    "score_real",
    "score_simulated",
]

_MIN_LEG_BEAMS = 3
_PURITY = 0.8
_MATCH_RADIUS_M = 0.05


@dataclass(frozen=True)
class SegmentationScore:
    """Quality of one segmentation setting."""

    setting: str
    legs: int
    whole: float
    merged: float
    split: float
    segments_per_scan: float
    real_matched: float | None = None
    real_segments_per_scan: float | None = None

    def as_dict(self) -> dict[str, object]:
        """Return the score as plain data."""
        return asdict(self)


def default_grid() -> list[tuple[str, SegmentConfig]]:
    """The settings compared by default: jump distances, adaptive lambdas, bridged gaps."""
    grid = [
        (f"jump {d:.2f} m", SegmentConfig(method="jump", jump_distance_m=d))
        for d in (0.05, 0.08, 0.10, 0.13, 0.16, 0.20, 0.25, 0.30)
    ]
    grid += [
        (f"adaptive {lam:.0f} deg", SegmentConfig(method="adaptive", adaptive_lambda_deg=lam))
        for lam in (5.0, 8.0, 10.0, 12.0, 15.0, 20.0)
    ]
    grid += [
        (f"jump 0.13 m, gap {g}", SegmentConfig(method="jump", max_gap_beams=g))
        for g in (0, 1, 2, 3, 5, 10, 40, 1000)
    ]
    return grid


def _simulated_scans(
    n_scans: int, seed: int, sensor_name: str
) -> tuple[list[Scan], NDArray[np.int32], NDArray[np.int32]]:
    """Scans of the group and random scenarios (half each), with what and whom every beam hit."""
    scans: list[Scan] = []
    ids, people = [], []
    per_seed = 50
    for i in range(max(1, n_scans // per_seed)):
        name = "group" if i % 2 == 0 else "random"
        recording = simulate(
            make_scenario(name, seed * 1000 + i, per_seed, sensor_name), SimConfig()
        )
        scans += recording.scans()
        ids.append(recording.hit_id)
        people.append(recording.beam_person())
    return scans, np.concatenate(ids), np.concatenate(people)


def score_simulated(
    name: str,
    config: SegmentConfig,
    scans: Sequence[Scan],
    beam_ids: NDArray[np.int32],
    beam_person: NDArray[np.int32],
) -> SegmentationScore:
    """Score a setting on simulated scans with per-beam ground truth.

    A leg counts when at least 3 of its beams returned a range. It is *whole* when one segment
    holds at least 80% of those returns and at least 80% of that segment's points belong to the
    same person (the leg alone, or with the same person's other leg: feet together, which the
    labels count as a leg too); *merged* when that segment is mostly something else; *split*
    otherwise (pieces, or points lost in segments too small to keep).

    Args:
        name: Label of the setting.
        config: The setting.
        scans: The scans.
        beam_ids: Object id hit per beam, (n_scans, n_beams).
        beam_person: Person hit per beam (-1 none), (n_scans, n_beams).

    Returns:
        The score.
    """
    segments = segment_scans(scans, config)
    scan_of_point = np.repeat(segments.scan_index, segments.sizes)
    point_ids = beam_ids[scan_of_point, segments.beam].astype(np.int64)
    best_person, share = majority_objects(segments, beam_person)
    segment_of_point = np.repeat(np.arange(segments.n_segments), segments.sizes)
    returned = np.stack([scan.is_return for scan in scans])
    whole = merged = split = 0
    legs = 0
    for s in range(len(scans)):
        visible = returned[s] & (beam_person[s] >= 0)
        leg_ids, first, counts = np.unique(
            beam_ids[s][visible], return_index=True, return_counts=True
        )
        owners = beam_person[s][visible][first]
        in_scan = scan_of_point == s
        for leg, owner, count in zip(leg_ids, owners, counts, strict=True):
            if count < _MIN_LEG_BEAMS:
                continue
            legs += 1
            mine = in_scan & (point_ids == leg)
            if not mine.any():
                split += 1
                continue
            holders, held = np.unique(segment_of_point[mine], return_counts=True)
            top = holders[np.argmax(held)]
            is_own = best_person[top] == owner and share[top] >= _PURITY
            if held.max() >= _PURITY * count and is_own:
                whole += 1
            elif not is_own:
                merged += 1
            else:
                split += 1
    legs = max(legs, 1)
    return SegmentationScore(
        setting=name,
        legs=legs,
        whole=whole / legs,
        merged=merged / legs,
        split=split / legs,
        segments_per_scan=segments.n_segments / max(len(scans), 1),
    )


def _real_recordings(folder: Path) -> Iterable[tuple[list[Scan], list[NDArray[np.float64]]]]:
    for bag in sorted(folder.glob("positive_*_extracted.bag")):
        scans = list(read_scans(bag, "/training_scan"))
        positions = [
            np.array([[p.position.x, p.position.y] for p in msg.poses], np.float64).reshape(-1, 2)
            for _, msg in read_messages(bag, "/leg_cluster_positions")
        ]
        yield scans, positions


def score_real(config: SegmentConfig, folder: Path) -> tuple[float, float]:
    """Share of labelled leg positions with a segment centroid within 5 cm, and segments per scan.

    Args:
        config: The setting.
        folder: The leg_tracker folder with ``positive_*_extracted.bag``.

    Returns:
        ``(matched share, segments per scan)``.
    """
    matched = total = n_segments = n_scans = 0
    for scans, positions in _real_recordings(folder):
        segments = segment_scans(scans, config)
        cx, cy = segments.centroids()
        n_segments += segments.n_segments
        n_scans += len(scans)
        for s, legs in enumerate(positions[: len(scans)]):
            mask = segments.scan_index == s
            total += len(legs)
            if not mask.any() or not len(legs):
                continue
            tree = cKDTree(np.column_stack([cx[mask], cy[mask]]))
            dist, _ = tree.query(legs)
            matched += int(np.sum(dist <= _MATCH_RADIUS_M))
    return matched / max(total, 1), n_segments / max(n_scans, 1)


def bench_segmentation(
    n_scans: int = 300,
    seed: int = 0,
    sensor_name: str = "sick_lms200",
    real: Path | None = None,
    grid: list[tuple[str, SegmentConfig]] | None = None,
) -> list[SegmentationScore]:
    """Score every setting of ``grid`` on simulated scans and, if given, the real bags.

    Args:
        n_scans: Simulated scans.
        seed: Seed of the simulated rooms.
        sensor_name: Sensor preset of the simulated scans.
        real: The leg_tracker folder, or None.
        grid: Settings to compare (default: :func:`default_grid`).

    Returns:
        One score per setting.
    """
    scans, ids, people = _simulated_scans(n_scans, seed, sensor_name)
    scores = []
    for name, config in grid or default_grid():
        score = score_simulated(name, config, scans, ids, people)
        if real is not None:
            matched, per_scan = score_real(config, real)
            score = replace(score, real_matched=matched, real_segments_per_scan=per_scan)
        scores.append(score)
    return scores
