"""``legdet bench people``: people detection and tracking scored on held-out simulated scenes.

Simulates each scenario with seeds that the default model is never trained on
(:data:`HELD_OUT_SEEDS`; it is trained on the paper's scenarios with seed 0, randomized rooms
0-199 and crowds 1-4, see :data:`legdet.experiments.default_model.TRAINING_SCENES`), runs
:class:`~legdet.detect.LegDetector` and :class:`~legdet.track.Tracker` (with the robot's pose as
odometry) over every scan, and scores:

- the detected people: DROW / DR-SPAAM AP at 0.3 m and 0.5 m, peak F1 and EER
  (:func:`legdet.evaluate.people.precision_recall`);
- the reported tracks: the same, and CLEAR-MOT at 0.75 m
  (:func:`legdet.evaluate.mot.clear_mot`).

The scans are those of the recording's bag (float32 angles, :func:`recorded_scans`) and the
ground truth is what ``legdet evaluate-people`` takes from it: every person in the laser frame of
each scan, kept where at least ``min_points`` beams end within 0.4 m
(:func:`legdet.evaluate.truth.keep_visible`). So a scene scored here gives the figures of
``legdet simulate --bag``, ``legdet track --odom-topic /robot_pose`` and ``legdet
evaluate-people`` on it. The seeds of one scenario are pooled: their scans add up in the
precision-recall counts, and the CLEAR-MOT counts add up seed by seed (each seed is its own
tracking run).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from legdet.config import Config
from legdet.detect.detector import LegDetector
from legdet.errors import DataFileError
from legdet.evaluate.mot import MOT_THRESHOLD_M, ClearMot, clear_mot, duration_s
from legdet.evaluate.people import AP_RADII_M, PrecisionRecall, precision_recall
from legdet.evaluate.truth import DEFAULT_VISIBLE_MIN_POINTS, keep_visible
from legdet.experiments.bench.machine import machine
from legdet.model.file import LoadedModel
from legdet.results.positions import ScanPositions
from legdet.sensors.laser import Scan
from legdet.sim.recording import Recording
from legdet.sim.scenarios import make_scenario
from legdet.sim.simulate import simulate
from legdet.track.tracker import Tracker

__all__ = [
    "BENCH_SCENARIOS",
    "HELD_OUT_SEEDS",
    "PeopleBenchmark",
    "SceneScore",
    "bench_people",
    "people_markdown",
    "recorded_scans",
    "recording_truth",
    "score_recordings",
    "track_recording",
]

BENCH_SCENARIOS = ("group", "random")
"""Scenarios scored by default: the paper's crowd and the randomized rooms with clutter."""

HELD_OUT_SEEDS = tuple(range(2000, 2008))
"""Seeds of the held-out scenes: far from every seed the default model is trained on."""


def _as_message(scan: Scan) -> Scan:
    """The scan as a ``sensor_msgs/LaserScan`` carries it: its angles and times in float32."""
    return replace(
        scan,
        angle_min=float(np.float32(scan.angle_min)),
        angle_increment=float(np.float32(scan.angle_increment)),
        time_increment=float(np.float32(scan.time_increment)),
    )


def recorded_scans(recording: Recording) -> list[Scan]:
    """Return the scans of a recording as its bag holds them (``legdet simulate --bag``).

    The angles and times are rounded to float32 as in a ``LaserScan`` message, so that the
    figures equal those of ``legdet track`` and ``legdet evaluate-people`` on the bag.
    """
    return [_as_message(scan) for scan in recording.scans()]


