"""Ground truth for people: read from bags, kept to those the laser sees, paired with predictions.

:func:`read_truth_bag` reads a topic of ``geometry_msgs/PoseArray`` messages, one per scan, each
listing where the people are at that scan's time (the simulator's ``/people``, written by
:func:`legdet.sim.export.write_recording_bag`). Each message pairs with the scan of the nearest
stamp on the scan topic within a tolerance (the message's header stamp; the bag receive time when
that is zero) and takes that scan's index (its position on the scan topic, counting from 0, as
``legdet detect`` numbers scans) and stamp. Positions in the scan's own frame are used as they
are. Positions in another frame (``map``) are moved into the laser frame with the pose of the
laser at the same stamp from a pose topic (``/robot_pose``, PoseStamped or Odometry in that
frame; :mod:`legdet.track.odometry`): ``p_laser = R(-yaw) (p - t)``. The i-th pose of every
message is taken to be the same person (person id i), as the simulator writes them; the tracking
metrics rely on it. A scan without a message is not evaluated (with ``annotated="listed"``, as
``legdet evaluate-people`` pairs bags); one with an empty message has nobody in it.

:func:`keep_visible` then drops the people that the laser barely sees (ground truth that lists
everyone, seen or not), and :func:`align` pairs the scans of predictions and ground truth: by
``scan_index`` when the two agree on the stamp of every scan index they share (to within the
tolerance, or when either side has no stamps), otherwise by stamp (each ground-truth scan takes
the prediction scan of the nearest stamp within the tolerance). Which scans were annotated is
said by ``annotated``: ``all`` (the default, the honest one for a CSV that has rows only where
somebody is) takes every scan of the predictions as annotated, so a prediction scan that the
ground truth does not list has nobody in it and its detections are false positives; ``listed``
takes only the scans the ground truth lists (a bag's messages; an empty message or CSV row marks
a scan with nobody in it) and leaves the other prediction scans out. Ground-truth scans with no
prediction scan are left out either way. :class:`Alignment` counts everything left out.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from legdet.errors import ConfigError, DataFileError
from legdet.io.bags import read_messages, read_scans
from legdet.io.sync import nearest_by_stamp
from legdet.results.positions import ScanPositions
from legdet.sensors.laser import Scan
from legdet.track.odometry import read_poses

__all__ = [
    "DEFAULT_STAMP_TOLERANCE_S",
    "DEFAULT_VISIBLE_MIN_POINTS",
    "DEFAULT_VISIBLE_RADIUS_M",
    "Alignment",
    "AnnotatedScans",
    "align",
    "keep_visible",
    "read_truth_bag",
]

logger = logging.getLogger(__name__)

DEFAULT_STAMP_TOLERANCE_S = 0.05
"""Two scans (or a scan and a message) further apart in time than this are not paired (s)."""

DEFAULT_VISIBLE_RADIUS_M = 0.4
"""Laser points this close to a ground-truth person count as seeing them (m)."""

DEFAULT_VISIBLE_MIN_POINTS = 3
"""A ground-truth person with fewer laser points near them is not visible (points)."""

_POSE_ARRAY = "geometry_msgs/msg/PoseArray"


def _people_messages(
    path: Path, topic: str
) -> tuple[NDArray[np.float64], list[str], list[NDArray[np.float64]]]:
    where = f"{path}:{topic}"
    stamps: list[float] = []
    frames: list[str] = []
    xy: list[NDArray[np.float64]] = []
    for t_ns, message in read_messages(path, topic):
        msgtype = str(getattr(message, "__msgtype__", type(message).__name__))
        if msgtype != _POSE_ARRAY:
            msg = f"{where}: type {msgtype}; expected {_POSE_ARRAY}"
            raise DataFileError(msg)
        stamp = int(message.header.stamp.sec) + int(message.header.stamp.nanosec) * 1e-9
        stamps.append(stamp if stamp else t_ns * 1e-9)
        frames.append(str(message.header.frame_id).lstrip("/"))
        points = [(p.position.x, p.position.y) for p in message.poses]
        xy.append(np.array(points, np.float64).reshape(-1, 2))
    return np.array(stamps), frames, xy


def read_truth_bag(
    path: Path,
    topic: str = "/people",
    *,
    scan_topic: str | None = None,
    pose_topic: str = "/robot_pose",
    min_points: int = DEFAULT_VISIBLE_MIN_POINTS,
    radius_m: float = DEFAULT_VISIBLE_RADIUS_M,
    tolerance_s: float = DEFAULT_STAMP_TOLERANCE_S,
) -> ScanPositions:
    """Read ground-truth people from a bag, in the laser frame of each scan.

    Args:
        path: A ROS 1 ``.bag`` file, a ROS 2 bag directory, or its ``.db3``/``.mcap`` file.
        topic: The PoseArray topic of people positions.
        scan_topic: The LaserScan topic; None picks the only one.
        pose_topic: Poses of the laser in the people's frame, used when that frame is not the
            scan's.
        min_points: Keep only people with at least this many laser points within ``radius_m``
            (:func:`keep_visible`); 0 keeps everyone.
        radius_m: See ``min_points`` (m).
        tolerance_s: Largest time between a message and its scan or pose (s).

    Returns:
        One entry per scan with a message, scores 1, ids the index in the message.

    Raises:
        DataFileError: If the bag or a topic cannot be read, a topic has the wrong type, the
            pose topic is in another frame than the people, or no message pairs with a scan.
    """
    path = Path(path)
    scans = list(read_scans(path, scan_topic))
    scan_stamps = np.array([s.stamp for s in scans])
    stamps, frames, xy = _people_messages(path, topic)
    scan_of = nearest_by_stamp(scan_stamps, stamps, tolerance_s)
    needs_pose = [
        bool(f) and s >= 0 and f != scans[s].frame_id.lstrip("/")
        for f, s in zip(frames, scan_of, strict=True)
    ]
    if any(needs_pose):
        poses = read_poses(path, pose_topic)
        wanted = {f for f, n in zip(frames, needs_pose, strict=True) if n}
        if wanted != {poses.frame_id}:
            msg = (
                f"{path}: people on {topic} are in frame(s) {', '.join(sorted(wanted))} but the "
                f"poses on {pose_topic} in {poses.frame_id!r}; cannot move them into the laser "
                "frame"
            )
            raise DataFileError(msg)
        pose, has_pose = poses.at(stamps, tolerance_s)
        for i in np.flatnonzero(needs_pose):
            if not has_pose[i] or not np.isfinite(pose[i]).all():
                scan_of[i] = -1
                continue
            c, s = math.cos(pose[i, 2]), math.sin(pose[i, 2])
            d = xy[i] - pose[i, :2]
            xy[i] = np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]])
    paired = np.flatnonzero(scan_of >= 0)
    if paired.size < len(xy):
        logger.warning(
            "%s:%s: %d of %d messages have no scan within %g s or no valid pose; left out",
            path,
            topic,
            len(xy) - paired.size,
            len(xy),
            tolerance_s,
        )
    _, first = np.unique(scan_of[paired], return_index=True)
    chosen = paired[np.sort(first)]  # one message per scan: the first
    if chosen.size == 0:
        msg = f"{path}: no message on {topic} pairs with a scan within {tolerance_s} s"
        raise DataFileError(msg)
    truth = ScanPositions.from_scans(
        scan_of[chosen].tolist(), scan_stamps[scan_of[chosen]].tolist(), [xy[i] for i in chosen]
    )
    return keep_visible(
        truth, {int(scan_of[i]): scans[scan_of[i]] for i in chosen}, min_points, radius_m
    )


AnnotatedScans = Literal["all", "listed"]
"""Which scans have ground truth: ``all`` of the predictions' or those ``listed`` in the truth."""


