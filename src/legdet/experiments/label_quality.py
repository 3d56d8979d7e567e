"""How good the auto-labels are: the labeller on simulated scans, against the simulator's truth.

Each simulated scan is paired with its camera frame (:mod:`legdet.sim.camera`: the true knees and
ankles at the image time as ``Frame.truth``, a blank picture, since the synthetic backend reads no
pixels), labelled by :func:`legdet.autolabel.run.autolabel_pairs` with the synthetic keypoint
backend, and each segment's auto-label is compared with its ground-truth label
(:func:`legdet.sim.labels.label_segments`: 1 leg, 0 not a leg, -1 ambiguous) row by row.

* **Precision**: of the segments auto-labelled legs, the share that truly are legs; segments whose
  truth is ambiguous (-1: two people's legs in one segment, a leg merged with a chair leg) are
  counted apart (``ambiguous_legs``) and left out.
* **Recall of the legs in view**: of the true leg segments *in view*, the share auto-labelled legs.
  A true leg segment is in view when, with the true calibration, all its points (in the scan
  plane) and the knee and ankle of the leg it belongs to (both legs for one blob of a long skirt)
  project inside the image at the image time: what a perfect pose model and labeller could find.
* **Wrong negatives**: of the segments auto-labelled not legs, the share that truly are legs (they
  teach a classifier the wrong thing).

The synthetic backend sees the scene with the true calibration; the labeller may be given a
perturbed one (:func:`legdet.sim.camera.perturb_calibration`), as after an imperfect extrinsic
calibration.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import NDArray

from legdet.autolabel.keypoints import Frame
from legdet.autolabel.synthetic import SyntheticPose
from legdet.config import Config
from legdet.errors import FeatureError
from legdet.features.table import LABEL_LEG, LABEL_NOT_LEG, LABEL_UNKNOWN, FeatureTable
from legdet.pipeline import extract_features
from legdet.segment.segments import Segments
from legdet.sensors.camera import Calibration
from legdet.sensors.laser import Scan
from legdet.sim.camera import image_stamp, sim_calibration, truth_keypoints
from legdet.sim.labels import label_segments, majority_objects
from legdet.sim.recording import Recording
from legdet.sim.scenarios import make_scenario
from legdet.sim.simulate import LEG_ID_BASE, simulate
from legdet.sim.world import ObjectClass

__all__ = [
    "QUALITY_SCENARIOS",
    "LabelQuality",
    "autolabel_simulated",
    "autolabel_with_quality",
    "compare_labels",
    "label_quality",
    "legs_in_view",
    "quality_markdown",
    "quality_recordings",
    "recording_pairs",
]

QUALITY_SCENARIOS = ("single", "group", "random")
"""Scenarios the quality is measured on: one walker, a crowd (occlusion), furnished rooms."""


@dataclass(frozen=True)
class LabelQuality:
    """Auto-labels against the truth (counts of segments).

    Attributes:
        scans: Scans labelled.
        segments: Segments of those scans.
        legs_in_view: True leg segments in view.
        legs_found: ... of which auto-labelled legs.
        auto_legs: Segments auto-labelled legs.
        true_legs: ... that are true legs.
        false_legs: ... that are truly not legs.
        ambiguous_legs: ... whose truth is ambiguous.
        negatives: Segments auto-labelled not legs.
        wrong_negatives: ... that are true legs.
        unknown: Segments auto-labelled unknown (out of view, ignore zones, nobody matched).
    """

    scans: int
    segments: int
    legs_in_view: int
    legs_found: int
    auto_legs: int
    true_legs: int
    false_legs: int
    ambiguous_legs: int
    negatives: int
    wrong_negatives: int
    unknown: int

    @property
    def precision(self) -> float:
        """True legs / (true + false legs) among the auto-labelled legs (1.0 when none)."""
        decided = self.true_legs + self.false_legs
        return self.true_legs / decided if decided else 1.0

    @property
    def recall(self) -> float:
        """Legs found / true legs in view (0.0 when none are in view)."""
        return self.legs_found / self.legs_in_view if self.legs_in_view else 0.0

    @property
    def negative_error(self) -> float:
        """Wrong negatives / auto-labelled negatives (0.0 when none)."""
        return self.wrong_negatives / self.negatives if self.negatives else 0.0

    def __add__(self, other: LabelQuality) -> LabelQuality:
        """Add the counts of two measurements."""
        return LabelQuality(**{k: getattr(self, k) + getattr(other, k) for k in _COUNTS})

    def as_dict(self) -> dict[str, float | int]:
        """Return the counts and rates as plain data."""
        return {
            **asdict(self),
            "precision": self.precision,
            "recall": self.recall,
            "negative_error": self.negative_error,
        }


_COUNTS = tuple(LabelQuality.__dataclass_fields__)


def quality_recordings(n_scans: int, seed: int = 0) -> list[Recording]:
    """Simulate the recordings the quality is measured on: :data:`QUALITY_SCENARIOS`.

    Args:
        n_scans: Scans in all, shared evenly between the scenarios (at least one each).
        seed: Seed of the scenarios.

    Returns:
        One recording per scenario.
    """
    each = max(1, n_scans // len(QUALITY_SCENARIOS))
    return [simulate(make_scenario(name, seed, each), Config().sim) for name in QUALITY_SCENARIOS]


def recording_pairs(
    recording: Recording, calibration: Calibration, *, render: bool = False
) -> Iterator[tuple[Scan, Frame]]:
    """Yield each scan of a recording with its camera frame (truth at the image time).

    Args:
        recording: The recording.
        calibration: The simulated camera (its image size; the picture when rendering).
        render: Draw the picture (:func:`~legdet.sim.camera.render_image`); otherwise the frame
            holds a blank image, enough for the synthetic backend.

    Yields:
        (scan, frame) pairs, one per scan.
    """
    from legdet.sim.camera import render_image  # noqa: PLC0415 - only when drawing

    cam = calibration.camera
    blank = np.zeros((cam.height, cam.width, 3), np.uint8)
    blank.setflags(write=False)
    for k, scan in enumerate(recording.scans()):
        image = render_image(recording, k, calibration) if render else blank
        truth = truth_keypoints(recording, k)
        yield scan, Frame(image=image, stamp=image_stamp(recording, k), truth=truth)


def autolabel_simulated(
    recording: Recording,
    config: Config,
    *,
    calibration: Calibration | None = None,
    labeller_calibration: Calibration | None = None,
    seed: int = 0,
) -> FeatureTable:
    """Auto-label a simulated recording with the synthetic keypoint backend.

    Args:
        recording: The recording.
        config: Segmentation, features and the auto-labelling settings (with the synthetic
            backend's noise).
        calibration: The true camera (default :func:`~legdet.sim.camera.sim_calibration`).
        labeller_calibration: What the labeller believes (default: the true one).
        seed: Seed of the synthetic backend.

    Returns:
        The auto-labelled feature table, rows in :func:`legdet.pipeline.extract_features` order.
    """
    from legdet.autolabel.run import autolabel_pairs  # noqa: PLC0415 - run imports the backends

    true = calibration or sim_calibration()
    believed = labeller_calibration or true
    detector = SyntheticPose(true, config.autolabel, seed)
    chunks = autolabel_pairs(
        recording_pairs(recording, true),
        detector,
        believed,
        config,
        recording=recording.scenario,
        source="sim",
    )
    return FeatureTable.concatenate([chunk.table for chunk in chunks])


def legs_in_view(
    recording: Recording, segments: Segments, calibration: Calibration
) -> NDArray[np.bool_]:
    """Whether each segment is a leg that is in view (see the module docstring).

    Args:
        recording: The recording the segments are of (all its scans, in order).
        segments: Its segments.
        calibration: The true camera.

    Returns:
        Per segment: it hits a leg, and it and that leg's knee and ankle are in the image.
    """
    n = segments.n_segments
    if n == 0:
        return np.zeros(0, bool)
    _, point_ok = calibration.project_scan_points(segments.x, segments.y)
    inside = np.logical_and.reduceat(point_ok, segments.offsets[:-1])
    obj, _ = majority_objects(segments, recording.hit_id)
    lookup = dict(zip(recording.object_id.tolist(), recording.object_class.tolist(), strict=True))
    kind = np.array([lookup.get(int(i), 0) for i in obj], np.int64)
    is_leg = (obj >= LEG_ID_BASE) & np.isin(kind, [ObjectClass.LEG, ObjectClass.LEGS_MERGED])
    person = np.where(is_leg, (obj - LEG_ID_BASE) // 2, -1)
    side = np.where(is_leg, (obj - LEG_ID_BASE) % 2, 0)
    merged = kind == ObjectClass.LEGS_MERGED
    seen = np.zeros(n, bool)
    for k in np.unique(segments.scan_index[is_leg & inside]).tolist():
        truth = truth_keypoints(recording, k)  # (people, 4, 3), rows of scan k
        _, ok = calibration.project(truth.reshape(-1, 3))
        ok = ok.reshape(-1, 4)
        leg_ok = ok[:, :2] & ok[:, 2:]  # knee and ankle of the left, right leg
        ids = recording.person_id[recording.person_scan == k]
        rows = np.flatnonzero((segments.scan_index == k) & is_leg & inside)
        order = np.argsort(ids)
        at = order[np.minimum(np.searchsorted(ids[order], person[rows]), ids.size - 1)]
        found = ids[at] == person[rows]
        both = leg_ok[at].all(axis=1)
        one = leg_ok[at, side[rows]]
        seen[rows] = found & np.where(merged[rows], both, one)
    return seen


def compare_labels(
    auto: NDArray[np.int8], truth: NDArray[np.int8], in_view: NDArray[np.bool_], scans: int
) -> LabelQuality:
    """Count the auto-labels against the truth, segment by segment.

    Args:
        auto: Auto-label per segment (1, 0, -1).
        truth: Ground-truth label per segment (1, 0, -1), same rows.
        in_view: Whether each segment is a true leg in view (:func:`legs_in_view`).
        scans: Number of scans they come from.

    Returns:
        The counts.

    Raises:
        FeatureError: If the arrays do not have the same length.
    """
    if not auto.shape == truth.shape == in_view.shape:
        msg = (
            f"compare_labels: auto {auto.shape}, truth {truth.shape} and in_view "
            f"{in_view.shape} must have one row per segment each"
        )
        raise FeatureError(msg)
    leg = auto == LABEL_LEG
    neg = auto == LABEL_NOT_LEG
    return LabelQuality(
        scans=scans,
        segments=int(auto.size),
        legs_in_view=int(np.sum(in_view & (truth == LABEL_LEG))),
        legs_found=int(np.sum(in_view & (truth == LABEL_LEG) & leg)),
        auto_legs=int(leg.sum()),
        true_legs=int(np.sum(leg & (truth == LABEL_LEG))),
        false_legs=int(np.sum(leg & (truth == LABEL_NOT_LEG))),
        ambiguous_legs=int(np.sum(leg & (truth == LABEL_UNKNOWN))),
        negatives=int(neg.sum()),
        wrong_negatives=int(np.sum(neg & (truth == LABEL_LEG))),
        unknown=int(np.sum(auto == LABEL_UNKNOWN)),
    )


def autolabel_with_quality(
    recording: Recording,
    config: Config,
    *,
    calibration: Calibration | None = None,
    labeller_calibration: Calibration | None = None,
    seed: int = 0,
) -> tuple[FeatureTable, FeatureTable, LabelQuality]:
    """Auto-label a simulated recording and count its labels against the truth.

    Args:
        recording: The recording.
        config: Settings, the synthetic backend's noise and the labelling rule among them.
        calibration: The true camera (default :func:`~legdet.sim.camera.sim_calibration`).
        labeller_calibration: What the labeller believes (default: the true one).
        seed: Seed of the synthetic backend.

    Returns:
        The auto-labelled table, the same rows with the ground-truth labels, and the counts.

    Raises:
        FeatureError: If the labeller's rows do not line up with the truth's.
    """
    true = calibration or sim_calibration()
    segments, table = extract_features(
        recording.scans(), config, source="sim", recording=recording.scenario
    )
    truth = label_segments(
        segments, recording.hit_id, recording.hit_class, beam_person=recording.beam_person()
    )
    auto = autolabel_simulated(
        recording, config, calibration=true, labeller_calibration=labeller_calibration, seed=seed
    )
    if auto.n_rows != table.n_rows or not (
        np.array_equal(auto.scan_index, table.scan_index)
        and np.array_equal(auto.segment_index, table.segment_index)
    ):
        msg = (
            f"auto-label quality: {recording.scenario}: the auto-labelled table has "
            f"{auto.n_rows} rows, the truth {table.n_rows}, or their scans and segments "
            "differ; expected the rows of extract_features for the same scans"
        )
        raise FeatureError(msg)
    in_view = legs_in_view(recording, segments, true)
    quality = compare_labels(auto.label, truth, in_view, recording.n_scans)
    return auto, table.with_labels(truth), quality


def label_quality(
    recordings: Sequence[Recording],
    config: Config,
    *,
    calibration: Calibration | None = None,
    labeller_calibration: Calibration | None = None,
    seed: int = 0,
) -> LabelQuality:
    """Auto-label simulated recordings and count the labels against the truth.

    Args:
        recordings: The recordings.
        config: Settings, the synthetic backend's noise and the labelling rule among them.
        calibration: The true camera (default :func:`~legdet.sim.camera.sim_calibration`).
        labeller_calibration: What the labeller believes (default: the true one).
        seed: Seed of the synthetic backend.

    Returns:
        The counts over all recordings.

    Raises:
        FeatureError: If the labeller's rows do not line up with the truth's.
    """
    total = LabelQuality(**dict.fromkeys(_COUNTS, 0))
    for recording in recordings:
        _, _, quality = autolabel_with_quality(
            recording,
            config,
            calibration=calibration,
            labeller_calibration=labeller_calibration,
            seed=seed,
        )
        total += quality
    return total


def _rate(value: float, of: int) -> str:
    return f"{value:.4f}" if of else "n/a"


def quality_markdown(rows: Sequence[tuple[str, LabelQuality]], first: str = "data") -> str:
    """Label quality as a Markdown table, one row per (name, counts); n/a: nothing to count.

    Args:
        rows: A name (the first column) and the counts of each row.
        first: Heading of the first column.

    Returns:
        The table.
    """
    lines = [
        f"| {first} | scans | precision | recall (legs in view) | wrong negatives | auto legs "
        "| legs in view | false legs | ambiguous legs | negatives | unknown |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for name, q in rows:
        lines.append(
            f"| {name} | {q.scans:,} | {_rate(q.precision, q.true_legs + q.false_legs)} | "
            f"{_rate(q.recall, q.legs_in_view)} | {_rate(q.negative_error, q.negatives)} "
            f"({q.wrong_negatives:,}) | {q.auto_legs:,} | {q.legs_in_view:,} | "
            f"{q.false_legs:,} | {q.ambiguous_legs:,} | {q.negatives:,} | {q.unknown:,} |"
        )
    return "\n".join(lines)