def recording_truth(
    recording: Recording, min_points: int = DEFAULT_VISIBLE_MIN_POINTS
) -> ScanPositions:
    """Return the people of a simulated recording in the laser frame of each scan.

    Args:
        recording: The recording.
        min_points: Keep a person only where this many beams end within 0.4 m of it; 0 keeps
            everyone (see :func:`legdet.evaluate.truth.keep_visible`).

    Returns:
        One entry per scan (index 0..n-1, the scan's stamp), ids the person ids, scores 1.
    """
    order = np.argsort(recording.person_scan, kind="stable")
    scan_of = recording.person_scan[order]
    pose = recording.robot_pose[scan_of]
    c, s = np.cos(pose[:, 2]), np.sin(pose[:, 2])
    d = recording.person_xy[order] - pose[:, :2]
    xy = np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]])
    counts = np.bincount(scan_of, minlength=recording.n_scans)
    truth = ScanPositions(
        scan_index=np.arange(recording.n_scans),
        stamp=recording.stamp,
        offsets=np.concatenate([[0], np.cumsum(counts)]),
        xy=xy,
        score=np.ones(xy.shape[0]),
        ids=recording.person_id[order].astype(np.int64),
    )
    return keep_visible(truth, dict(enumerate(recorded_scans(recording))), min_points)


def track_recording(
    recording: Recording, detector: LegDetector, config: Config
) -> tuple[ScanPositions, ScanPositions]:
    """Detect and track the people of every scan, with the robot's pose as odometry.

    Args:
        recording: The recording.
        detector: The detector (its model and ``detect`` settings).
        config: Its ``track`` section sets up a fresh tracker.

    Returns:
        The detected people (score: probability, ids: index in the scan) and the reported tracks
        (score: track probability, ids: track ids), one entry per scan.
    """
    tracker = Tracker(config.track)
    detector.reset()
    people: list[tuple[np.ndarray, np.ndarray]] = []
    tracks: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    for k, scan in enumerate(recorded_scans(recording)):
        found = detector.detect(scan, k)
        reported = tracker.update(found, recording.robot_pose[k], scan)
        p = found.people
        people.append((np.column_stack([p.x, p.y]), np.asarray(p.probability)))
        tracks.append(
            (
                np.column_stack([reported.x, reported.y]),
                np.asarray(reported.probability),
                reported.track_id,
            )
        )
    index = list(range(recording.n_scans))
    stamp = recording.stamp.tolist()
    return (
        ScanPositions.from_scans(index, stamp, [a for a, _ in people], [b for _, b in people]),
        ScanPositions.from_scans(
            index,
            stamp,
            [a for a, _, _ in tracks],
            [b for _, b, _ in tracks],
            [c for *_, c in tracks],
        ),
    )


def _pooled(parts: Sequence[ScanPositions]) -> ScanPositions:
    """Concatenate the scans of several runs, renumbered 0..n-1 (for the detection counts)."""
    counts = np.concatenate([p.counts for p in parts])
    n_scans = counts.size
    return ScanPositions(
        scan_index=np.arange(n_scans),
        stamp=np.zeros(n_scans),
        offsets=np.concatenate([[0], np.cumsum(counts)]),
        xy=np.concatenate([p.xy for p in parts]),
        score=np.concatenate([p.score for p in parts]),
        ids=np.concatenate([p.ids for p in parts]),
    )


def _only_false_positives(tracks: ScanPositions) -> ClearMot:
    """CLEAR-MOT counts of a run with nobody to track: every reported track is a false positive."""
    n_ids = int(np.unique(tracks.ids).size)
    return ClearMot(
        MOT_THRESHOLD_M,
        tracks.n_scans,
        0,
        0,
        tracks.n,
        0,
        0,
        0.0,
        n_tracks=n_ids,
        n_false_tracks=n_ids,
        duration_s=duration_s(tracks.stamp),
    )


def _summed(runs: Sequence[ClearMot]) -> ClearMot:
    return ClearMot(
        threshold_m=runs[0].threshold_m,
        n_scans=sum(r.n_scans for r in runs),
        n_truth=sum(r.n_truth for r in runs),
        n_matches=sum(r.n_matches for r in runs),
        n_false_positives=sum(r.n_false_positives for r in runs),
        n_misses=sum(r.n_misses for r in runs),
        n_id_switches=sum(r.n_id_switches for r in runs),
        total_distance_m=sum(r.total_distance_m for r in runs),
        n_tracks=sum(r.n_tracks for r in runs),
        n_false_tracks=sum(r.n_false_tracks for r in runs),
        duration_s=sum(r.duration_s for r in runs),
    )


