"""The real-data scoreboard (``legdet bench real``): legs and people on real recordings, grouped.

Every figure is on the natural class distribution (all labelled real segments, no balancing) and
grouped: no recording is on both sides of a split. The data is a folder of the ``leg_tracker``
layout (:func:`legdet.learn.positions.leg_tracker_table`): positive bags whose labelled legs are
positives (their other segments unknown, never scored), and ``negative_2.bag``'s three lasers,
where nobody was present (every segment a false alarm if called a leg).

Two ways to score:

* :func:`score_model`: a model file as it is, at its own threshold. Honest only on recordings the
  model never saw: the recordings its manifest lists as training data are named in the result
  (``trained_on``), and their figures are not held out.
* :func:`cross_validate`: a training recipe by grouped cross-validation (:func:`folds`): fold
  ``k`` tests positive recording ``k`` and one time block of negative laser ``k mod L`` (``L``
  lasers); it trains on the other positive recordings and on the other lasers only, so the test
  laser is never seen in training. Every labelled real segment gets exactly one held-out
  probability; the recipe chooses its threshold inside the training side. This is how the shipped
  recipe's real-data figures are made.

Leg figures: precision, recall and F1 at the threshold, PR-AUC (average precision), precision at
recall 0.8 and 0.9. Negative figures, per laser: false legs and false people per scan, the
people paired from the legs exactly as :class:`legdet.detect.LegDetector` pairs them
(:func:`legdet.detect.people.pair_legs`, the ``detect`` settings).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from sklearn.metrics import average_precision_score, precision_recall_curve

from legdet.config import Config, DetectConfig, TrackConfig
from legdet.detect.detector import LegDetector
from legdet.detect.history import HistorySettings, model_rows, smooth_rows
from legdet.detect.people import pair_legs
from legdet.errors import DataFileError
from legdet.evaluate.mot import duration_s
from legdet.features.table import LABEL_LEG, LABEL_NOT_LEG, LABEL_UNKNOWN, FeatureTable
from legdet.io.atomic import atomic_write
from legdet.learn import positions
from legdet.model.file import LoadedModel
from legdet.results.detections import Detections, Legs, People
from legdet.track.tracker import Tracker

__all__ = [
    "DEFAULT_FOLDER",
    "STANDING_BAG",
    "TARGETS",
    "Fold",
    "LegScores",
    "NegativeScores",
    "Scoreboard",
    "StandingScores",
    "StepRecipe",
    "cross_validate",
    "cross_validate_steps",
    "folds",
    "people_per_scan",
    "real_groups",
    "score_model",
    "score_standing",
    "scoreboard_markdown",
    "scored",
    "standing_counts",
    "standing_markdown",
    "standing_table",
    "time_blocks",
    "write_scoreboard",
]

DEFAULT_FOLDER = Path("..") / "shared" / "data" / "leg_tracker"
"""Where the leg_tracker recordings lie, from the project's root."""

STANDING_BAG = "demo_stationary_simple_environment.bag"
"""The unlabelled recording of a standing scanner in the leg_tracker folder (another scanner)."""

PERSON_RADIUS_M = 0.45
"""A detected person is on a labelled segment whose centroid lies this near (m)."""

TARGETS: dict[str, tuple[str, float]] = {
    "false_people_per_scan": ("<=", 0.05),
    "false_legs_per_scan": ("<=", 0.3),
    "f1": (">=", 0.75),
    "precision_at_recall_0.8": (">=", 0.9),
}
"""The issue's targets at the shipped threshold: figure -> (comparison, value)."""

Predict = Callable[[FeatureTable], NDArray[np.float64]]
"""A fitted model: leg probability of every row of a table."""

Recipe = Callable[[FeatureTable], tuple[Predict, float]]
"""A training recipe: a labelled table in, a fitted model and its threshold out."""

StepRecipe = Callable[[dict[int, FeatureTable]], tuple[Predict, dict[int, float]]]
"""A recipe that also sets thresholds for coarser scanners: the labelled training recordings by
decimation factor in (1: as recorded; 2: every second beam, ...), a model fitted on factor 1 and
a threshold for every factor out."""


