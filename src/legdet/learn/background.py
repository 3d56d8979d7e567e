"""Labels from a standing scanner's background: static segments are negatives, walkers' legs legs.

A scanner that stands still sees the same room in every scan; people walking past cover a beam
only now and then. :func:`fit_background` takes, per beam, a high quantile of its ranges over the
recording (a beam with no return counting as farthest) as the background range, and refuses a
recording in which most beams are not steady (a moving scanner). :func:`label_by_background`
then labels each segment of the recording:

- **0 (not a leg)**: at least ``min_point_share`` of its points lie at (or behind) their beams'
  background range: the static room.
- **1 (leg)**: a foreground segment (at least ``min_point_share`` of its points in front of the
  background, at most ``max_leg_width_m`` wide) that belongs to a person tracked over at least
  ``min_track_scans`` scans who travels at least ``min_travel_m``, whose legs change the lead at
  least ``min_alternations`` times (the alternating steps of a walk), and who moves at a walking
  speed (``min_speed_mps`` to ``max_speed_mps``) around that scan.
- **-1 (unknown)**: everything else: mixed segments, foreground that stands still or does not
  walk like a person, short tracks.

People are foreground segments closer than ``person_radius_m`` in one scan; they are followed
from scan to scan by an optimal assignment of their centres within the distance a person can
walk in the time between the scans (:func:`legdet.assignment.linear_sum_assignment`).
Everything static is background, so a person who stands still through most of the recording is
taken for background; such recordings need another labelling.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from legdet.assignment import linear_sum_assignment
from legdet.config import BackgroundConfig, Config
from legdet.errors import DataFileError
from legdet.features.table import LABEL_LEG, LABEL_NOT_LEG, LABEL_UNKNOWN, FeatureTable
from legdet.io.bags import read_scans
from legdet.pipeline import extract_features
from legdet.segment.segments import Segments
from legdet.sensors.laser import Scan

__all__ = [
    "BackgroundAgreement",
    "BackgroundModel",
    "agreement",
    "background_labels",
    "background_table",
    "fit_background",
    "label_by_background",
]

logger = logging.getLogger(__name__)

_FAR_COST = 1e6  # a gated pair in the assignment: finite, so that a solution always exists


@dataclass(frozen=True)
class BackgroundModel:
    """The background of a standing scanner's recording, per beam.

    Attributes:
        range_m: Background range of each beam (m), shape (n_beams,); +inf for a beam that
            mostly returns nothing (free space), NaN for a beam that never had a reading.
        steady: Share of each beam's readings at its background range, shape (n_beams,); NaN
            for a beam that never had a reading.
        n_scans: Number of scans it was made from.
    """

    range_m: NDArray[np.float64]
    steady: NDArray[np.float64]
    n_scans: int

    def steady_share_of_beams(self, steady_share: float) -> float:
        """Share of the beams with readings whose ``steady`` is at least ``steady_share``."""
        seen = np.isfinite(self.steady)
        if not seen.any():
            return 0.0
        return float(np.mean(self.steady[seen] >= steady_share))


def _readings(scans: Sequence[Scan], where: str) -> NDArray[np.float32]:
    """Ranges (n_scans, n_beams): returns as measured, free beams +inf, unknown beams NaN."""
    n_beams = {scan.n_beams for scan in scans}
    if len(n_beams) != 1:
        msg = (
            f"{where}: scans of {', '.join(map(str, sorted(n_beams)))} beams; a background "
            "needs one beam count"
        )
        raise DataFileError(msg)
    rows = []
    for scan in scans:
        r = np.asarray(scan.ranges, np.float32)
        with np.errstate(invalid="ignore"):
            is_free = (r == np.inf) | (np.isfinite(r) & (r > scan.range_max))
        rows.append(np.where(scan.is_return, r, np.where(is_free, np.inf, np.nan)))
    return np.array(rows, np.float32)


def fit_background(scans: Sequence[Scan], config: BackgroundConfig, where: str) -> BackgroundModel:
    """Make the background model of a recording and check that its scanner stood still.

    Args:
        scans: The recording's scans, all with the same beams.
        config: Background settings.
        where: The recording, for messages (e.g. ``"run1.bag:/scan"``).

    Returns:
        The background range and steadiness of every beam.

    Raises:
        DataFileError: If there are no scans, the beam count changes, or fewer than
            ``min_steady_beams`` of the beams are steady (the scanner moved).
    """
    if not scans:
        msg = f"{where}: no scans to make a background of"
        raise DataFileError(msg)
    ranges = _readings(scans, where)
    seen = np.isfinite(ranges) | np.isinf(ranges)
    background = np.full(ranges.shape[1], np.nan)
    steady = np.full(ranges.shape[1], np.nan)
    has = seen.any(axis=0)
    if has.any():
        # inverted_cdf picks a reading (no interpolation between a range and +inf).
        background[has] = np.nanquantile(
            ranges[:, has], config.quantile, axis=0, method="inverted_cdf"
        )
        tolerance = _tolerance(background, config)
        with np.errstate(invalid="ignore"):
            at = (np.abs(ranges - background) <= tolerance) | (
                np.isinf(ranges) & np.isinf(background)
            )
        steady[has] = at[:, has].sum(axis=0) / seen[:, has].sum(axis=0)
    model = BackgroundModel(range_m=background, steady=steady, n_scans=len(scans))
    share = model.steady_share_of_beams(config.steady_share)
    if share < config.min_steady_beams:
        msg = (
            f"{where}: the scanner moves: only {share:.0%} of the beams keep their range "
            f"(at least {config.steady_share:.0%} of the time) over {len(scans)} scans; the "
            f"background labels need a standing scanner (at least {config.min_steady_beams:.0%} "
            "steady beams)"
        )
        raise DataFileError(msg)
    logger.info("%s: background of %d scans, %.0f%% steady beams", where, len(scans), 100 * share)
    return model


def _tolerance(background: NDArray[np.float64], config: BackgroundConfig) -> NDArray[np.float64]:
    with np.errstate(invalid="ignore"):
        far = np.where(np.isfinite(background), background, 0.0)
    return config.range_tolerance_m + config.range_tolerance_fraction * far


@dataclass
class _Track:
    """One person followed over scans (mutable while tracking)."""

    stamps: list[float] = field(default_factory=list)
    centres: list[NDArray[np.float64]] = field(default_factory=list)
    members: list[NDArray[np.int64]] = field(default_factory=list)

    def add(self, stamp: float, centre: NDArray[np.float64], rows: NDArray[np.int64]) -> None:
        self.stamps.append(stamp)
        self.centres.append(centre)
        self.members.append(rows)


def _people(xy: NDArray[np.float64], radius_m: float) -> NDArray[np.int64]:
    """Group of each point: connected components of the points closer than ``radius_m``."""
    n = xy.shape[0]
    near = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1)) < radius_m
    group = np.full(n, -1, np.int64)
    for start in range(n):
        if group[start] >= 0:
            continue
        group[start] = start
        todo = [start]
        while todo:
            i = todo.pop()
            fresh = np.flatnonzero(near[i] & (group < 0))
            group[fresh] = start
            todo.extend(fresh.tolist())
    return np.unique(group, return_inverse=True)[1].astype(np.int64)


def _track_people(
    rows: NDArray[np.int64], table: FeatureTable, config: BackgroundConfig
) -> list[_Track]:
    """Follow the people made of the foreground ``rows`` through the recording."""
    done: list[_Track] = []
    active: list[_Track] = []
    scan_of = table.scan_index[rows]
    cuts = np.flatnonzero(np.diff(scan_of)) + 1
    for part in np.split(rows, cuts) if rows.size else []:
        stamp = float(table.stamp[part[0]])
        xy = np.column_stack([table.x[part], table.y[part]])
        group = _people(xy, config.person_radius_m)
        n_people = int(group.max()) + 1
        centres = np.array([xy[group == g].mean(axis=0) for g in range(n_people)])
        alive = [t for t in active if stamp - t.stamps[-1] <= config.max_scan_gap_s]
        done += [t for t in active if stamp - t.stamps[-1] > config.max_scan_gap_s]
        cost = np.full((len(alive), n_people), _FAR_COST)
        for i, track in enumerate(alive):
            gate = config.max_speed_mps * (stamp - track.stamps[-1]) + config.gate_margin_m
            distance = np.hypot(*(centres - track.centres[-1]).T)
            cost[i] = np.where(distance <= gate, distance, _FAR_COST)
        track_of, person_of, _ = linear_sum_assignment(cost)
        taken = np.zeros(n_people, np.bool_)
        for i, g in zip(track_of.tolist(), person_of.tolist(), strict=True):
            if cost[i, g] < _FAR_COST:
                alive[i].add(stamp, centres[g], part[group == g])
                taken[g] = True
        for g in np.flatnonzero(~taken).tolist():
            track = _Track()
            track.add(stamp, centres[g], part[group == g])
            alive.append(track)
        active = alive
    return done + active


def _walking_rows(track: _Track, table: FeatureTable, config: BackgroundConfig) -> list[int]:
    """Rows of a track's legs in the scans where it walks; none if it does not walk like people."""
    n = len(track.stamps)
    centres = np.array(track.centres)
    if n < config.min_track_scans:
        return []
    if float(np.hypot(*(centres[-1] - centres[0]))) < config.min_travel_m:
        return []
    stamps = np.array(track.stamps)
    w = config.speed_window_scans
    rows: list[int] = []
    leads: list[float] = []
    for i in range(n):
        j0, j1 = max(0, i - w), min(n - 1, i + w)
        step = centres[j1] - centres[j0]
        distance = float(np.hypot(*step))
        speed = distance / max(float(stamps[j1] - stamps[j0]), 1e-9)
        if not config.min_speed_mps <= speed <= config.max_speed_mps:
            continue
        rows += track.members[i].tolist()
        members = track.members[i]
        if members.size == 2:
            ahead = step / distance
            offset = np.column_stack([table.x[members], table.y[members]]) - centres[i]
            along = offset @ ahead
            left = offset @ np.array([-ahead[1], ahead[0]])
            lead = float(along[np.argmax(left)] - along[np.argmin(left)])
            if abs(lead) >= config.min_step_m:
                leads.append(lead)
    alternations = int(np.count_nonzero(np.diff(np.sign(leads)) != 0)) if leads else 0
    return rows if alternations >= config.min_alternations else []