def robot_drives(recording: Recording) -> bool:
    """Whether the robot of a simulated recording moves at all (1 cm or 0.01 rad in all)."""
    step = np.abs(np.diff(recording.robot_pose, axis=0))
    return bool(np.hypot(step[:, 0], step[:, 1]).sum() >= 0.01 or step[:, 2].sum() >= 0.01)


@dataclass(frozen=True)
class SceneScore:
    """The scores of one scenario over its seeds.

    Attributes:
        scenario: Scenario name.
        seeds: Seeds pooled.
        n_scans: Scans in all.
        people: Detected people: one curve per radius of :data:`AP_RADII_M`.
        tracks: Reported tracks scored as detections, one curve per radius.
        mot: CLEAR-MOT of the tracks, counts summed over the seeds.
        robot: ``drives`` or ``stands`` when the robot does so in every seed pooled, else
            ``both``.
    """

    scenario: str
    seeds: tuple[int, ...]
    n_scans: int
    people: tuple[PrecisionRecall, ...]
    tracks: tuple[PrecisionRecall, ...]
    mot: ClearMot
    robot: str = "both"

    def as_dict(self) -> dict[str, object]:
        """Return the scores as plain data, for JSON."""
        return {
            "scenario": self.scenario,
            "robot": self.robot,
            "seeds": list(self.seeds),
            "n_scans": self.n_scans,
            "people": [c.as_dict() for c in self.people],
            "tracks": [c.as_dict() for c in self.tracks],
            "tracking": self.mot.as_dict(),
        }


@dataclass(frozen=True)
class _Run:
    """One recording detected, tracked and scored."""

    seed: int
    drives: bool
    truth: ScanPositions
    people: ScanPositions
    tracks: ScanPositions
    mot: ClearMot


def _run(recording: Recording, detector: LegDetector, config: Config, min_points: int) -> _Run:
    truth = recording_truth(recording, min_points)
    found, followed = track_recording(recording, detector, config)
    mot = clear_mot(followed, truth) if truth.n else _only_false_positives(followed)
    return _Run(recording.seed, robot_drives(recording), truth, found, followed, mot)


def _pooled_score(scenario: str, runs: Sequence[_Run]) -> SceneScore:
    """Pool runs of one scenario; raises DataFileError if nobody is visible in any scan."""
    truth = _pooled([r.truth for r in runs])
    if truth.n == 0:
        msg = f"bench people: nobody is visible in the {truth.n_scans} scans of {scenario!r}"
        raise DataFileError(msg)
    kinds = {r.drives for r in runs}
    people, tracks = _pooled([r.people for r in runs]), _pooled([r.tracks for r in runs])
    return SceneScore(
        scenario=scenario,
        seeds=tuple(r.seed for r in runs),
        n_scans=truth.n_scans,
        people=tuple(precision_recall(people, truth, x) for x in AP_RADII_M),
        tracks=tuple(precision_recall(tracks, truth, x) for x in AP_RADII_M),
        mot=_summed([r.mot for r in runs]),
        robot="both" if len(kinds) > 1 else ("drives" if kinds == {True} else "stands"),
    )


def score_recordings(
    recordings: Sequence[Recording],
    detector: LegDetector,
    config: Config,
    min_points: int = DEFAULT_VISIBLE_MIN_POINTS,
    *,
    by_robot: bool = False,
) -> list[SceneScore]:
    """Detect, track and score recordings of one scenario.

    Args:
        recordings: Recordings of one scenario (seeds differ); at least one, someone visible.
        detector: The detector.
        config: Its ``track`` section sets up the tracker of each recording.
        min_points: Visibility rule of the ground truth (see :func:`recording_truth`).
        by_robot: Where the robot drives in some recordings and stands in others, add a row for
            each kind (one with nobody visible is left out).

    Returns:
        The pooled scores first, then the rows by robot motion.

    Raises:
        DataFileError: If nobody is visible in any scan.
    """
    runs = [_run(r, detector, config, min_points) for r in recordings]
    scenario = recordings[0].scenario
    rows = [_pooled_score(scenario, runs)]
    if by_robot and rows[0].robot == "both":
        for drives in (True, False):
            part = [r for r in runs if r.drives == drives]
            if sum(r.truth.n for r in part):
                rows.append(_pooled_score(scenario, part))
    return rows