def real_groups(table: FeatureTable) -> tuple[dict[str, FeatureTable], dict[str, FeatureTable]]:
    """Split a labelled real table into its positive recordings and negative lasers.

    Args:
        table: Rows of :func:`legdet.learn.positions.leg_tracker_table` (or the same layout).

    Returns:
        Positive recordings (whole: their legs and their unknown rows, which the scan history
        needs, :func:`scored`; never trained on or scored) and negative recordings
        (``bag:topic``, every row a negative), each by name, in name order.
    """
    positives: dict[str, FeatureTable] = {}
    negatives: dict[str, FeatureTable] = {}
    for name in sorted(set(table.recording.tolist())):
        rows = table.select(table.recording == name)
        if np.any(rows.label == LABEL_LEG):
            positives[name] = rows.select(rows.label != LABEL_NOT_LEG)
        elif rows.n_rows and np.all(rows.label == LABEL_NOT_LEG):
            negatives[name] = rows
    if not positives or not negatives:
        msg = (
            f"real data: need recordings with legs and recordings of negatives; got "
            f"{len(positives)} and {len(negatives)}"
        )
        raise DataFileError(msg)
    return positives, negatives


def scored(
    part: FeatureTable, probability: NDArray[np.float64], config: DetectConfig
) -> tuple[FeatureTable, NDArray[np.float64]]:
    """The labelled rows of whole scans, with their probabilities as the detector has them.

    The probabilities are averaged over each recording's scans first
    (:func:`legdet.detect.history.smooth_rows`, the ``detect.history_*`` settings), with the
    unknown rows taking part as the detector's segments do; then the unknown rows are dropped.

    Args:
        part: Rows of whole scans (labels 1, 0 and -1).
        probability: The model's leg probability of each row.
        config: Detection settings (the history).

    Returns:
        The labelled rows and their averaged probabilities.
    """
    q = smooth_rows(part, probability, HistorySettings.of(config))
    keep = part.label != LABEL_UNKNOWN
    return part.select(keep), q[keep]


@dataclass(frozen=True)
class Fold:
    """One grouped split: what is tested, what is trained on.

    Attributes:
        index: Fold number.
        positive: The positive recording tested.
        negative: The negative recording (laser) tested.
        block: The time block of the negative recording tested.
        n_blocks: Time blocks the negative recording is cut into.
    """

    index: int
    positive: str
    negative: str
    block: int
    n_blocks: int