def _widths(segments: Segments) -> NDArray[np.float64]:
    first, last = segments.offsets[:-1], segments.offsets[1:] - 1
    return np.hypot(segments.x[last] - segments.x[first], segments.y[last] - segments.y[first])


def label_by_background(
    segments: Segments, table: FeatureTable, model: BackgroundModel, config: BackgroundConfig
) -> FeatureTable:
    """Label the segments of a recording from its background and the people walking past.

    Args:
        segments: The recording's segments (from :func:`legdet.pipeline.extract_features`).
        table: Their feature table (one row per segment, in the same order).
        model: The recording's background.
        config: Background settings.

    Returns:
        The table labelled 0 (background), 1 (legs of people walking) or -1 (unknown).

    Raises:
        DataFileError: If the segments and the table differ in length.
    """
    if segments.n_segments != table.n_rows:
        msg = (
            f"background labels: {segments.n_segments} segments but {table.n_rows} table rows; "
            "expected the rows of these segments"
        )
        raise DataFileError(msg)
    label = np.full(table.n_rows, LABEL_UNKNOWN, np.int8)
    if table.n_rows == 0:
        return table.with_labels(label)
    background = model.range_m[segments.beam]
    with np.errstate(invalid="ignore"):
        at_background = np.hypot(segments.x, segments.y) >= background - _tolerance(
            background, config
        )
    starts = segments.offsets[:-1]
    share = np.add.reduceat(at_background.astype(np.float64), starts) / segments.sizes
    steady = np.add.reduceat(np.nan_to_num(model.steady[segments.beam]), starts) / segments.sizes
    label[(share >= config.min_point_share) & (steady >= config.min_negative_steady)] = (
        LABEL_NOT_LEG
    )
    is_foreground = (1.0 - share >= config.min_point_share) & (
        _widths(segments) <= config.max_leg_width_m
    )
    foreground = np.flatnonzero(is_foreground).astype(np.int64)
    foreground = foreground[np.argsort(table.scan_index[foreground], kind="stable")]
    for track in _track_people(foreground, table, config):
        label[_walking_rows(track, table, config)] = LABEL_LEG
    return table.with_labels(label)