@dataclass(frozen=True)
class Alignment:
    """Predictions and ground truth paired scan by scan, with what was left out.

    Attributes:
        predictions: The predictions of the evaluated scans.
        truth: Their ground truth: scan ``k`` of one is scan ``k`` of the other.
        annotated: ``all`` or ``listed`` (see :func:`align`).
        n_unlisted: Evaluated prediction scans that the ground truth does not list, taken as
            scans with nobody in them (``annotated="all"``; 0 with ``listed``).
        n_prediction_scans_left_out: Prediction scans not evaluated (``listed``: no ground
            truth; both: a second prediction scan nearest to one ground-truth stamp).
        n_predictions_left_out: The positions in those scans.
        n_truth_scans_left_out: Ground-truth scans with no prediction scan.
        n_truth_left_out: The people in those scans.
    """

    predictions: ScanPositions
    truth: ScanPositions
    annotated: AnnotatedScans
    n_unlisted: int
    n_prediction_scans_left_out: int
    n_predictions_left_out: int
    n_truth_scans_left_out: int
    n_truth_left_out: int


def _pair_rows(
    predictions: ScanPositions, truth: ScanPositions, tolerance_s: float
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Return paired (prediction row, ground-truth row) scans, in ground-truth order."""
    _, p_rows, t_rows = np.intersect1d(
        predictions.scan_index, truth.scan_index, assume_unique=True, return_indices=True
    )
    has_stamps = bool(predictions.stamp.any() and truth.stamp.any())
    gaps = np.abs(predictions.stamp[p_rows] - truth.stamp[t_rows])
    by_index = not has_stamps or (p_rows.size > 0 and bool((gaps <= tolerance_s).all()))
    if not by_index:
        logger.info("scan indices of predictions and truth differ in time: pairing by stamp")
        nearest = nearest_by_stamp(predictions.stamp, truth.stamp, tolerance_s)
        t_rows = np.flatnonzero(nearest >= 0)
        p_rows = nearest[t_rows]
        _, first = np.unique(p_rows, return_index=True)  # one truth scan per prediction scan
        t_rows, p_rows = t_rows[np.sort(first)], p_rows[np.sort(first)]
    order = np.argsort(t_rows, kind="stable")
    return p_rows[order].astype(np.int64), t_rows[order].astype(np.int64)


def align(
    predictions: ScanPositions,
    truth: ScanPositions,
    tolerance_s: float = DEFAULT_STAMP_TOLERANCE_S,
    *,
    annotated: AnnotatedScans = "all",
) -> Alignment:
    """Pair the scans of predictions and ground truth (see the module docstring).

    Args:
        predictions: Predicted positions.
        truth: Ground-truth positions.
        tolerance_s: Largest time between two scans taken as one (s).
        annotated: ``all``: every scan of the predictions was annotated, so one that the
            ground truth does not list has nobody in it and its detections are false
            positives; the result is in prediction order, with the predictions' scan indices
            and stamps on both sides. ``listed``: only the scans the ground truth lists were
            annotated (a scan with nobody in it must be listed, empty); the others are left
            out; the result is in ground-truth order.

    Returns:
        The paired scans and the counts of what was left out.

    Raises:
        DataFileError: If no scan pairs up.
        ConfigError: If ``annotated`` is neither ``all`` nor ``listed``.
    """
    if annotated not in ("all", "listed"):
        msg = f"align: annotated {annotated!r}; expected all or listed"
        raise ConfigError(msg)
    p_rows, t_rows = _pair_rows(predictions, truth, tolerance_s)
    if t_rows.size == 0:
        msg = (
            f"no scan of the predictions ({predictions.n_scans} scans) pairs with one of the "
            f"ground truth ({truth.n_scans} scans) by index or by stamp within {tolerance_s} s"
        )
        raise DataFileError(msg)
    is_paired = np.zeros(predictions.n_scans, bool)
    is_paired[p_rows] = True
    unpaired = np.flatnonzero(~is_paired)
    truth_left = np.ones(truth.n_scans, bool)
    truth_left[t_rows] = False
    if annotated == "all":
        order = np.argsort(p_rows, kind="stable")
        p_rows, t_rows = p_rows[order], t_rows[order]
        paired_truth = truth.select(t_rows)
        counts = np.zeros(predictions.n_scans, np.int64)
        counts[p_rows] = paired_truth.counts
        evaluated = ScanPositions(
            scan_index=predictions.scan_index,
            stamp=predictions.stamp,
            offsets=np.concatenate([[0], np.cumsum(counts)]),
            xy=paired_truth.xy,
            score=paired_truth.score,
            ids=paired_truth.ids,
        )
        result = Alignment(
            predictions=predictions,
            truth=evaluated,
            annotated=annotated,
            n_unlisted=int(unpaired.size),
            n_prediction_scans_left_out=0,
            n_predictions_left_out=0,
            n_truth_scans_left_out=int(truth_left.sum()),
            n_truth_left_out=int(truth.counts[truth_left].sum()),
        )
    else:
        result = Alignment(
            predictions=predictions.select(p_rows),
            truth=truth.select(t_rows),
            annotated=annotated,
            n_unlisted=0,
            n_prediction_scans_left_out=int(unpaired.size),
            n_predictions_left_out=int(predictions.counts[unpaired].sum()),
            n_truth_scans_left_out=int(truth_left.sum()),
            n_truth_left_out=int(truth.counts[truth_left].sum()),
        )
    if result.n_unlisted:
        logger.info(
            "%d prediction scans have no ground truth: taken as scans with nobody in them",
            result.n_unlisted,
        )
    if result.n_prediction_scans_left_out or result.n_truth_scans_left_out:
        logger.warning(
            "evaluating %d scans: %d ground-truth scans have no prediction, %d prediction "
            "scans no ground truth; left out",
            result.truth.n_scans,
            result.n_truth_scans_left_out,
            result.n_prediction_scans_left_out,
        )
    return result


def keep_visible(
    truth: ScanPositions,
    scans: dict[int, Scan],
    min_points: int = DEFAULT_VISIBLE_MIN_POINTS,
    radius_m: float = DEFAULT_VISIBLE_RADIUS_M,
) -> ScanPositions:
    """Drop ground-truth people that the laser barely sees.

    A person counts as visible in a scan when at least ``min_points`` of its beam endpoints (with
    a return) lie within ``radius_m`` of the person's position. This removes people outside the
    field of view, out of range or hidden behind others or furniture from ground truth that
    lists everyone (as the simulator's does); it can keep a hidden person standing right by a
    wall.

    Args:
        truth: Ground truth in the laser frame.
        scans: The scan of each scan index of ``truth``.
        min_points: Fewest points near a visible person; 0 keeps everyone.
        radius_m: Distance from the person's position (m).

    Returns:
        The ground truth with only the visible people (every scan still listed).

    Raises:
        ConfigError: If ``min_points`` is negative.
        DataFileError: If a scan index of ``truth`` has no scan.
    """
    if min_points < 0:
        msg = f"min_points {min_points}: expected 0 or more laser points (0 keeps everyone)"
        raise ConfigError(msg)
    if min_points == 0 or truth.n == 0:
        return truth
    keep = np.zeros(truth.n, bool)
    for k, index in enumerate(truth.scan_index.tolist()):
        if index not in scans:
            msg = f"keep visible: no scan for ground-truth scan index {index}"
            raise DataFileError(msg)
        rows = truth.of(k)
        if rows.start == rows.stop:
            continue
        scan = scans[index]
        points = np.column_stack(scan.points())
        d = np.linalg.norm(truth.xy[rows, None, :] - points[None, :, :], axis=2)
        keep[rows] = (d <= radius_m).sum(axis=1) >= min_points
    return truth.keep(keep)