@dataclass(frozen=True)
class PeopleBenchmark:
    """Result of ``legdet bench people``."""

    model: str
    n_scans: int
    rows: list[SceneScore]
    machine: dict[str, str]

    def as_dict(self) -> dict[str, object]:
        """Return the result as plain data, for JSON."""
        return {
            "model": self.model,
            "scans_per_scene": self.n_scans,
            "rows": [r.as_dict() for r in self.rows],
            "machine": self.machine,
        }


SIMULATOR_DETECT: dict[str, object] = {"single_leg_min_probability": 0.0}
"""The benchmark's default detection settings, the simulator model's: every lone leg a person."""


def bench_people(
    model: LoadedModel | Path | str | None = None,
    config: Config | None = None,
    *,
    scenarios: Sequence[str] = BENCH_SCENARIOS,
    seeds: Sequence[int] = HELD_OUT_SEEDS,
    n_scans: int = 300,
    progress: Callable[[str], None] | None = None,
) -> PeopleBenchmark:
    """Score people detection and tracking on held-out simulated scenes.

    Args:
        model: A model, a model file or a shipped model's name; None for the shipped
            ``simulator`` model (these are simulated scans).
        config: Settings (``sim``, ``detect``, ``track``); None: the defaults with
            :data:`SIMULATOR_DETECT` (a lone leg is a person: in the simulator's crowds most
            people are one segment).
        scenarios: Scenarios to simulate (see :func:`legdet.sim.scenarios.make_scenario`).
        seeds: Seeds of each scenario.
        n_scans: Scans per scene.
        progress: Called with a short message before each scenario.

    Returns:
        One row per scenario.
    """
    config = config or Config().with_overrides("detect", **SIMULATOR_DETECT)
    say = progress or (lambda _m: None)
    detector = LegDetector("simulator" if model is None else model, config)
    rows = []
    for name in scenarios:
        say(f"{name}: seeds {', '.join(map(str, seeds))}")
        recordings = [simulate(make_scenario(name, s, n_scans), config.sim) for s in seeds]
        rows += score_recordings(recordings, detector, config, by_robot=True)
    return PeopleBenchmark(detector.model.path.name, n_scans, rows, machine())


def _seeds_text(seeds: Sequence[int]) -> str:
    """``2000-2007`` for a run of consecutive seeds, else the seeds separated by commas."""
    consecutive = list(seeds) == list(range(seeds[0], seeds[0] + len(seeds)))
    if len(seeds) > 2 and consecutive:
        return f"{seeds[0]}-{seeds[-1]}"
    return ", ".join(map(str, seeds))


def people_markdown(rows: Sequence[SceneScore]) -> str:
    """The scores as a Markdown table: people and tracks per scenario (and robot motion)."""
    lines = [
        "| scenario (seeds; scans) | robot | kind | AP@0.3 | AP@0.5 | peak F1 (0.5) | EER (0.5) "
        "| MOTA | MOTP | IDSW | false tracks / min |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        where = f"{r.scenario} ({_seeds_text(r.seeds)}; {r.n_scans}) | {r.robot}"
        per_minute = r.mot.false_tracks_per_minute
        for kind, curves in (("people", r.people), ("tracks", r.tracks)):
            mot = (
                f"{r.mot.mota:.3f} | "
                + ("-" if r.mot.motp_m is None else f"{r.mot.motp_m:.3f} m")
                + f" | {r.mot.n_id_switches} | "
                + ("-" if per_minute is None else f"{per_minute:.1f}")
                if kind == "tracks"
                else " | | |"
            )
            lines.append(
                f"| {where} | {kind} | {curves[0].ap:.3f} | {curves[1].ap:.3f} | "
                f"{curves[1].peak_f1:.3f} | {curves[1].eer:.3f} | {mot} |"
            )
    return "\n".join(lines)