def background_labels(
    scans: Sequence[Scan], config: Config, *, source: str, recording: str, where: str | None = None
) -> FeatureTable:
    """Extract the features of a standing scanner's recording and label them by its background.

    Args:
        scans: The recording's scans, in order.
        config: Segmentation, feature and background settings.
        source: Kind of source (``sim``, ``bag``, ``file``), stored in every row.
        recording: Name of the recording, stored in every row.
        where: The recording in error messages (e.g. the bag and topic); None: ``recording``.

    Returns:
        One row per segment, labelled 0, 1 or -1 (see :func:`label_by_background`).

    Raises:
        DataFileError: As :func:`fit_background` (no scans, a changing beam count, a moving
            scanner).
    """
    model = fit_background(scans, config.background, recording if where is None else where)
    segments, table = extract_features(scans, config, source=source, recording=recording)
    labelled = label_by_background(segments, table, model, config.background)
    note = (
        "background: segments at each beam's background range not legs; foreground segments "
        "of people tracked walking legs; others unknown"
    )
    return replace(labelled, metadata={**labelled.metadata, "labels": note})


def background_table(
    bag: Path, scan_topic: str, config: Config, recording: str | None = None
) -> FeatureTable:
    """Read a bag of a standing scanner and label its segments by its background.

    Args:
        bag: A ROS 1 ``.bag`` file, a ROS 2 bag directory, or its ``.db3``/``.mcap`` file.
        scan_topic: The LaserScan topic.
        config: Segmentation, feature and background settings.
        recording: Recording name stored in every row; None gives ``"{bag name}:{scan_topic}"``.

    Returns:
        One row per segment, labelled 0, 1 or -1; source ``bag``.

    Raises:
        DataFileError: If the bag or topic cannot be read, or as :func:`fit_background` (the
            message names the bag and the topic).
    """
    bag = Path(bag)
    scans = list(read_scans(bag, scan_topic))
    name = f"{bag.name}:{scan_topic}" if recording is None else recording
    return background_labels(
        scans, config, source="bag", recording=name, where=f"{bag}:{scan_topic}"
    )