def time_blocks(table: FeatureTable, n_blocks: int) -> NDArray[np.int64]:
    """Time block of every row: the recording's scans cut into ``n_blocks`` runs of equal length.

    Args:
        table: Rows of one recording.
        n_blocks: Number of blocks.

    Returns:
        Block of each row, 0 to ``n_blocks - 1``.
    """
    n_scans = int(table.scan_index.max()) + 1 if table.n_rows else 1
    return np.minimum((table.scan_index * n_blocks) // n_scans, n_blocks - 1)


def folds(positives: list[str], negatives: list[str]) -> list[Fold]:
    """The grouped folds: positive recording ``k`` with a time block of laser ``k mod L``.

    Args:
        positives: Names of the positive recordings.
        negatives: Names of the negative recordings (one per laser).

    Returns:
        One fold per positive recording; the lasers' time blocks are spread over them so that
        every negative row is tested exactly once.
    """
    n_blocks = -(-len(positives) // len(negatives))  # ceil
    out = []
    for k, name in enumerate(positives):
        laser = negatives[k % len(negatives)]
        out.append(Fold(k, name, laser, k // len(negatives), n_blocks))
    return out


def _tested_rows(
    fold: Fold, negatives: dict[str, FeatureTable], all_folds: list[Fold]
) -> NDArray[np.bool_]:
    """Rows of the fold's negative laser that it tests (its last fold: untested blocks too)."""
    blocks = time_blocks(negatives[fold.negative], fold.n_blocks)
    tested = {f.block for f in all_folds if f.negative == fold.negative}
    last = max(tested)
    mine = {fold.block} | (
        {b for b in range(fold.n_blocks) if b not in tested} if fold.block == last else set()
    )
    return np.isin(blocks, sorted(mine))


def _training_table(
    fold: Fold, positives: dict[str, FeatureTable], negatives: dict[str, FeatureTable]
) -> FeatureTable:
    parts = [t for name, t in positives.items() if name != fold.positive]
    parts += [t for name, t in negatives.items() if name != fold.negative]
    return FeatureTable.concatenate(parts)  # whole recordings: the recipe fits on labelled rows


@dataclass(frozen=True)
class LegScores:
    """Leg classification figures on the natural class distribution.

    Attributes:
        legs: Positive segments scored.
        not_legs: Negative segments scored.
        precision: At the threshold.
        recall: At the threshold.
        f1: At the threshold.
        pr_auc: Average precision over all thresholds.
        precision_at_recall_0_8: Best precision at recall at least 0.8.
        precision_at_recall_0_9: Best precision at recall at least 0.9.
    """

    legs: int
    not_legs: int
    precision: float
    recall: float
    f1: float
    pr_auc: float
    precision_at_recall_0_8: float
    precision_at_recall_0_9: float


def _leg_scores(
    y: NDArray[np.int8], p: NDArray[np.float64], called: NDArray[np.bool_]
) -> LegScores:
    tp = int(np.sum(called & (y == 1)))
    fp = int(np.sum(called & (y == 0)))
    fn = int(np.sum(~called & (y == 1)))
    precision = tp / (tp + fp) if tp + fp else 0.0
    recall = tp / (tp + fn) if tp + fn else 0.0
    f1 = 2 * precision * recall / (precision + recall) if precision + recall else 0.0
    curve_p, curve_r, _ = precision_recall_curve(y, p)
    return LegScores(
        legs=int(np.sum(y == 1)),
        not_legs=int(np.sum(y == 0)),
        precision=precision,
        recall=recall,
        f1=f1,
        pr_auc=float(average_precision_score(y, p)),
        precision_at_recall_0_8=float(curve_p[curve_r >= 0.8].max()),
        precision_at_recall_0_9=float(curve_p[curve_r >= 0.9].max()),
    )


@dataclass(frozen=True)
class NegativeScores:
    """False alarms on one negative recording (a laser where nobody was present).

    Attributes:
        name: The recording (``bag:topic``).
        scans: Scans scored.
        false_legs_per_scan: Segments called legs, per scan.
        false_people_per_scan: People paired from those legs, per scan.
        false_tracks_per_scan: Tracks reported per scan when those people are tracked
            (:class:`~legdet.track.Tracker`, default settings, no odometry), scan after scan.
        false_tracks_per_minute: Distinct track ids reported, per minute of recording.
    """

    name: str
    scans: int
    false_legs_per_scan: float
    false_people_per_scan: float
    false_tracks_per_scan: float = 0.0
    false_tracks_per_minute: float = 0.0


def _legs_of(rows: FeatureTable, p: NDArray[np.float64], called: NDArray[np.int64]) -> Legs:
    """The legs of one scan: its rows called legs (indices ``called``), as the detector has them."""
    return Legs(
        x=rows.x[called].astype(np.float64),
        y=rows.y[called].astype(np.float64),
        probability=p[called].astype(np.float32),
        segment=rows.segment_index[called].astype(np.int64),
    )


def _people_of(
    rows: FeatureTable, p: NDArray[np.float64], called: NDArray[np.int64], config: DetectConfig
) -> People:
    """People of one scan from its rows called legs, paired exactly as the detector pairs them."""
    return pair_legs(_legs_of(rows, p, called), config)


def _people_count(
    rows: FeatureTable, p: NDArray[np.float64], threshold: float, config: DetectConfig
) -> tuple[int, int]:
    """Legs and people of the rows' scans, legs paired as the detector pairs them."""
    called = p >= threshold
    legs_total = int(np.count_nonzero(called))
    people_total = 0
    index = np.flatnonzero(called)
    if index.size:
        order = index[np.argsort(rows.scan_index[index], kind="stable")]
        cuts = np.flatnonzero(np.diff(rows.scan_index[order])) + 1
        for group in np.split(order, cuts):
            people_total += _people_of(rows, p, group, config).n
    return legs_total, people_total


def _tracked_count(
    rows: FeatureTable,
    p: NDArray[np.float64],
    threshold: float,
    config: DetectConfig,
    track: TrackConfig,
) -> tuple[int, int, float]:
    """Track the people of the rows' scans, in scan order; reported tracks, ids and seconds.

    Every scan with rows is one update of a fresh tracker (no odometry: a negative recording
    has none), its people paired from the rows called legs as the detector pairs them.

    Returns:
        Tracks reported over all scans, distinct track ids reported, and the time the scans
        span (s, one median scan period added).
    """
    tracker = Tracker(track)
    reported = 0
    ids: set[int] = set()
    scans = np.unique(rows.scan_index)
    order = np.argsort(rows.scan_index, kind="stable")
    starts = np.searchsorted(rows.scan_index[order], scans)
    ends = np.r_[starts[1:], order.size]
    stamps = np.zeros(scans.size)
    for k, (a, b) in enumerate(zip(starts.tolist(), ends.tolist(), strict=True)):
        index = order[a:b]
        stamps[k] = float(rows.stamp[index[0]])
        legs = _legs_of(rows, p, index[p[index] >= threshold])
        found = Detections(
            stamps[k], "laser", int(scans[k]), index.size, legs, pair_legs(legs, config)
        )
        tracks = tracker.update(found)
        reported += tracks.n
        ids.update(tracks.track_id.tolist())
    return reported, len(ids), duration_s(stamps)


def people_per_scan(
    parts: list[tuple[FeatureTable, NDArray[np.float64]]], threshold: float, config: DetectConfig
) -> float:
    """False people per scan over negative rows and their leg probabilities.

    Args:
        parts: (rows of one negative recording, their probabilities) pairs.
        threshold: Leg threshold.
        config: Detection settings that pair legs into people.

    Returns:
        People per scan, over all scans of all parts (a scan: a distinct scan index of a part).
    """
    people = 0
    scans = 0
    for rows, p in parts:
        people += _people_count(rows, p, threshold, config)[1]
        scans += len(np.unique(rows.scan_index))
    return people / max(scans, 1)


@dataclass(frozen=True)
class Scoreboard:
    """The real-data figures of one model or recipe.

    Attributes:
        name: What was scored (a model file, or a recipe).
        how: ``model file`` (as it is) or ``grouped cross-validation``.
        thresholds: Leg threshold of each fold (one entry for a model file).
        legs: Leg figures, all positive recordings and negatives pooled.
        by_recording: Recall of each positive recording at the threshold.
        negatives: False alarms of each negative recording.
        trained_on: Recordings scored here that the model was trained on (not held out).
    """

    name: str
    how: str
    thresholds: list[float]
    legs: LegScores
    by_recording: dict[str, float]
    negatives: list[NegativeScores]
    trained_on: list[str] = field(default_factory=list)

    @property
    def worst_false_people_per_scan(self) -> float:
        """The highest false people per scan over the negative recordings."""
        return max(n.false_people_per_scan for n in self.negatives)

    @property
    def worst_false_legs_per_scan(self) -> float:
        """The highest false legs per scan over the negative recordings."""
        return max(n.false_legs_per_scan for n in self.negatives)

    def targets(self) -> dict[str, tuple[float, bool]]:
        """Each target's figure and whether it is met."""
        figures = {
            "false_people_per_scan": self.worst_false_people_per_scan,
            "false_legs_per_scan": self.worst_false_legs_per_scan,
            "f1": self.legs.f1,
            "precision_at_recall_0.8": self.legs.precision_at_recall_0_8,
        }
        out = {}
        for key, (op, value) in TARGETS.items():
            got = figures[key]
            out[key] = (got, got <= value if op == "<=" else got >= value)
        return out

    def as_dict(self) -> dict[str, object]:
        """The scoreboard as plain JSON data."""
        data = asdict(self)
        data["targets"] = {k: {"value": v, "met": ok} for k, (v, ok) in self.targets().items()}
        return data


def _scoreboard(
    name: str,
    how: str,
    tested: list[tuple[FeatureTable, NDArray[np.float64], float]],
    negative_names: list[str],
    config: DetectConfig,
    trained_on: list[str],
    track: TrackConfig | None = None,
) -> Scoreboard:
    """Pool held-out predictions (table, probability, threshold) into a scoreboard.

    The negative recordings' people are also tracked (``track``: the tracker's settings, None
    its defaults), each tested part on its own.
    """
    track = track or TrackConfig()
    y = np.concatenate([t.label for t, _, _ in tested]).astype(np.int8)
    p = np.concatenate([q for _, q, _ in tested])
    called = np.concatenate([q >= thr for _, q, thr in tested])
    by_recording: dict[str, list[int]] = {}
    alarms: dict[str, list[float]] = {n: [0, 0, 0, 0, 0, 0.0] for n in negative_names}
    for table, q, thr in tested:
        for rec in sorted(set(table.recording.tolist())):
            mask = table.recording == rec
            if rec in alarms:
                rows = table.select(mask)
                legs, people = _people_count(rows, q[mask], thr, config)
                reported, ids, seconds = _tracked_count(rows, q[mask], thr, config, track)
                alarms[rec][0] += len(np.unique(table.scan_index[mask]))
                alarms[rec][1] += legs
                alarms[rec][2] += people
                alarms[rec][3] += reported
                alarms[rec][4] += ids
                alarms[rec][5] += seconds
            else:
                hit = by_recording.setdefault(rec, [0, 0])
                hit[0] += int(np.sum(q[mask] >= thr))
                hit[1] += int(np.sum(mask))
    negatives = [
        NegativeScores(
            n,
            int(s),
            legs / max(s, 1),
            people / max(s, 1),
            reported / max(s, 1),
            60.0 * ids / seconds if seconds > 0.0 else 0.0,
        )
        for n, (s, legs, people, reported, ids, seconds) in alarms.items()
    ]
    return Scoreboard(
        name=name,
        how=how,
        thresholds=sorted({round(thr, 4) for _, _, thr in tested}),
        legs=_leg_scores(y, p, called),
        by_recording={k: v[0] / v[1] for k, v in sorted(by_recording.items())},
        negatives=negatives,
        trained_on=trained_on,
    )


def _model_config(detector: LegDetector, config: Config) -> Config:
    """The configuration a model's features are extracted with: its segmentation, its set."""
    with_segment = config.model_copy(update={"segment": detector.segment_config})
    return with_segment.with_overrides("features", feature_set=detector.feature_set.name)


def score_model(model: LoadedModel, folder: Path, config: Config | None = None) -> Scoreboard:
    """Score a model file as it is on a folder of real recordings, at its own threshold.

    Args:
        model: The model.
        folder: A folder of the leg_tracker layout.
        config: Settings (its ``detect`` section pairs legs into people).

    Returns:
        The scoreboard; ``trained_on`` names the recordings the model was trained on.
    """
    config = config or Config()
    detector = LegDetector(model, config)
    table = positions.leg_tracker_table(folder, _model_config(detector, config))
    m = model.manifest
    table = model_rows(table, m.history_features, config.detect, m.history_speed)
    positives, negatives = real_groups(table)
    threshold = detector.threshold
    tested = [
        (*scored(t, model.predict_proba(t.values).astype(np.float64), config.detect), threshold)
        for t in [*positives.values(), *negatives.values()]
    ]
    seen = set(model.manifest.training.get("recordings", []) or [])
    trained_on = sorted(name for name in [*positives, *negatives] if name in seen)
    return _scoreboard(
        model.path.name,
        "model file",
        tested,
        list(negatives),
        config.detect,
        trained_on,
        config.track,
    )


def cross_validate(
    name: str,
    recipe: Recipe,
    table: FeatureTable,
    config: Config | None = None,
    progress: Callable[[str], None] | None = None,
) -> Scoreboard:
    """Score a training recipe by grouped cross-validation on a labelled real table.

    Args:
        name: What the recipe is called in the result.
        recipe: Fits a model on a labelled table and chooses its threshold there.
        table: The labelled real table (:func:`legdet.learn.positions.leg_tracker_table`).
        config: Settings (its ``detect`` section pairs legs into people).
        progress: Called with a short message before each fold.

    Returns:
        The scoreboard of the held-out predictions.
    """

    def by_step(train: dict[int, FeatureTable]) -> tuple[Predict, dict[int, float]]:
        predict, threshold = recipe(train[1])
        return predict, {1: threshold}

    return cross_validate_steps(name, by_step, {1: table}, config, progress)[1][0]


def cross_validate_steps(
    name: str,
    recipe: StepRecipe,
    tables: dict[int, FeatureTable],
    config: Config | None = None,
    progress: Callable[[str], None] | None = None,
) -> dict[int, tuple[Scoreboard, Scoreboard]]:
    """Score a recipe by grouped cross-validation at the recordings' resolution and coarser ones.

    The folds are those of the recordings as recorded (``tables[1]``); every fold's model also
    predicts the same held-out recordings and time blocks of each decimated table (the same
    recordings, every ``k``-th beam: :func:`legdet.learn.positions.leg_tracker_table`), scored
    at the recipe's threshold for that factor and at its factor-1 threshold.

    Args:
        name: What the recipe is called in the results.
        recipe: Fits a model on the training side (by factor) and chooses a threshold for each.
        tables: The labelled real tables by decimation factor; factor 1 is required.
        config: Settings (its ``detect`` section pairs legs into people).
        progress: Called with a short message before each fold.

    Returns:
        By factor: the scoreboard at the recipe's threshold for that factor, and the scoreboard
        at its factor-1 threshold (the same for factor 1).
    """
    config = config or Config()
    groups = {k: real_groups(t) for k, t in tables.items()}
    positives, negatives = groups[1]
    all_folds = folds(list(positives), list(negatives))
    own: dict[int, list[tuple[FeatureTable, NDArray[np.float64], float]]] = {k: [] for k in groups}
    native: dict[int, list[tuple[FeatureTable, NDArray[np.float64], float]]] = {
        k: [] for k in groups
    }
    for fold in all_folds:
        if progress is not None:
            progress(f"fold {fold.index + 1}/{len(all_folds)}: {fold.positive}, {fold.negative}")
        training = {k: _training_table(fold, p, n) for k, (p, n) in groups.items()}
        predict, thresholds = recipe(training)
        for k, (k_positives, k_negatives) in groups.items():
            neg = k_negatives[fold.negative].select(_tested_rows(fold, k_negatives, all_folds))
            for whole in (k_positives[fold.positive], neg):
                part, q = scored(whole, predict(whole), config.detect)
                own[k].append((part, q, thresholds[k]))
                native[k].append((part, q, thresholds[1]))
    out = {}
    for k in groups:
        label = name if k == 1 else f"{name}, every {_nth(k)} beam"
        board = _scoreboard(
            label,
            "grouped cross-validation",
            own[k],
            list(negatives),
            config.detect,
            [],
            config.track,
        )
        at_native = board
        if k != 1:
            at_native = _scoreboard(
                f"{label} at the recorded resolution's threshold",
                "grouped cross-validation",
                native[k],
                list(negatives),
                config.detect,
                [],
                config.track,
            )
        out[k] = (board, at_native)
    return out


def _nth(k: int) -> str:
    return {2: "2nd", 3: "3rd"}.get(k, f"{k}th")


def _row(label: str, board: Scoreboard) -> str:
    s = board.legs
    return (
        f"| {label} | {s.precision:.3f} | {s.recall:.3f} | {s.f1:.3f} | {s.pr_auc:.3f} | "
        f"{s.precision_at_recall_0_8:.3f} | {s.precision_at_recall_0_9:.3f} | "
        f"{board.worst_false_legs_per_scan:.3f} | {board.worst_false_people_per_scan:.3f} |"
    )


def scoreboard_markdown(boards: list[Scoreboard]) -> str:
    """Render scoreboards as Markdown: one row each, then the negatives per laser.

    Args:
        boards: The scoreboards.

    Returns:
        Tables: legs (natural distribution), false alarms per laser, the targets.
    """
    lines = [
        "| model | precision | recall | F1 | PR-AUC | P@R0.8 | P@R0.9 | false legs / scan "
        "(worst laser) | false people / scan (worst laser) |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    lines += [
        _row(f"{b.name} ({b.how}{'; trained on these, not held out' if b.trained_on else ''})", b)
        for b in boards
    ]
    lines += [
        "",
        "| model | laser | scans | false legs / scan | false people / scan | false tracks / scan "
        "| false tracks / min |",
    ]
    lines += ["|---|---|---:|---:|---:|---:|---:|"]
    for b in boards:
        lines += [
            f"| {b.name} | {n.name} | {n.scans} | {n.false_legs_per_scan:.3f} | "
            f"{n.false_people_per_scan:.3f} | {n.false_tracks_per_scan:.3f} | "
            f"{n.false_tracks_per_minute:.1f} |"
            for n in b.negatives
        ]
    lines += ["", "| model | " + " | ".join(TARGETS) + " |", "|---|" + "---:|" * len(TARGETS)]
    for b in boards:
        cells = [f"{value:.3f} {'met' if ok else 'NOT met'}" for value, ok in b.targets().values()]
        name = f"{b.name} (not held out)" if b.trained_on else b.name
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    notes = [b for b in boards if b.trained_on]
    for b in notes:
        lines += [
            "",
            f"{b.name} was trained on {', '.join(b.trained_on)}: its figures there are not "
            "held out (see the grouped cross-validation of its recipe).",
        ]
    targets = ", ".join(f"{k} {op} {v}" for k, (op, v) in TARGETS.items())
    lines += ["", f"Targets (issue 'Real robots first', at the shipped threshold): {targets}."]
    return "\n".join(lines) + "\n"


def write_scoreboard(boards: list[Scoreboard], out: Path) -> Path:
    """Write scoreboards as JSON, atomically.

    Args:
        boards: The scoreboards.
        out: The JSON file.

    Returns:
        The path written.
    """
    with atomic_write(out) as tmp:
        tmp.write_text(json.dumps([b.as_dict() for b in boards], indent=2), encoding="utf-8")
    return out


@dataclass(frozen=True)
class StandingScores:
    """People found on a standing scanner's recording, against labels from its background.

    The recording has no hand labels: :func:`legdet.learn.background.background_table` labels
    its static background (0) and the legs of people tracked walking (1). A detected person is
    on the background when every labelled segment near it is background.

    Attributes:
        name: The recording.
        scans: Scans.
        scans_with_walkers: Scans where the background labels hold walking legs.
        scans_found: Of those, scans where a detected person is on such legs.
        people: People detected.
        on_walkers: People on walking legs.
        on_background: People on the static background (false people).
        held_out: False when the model was trained on this recording.
    """

    name: str
    scans: int
    scans_with_walkers: int
    scans_found: int
    people: int
    on_walkers: int
    on_background: int
    held_out: bool = True

    def __add__(self, other: StandingScores) -> StandingScores:
        """The counts of two parts of one recording together."""
        return StandingScores(
            self.name or other.name,
            self.scans + other.scans,
            self.scans_with_walkers + other.scans_with_walkers,
            self.scans_found + other.scans_found,
            self.people + other.people,
            self.on_walkers + other.on_walkers,
            self.on_background + other.on_background,
            self.held_out and other.held_out,
        )


def standing_counts(
    labels: FeatureTable, p: NDArray[np.float64], threshold: float, config: DetectConfig
) -> StandingScores:
    """Count people on a standing scanner's recording against labels from its background.

    People are paired from the rows called legs exactly as the detector pairs them
    (:func:`legdet.detect.people.pair_legs`); a person is on walkers when a labelled leg lies
    within :data:`PERSON_RADIUS_M`, on the background when every labelled segment there is
    background.

    Args:
        labels: Every segment of the recording (labels 1, 0 and -1), rows in scan order.
        p: Leg probability of every row.
        threshold: Leg threshold.
        config: Detection settings that pair legs into people.

    Returns:
        The counts (``name``: the recording of the first row).
    """
    scans = np.unique(labels.scan_index)  # rows come in scan order: each scan's rows a slice
    ends = np.r_[scans, scans[-1] + 1] if scans.size else np.zeros(1, np.int64)
    bounds = np.asarray(np.searchsorted(labels.scan_index, ends), np.int64)
    walkers = found = people = on_walkers = on_background = 0
    for k in range(scans.size):
        rows = slice(bounds[k], bounds[k + 1])
        x, y, label = labels.x[rows], labels.y[rows], labels.label[rows]
        called = bounds[k] + np.flatnonzero(p[rows] >= threshold)
        found_people = _people_of(labels, p, called, config)
        has_walkers = bool(np.any(label == LABEL_LEG))
        walkers += has_walkers
        people += found_people.n
        hit = False
        for px, py in zip(found_people.x, found_people.y, strict=True):
            near = label[np.hypot(x - px, y - py) < PERSON_RADIUS_M]
            if np.any(near == LABEL_LEG):
                on_walkers += 1
                hit = True
            elif near.size and np.all(near == LABEL_NOT_LEG):
                on_background += 1
        found += hit and has_walkers
    name = str(labels.recording[0]) if labels.n_rows else ""
    return StandingScores(name, int(scans.size), walkers, found, people, on_walkers, on_background)


def standing_table(bag: Path, config: Config) -> FeatureTable:
    """Every segment of a standing scanner's recording, labelled by its background.

    Args:
        bag: A bag recorded by a scanner that stood still (its first LaserScan topic is read).
        config: Settings (``background`` labels; the features to extract).

    Returns:
        One row per segment, labelled 1, 0 or -1 (:func:`legdet.learn.background.background_table`).

    Raises:
        DataFileError: If the bag has no LaserScan topic, or as the background labels.
    """
    from legdet.io.bags import laserscan_topics  # noqa: PLC0415 - the bench only
    from legdet.learn.background import background_table  # noqa: PLC0415

    topics = laserscan_topics(bag)
    if not topics:
        msg = f"{bag}: no LaserScan topic"
        raise DataFileError(msg)
    return background_table(bag, topics[0], config)


def score_standing(model: LoadedModel, bag: Path, config: Config | None = None) -> StandingScores:
    """Detect people on a standing scanner's recording; score them by its background labels.

    Args:
        model: The model.
        bag: A bag recorded by a scanner that stood still (its first LaserScan topic is read).
        config: Settings (``background`` labels, ``detect`` pairs legs into people).

    Returns:
        The counts.
    """
    config = config or Config()
    detector = LegDetector(model, config)
    labels = standing_table(bag, _model_config(detector, config))
    m = model.manifest
    labels = model_rows(labels, m.history_features, config.detect, m.history_speed)
    p = smooth_rows(
        labels,
        model.predict_proba(labels.values).astype(np.float64),
        HistorySettings.of(config.detect),
    )
    scores = standing_counts(labels, p, detector.threshold, config.detect)
    seen = set(model.manifest.training.get("recordings", []) or [])
    return replace(scores, held_out=scores.name not in seen)


def standing_markdown(rows: list[tuple[str, StandingScores]]) -> str:
    """Render standing-scanner scores, one row per model."""
    lines = [
        "| model | recording | scans | scans with walkers | of them found | people | on walkers "
        "| on the background |",
        "|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    lines += [
        f"| {model}{'' if s.held_out else ' (trained on it, not held out)'} | {s.name} | "
        f"{s.scans} | {s.scans_with_walkers} | {s.scans_found} | "
        f"{s.people} | {s.on_walkers} | {s.on_background} |"
        for model, s in rows
    ]
    return "\n".join(lines) + "\n"