@dataclass(frozen=True)
class BackgroundAgreement:
    """How background labels agree with hand labels of the same segments.

    Attributes:
        n_rows: Segments.
        legs: Segments the background labels legs.
        legs_correct: ... that the hand labels leg too.
        negatives: Segments the background labels not legs.
        negatives_hand_legs: ... that the hand labels leg (wrong).
        hand_legs: Segments the hand labels leg.
    """

    n_rows: int
    legs: int
    legs_correct: int
    negatives: int
    negatives_hand_legs: int
    hand_legs: int

    @property
    def precision(self) -> float:
        """Share of the background's legs that are hand-labelled legs (1.0 with none)."""
        return self.legs_correct / self.legs if self.legs else 1.0

    @property
    def recall(self) -> float:
        """Share of the hand-labelled legs that the background labels legs (0.0 with none)."""
        return self.legs_correct / self.hand_legs if self.hand_legs else 0.0

    @property
    def unknown(self) -> int:
        """Segments the background leaves unknown."""
        return self.n_rows - self.legs - self.negatives


def agreement(background: FeatureTable, hand: FeatureTable) -> BackgroundAgreement:
    """Compare background labels with hand labels (1 leg, others unknown) of the same rows.

    Args:
        background: Labelled by :func:`background_labels`.
        hand: The same rows, labelled leg (1) where a hand-labelled leg is.

    Returns:
        The counts.

    Raises:
        DataFileError: If the tables do not hold the same segments.
    """
    if background.n_rows != hand.n_rows or not (
        np.array_equal(background.scan_index, hand.scan_index)
        and np.array_equal(background.segment_index, hand.segment_index)
    ):
        msg = (
            f"background agreement: tables of {background.n_rows} and {hand.n_rows} rows hold "
            "different segments; expected the same segments"
        )
        raise DataFileError(msg)
    is_leg, is_hand_leg = background.label == LABEL_LEG, hand.label == LABEL_LEG
    is_negative = background.label == LABEL_NOT_LEG
    return BackgroundAgreement(
        n_rows=background.n_rows,
        legs=int(is_leg.sum()),
        legs_correct=int((is_leg & is_hand_leg).sum()),
        negatives=int(is_negative.sum()),
        negatives_hand_legs=int((is_negative & is_hand_leg).sum()),
        hand_legs=int(is_hand_leg.sum()),
    )
