"""Labels from positions recorded beside the scans: segments at a labelled position are legs.

A bag holds a LaserScan topic and a topic of positions (``geometry_msgs/PoseArray``, or
``PoseStamped``/``PointStamped`` messages) in the scan's own frame, each listing the places of the
legs seen in one scan. :func:`read_positions` pairs each positions message with a scan: by stamp
when the messages carry stamps (the nearest scan within a tolerance), by order when they carry
none (the i-th message with the i-th scan). :func:`label_by_positions` then labels leg (1) every
segment whose centroid lies within ``radius_m`` of a position of its scan; every other segment
stays unknown (-1), not negative: the positions say where legs are, not where they are not.
Recordings in which nobody is present give negatives instead (:func:`negatives_table`).

The default radius, 0.1 m, was measured on the ``leg_tracker`` training bags (6 positive bags,
1204 scans, 1852 leg positions, 33,415 segments with the default ``Config()``):

    radius   positions   segments   segments at      positions at
             matched     labelled   2+ positions     2+ segments
    0.02 m   1787        1787       0                0
    0.05 m   1788        1788       0                0
    0.10 m   1820        1833       0                13
    0.15 m   1851        1902       3                54

1786 positions are the centroid of one of our segments to within 1 um (leg_tracker clusters much
as we segment). Most of the other 66 are the centroid of two of our segments 0.14-0.3 m apart:
two legs (or two halves of one) that leg_tracker's Euclidean clustering joined into one cluster,
each about 0.1 m from its centre. At 0.1 m, 13 such positions label both pieces (each the exact
two-segment union), and no segment is claimed by two positions; at 0.15 m segments between two
legs begin to be claimed twice. 0.1 m is also about a leg's diameter: twice the offset between a
leg's centre and the centroid of its visible surface, which leaves room for positions of leg
centres from other sources (trackers, cameras).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from legdet.config import Config
from legdet.errors import DataFileError, FeatureError
from legdet.features.table import LABEL_LEG, LABEL_NOT_LEG, LABEL_UNKNOWN, FeatureTable
from legdet.io.bags import laserscan_topics, read_messages, read_scans
from legdet.io.sync import nearest_by_stamp
from legdet.pipeline import extract_features
from legdet.sensors.laser import Scan

__all__ = [
    "DEFAULT_RADIUS_M",
    "DEFAULT_STAMP_TOLERANCE_S",
    "LEG_TRACKER_NEGATIVE_TOPICS",
    "PositionMatches",
    "all_negative",
    "label_by_positions",
    "labelled_positions_table",
    "leg_tracker_table",
    "match_positions",
    "negatives_table",
    "read_positions",
]

logger = logging.getLogger(__name__)

DEFAULT_RADIUS_M = 0.1
"""A segment within this distance of a labelled position is a leg (m); measured above."""

DEFAULT_STAMP_TOLERANCE_S = 0.05
"""A stamped positions message pairs with the nearest scan at most this far in time (s)."""

LEG_TRACKER_NEGATIVE_TOPICS = ("/left_scan", "/rear_scan", "/right_scan")
"""The LaserScan topics of ``negative_2.bag`` in the leg_tracker data."""

_POSITION_TYPES = (
    "geometry_msgs/msg/PoseArray",
    "geometry_msgs/msg/PoseStamped",
    "geometry_msgs/msg/PointStamped",
)


@dataclass(frozen=True)
class PositionMatches:
    """Pairs (segment row, position) closer than the matching radius.

    Attributes:
        row: Row of the table of each pair.
        position: Index of each pair's position among all positions, scan by scan.
        n_positions: Number of positions in all.
    """

    row: NDArray[np.int64]
    position: NDArray[np.int64]
    n_positions: int

    @property
    def n_matched_positions(self) -> int:
        """Positions that match at least one segment."""
        return int(np.unique(self.position).size)

    @property
    def n_matched_rows(self) -> int:
        """Segments that match at least one position (the legs)."""
        return int(np.unique(self.row).size)

    @property
    def n_rows_at_several_positions(self) -> int:
        """Segments that match two or more positions."""
        _, counts = np.unique(self.row, return_counts=True)
        return int(np.count_nonzero(counts >= 2))

    @property
    def n_positions_at_several_rows(self) -> int:
        """Positions that match two or more segments."""
        _, counts = np.unique(self.position, return_counts=True)
        return int(np.count_nonzero(counts >= 2))


def _xy_of(message: Any, where: str) -> tuple[float, str, NDArray[np.float64]]:  # noqa: ANN401 - a rosbags dataclass
    """Return the stamp (s; 0 when unset), frame and (k, 2) positions of one message.

    Raises:
        DataFileError: If the message type is not a supported positions type.
    """
    msgtype = str(getattr(message, "__msgtype__", type(message).__name__))
    if msgtype == _POSITION_TYPES[0]:
        xy = [(p.position.x, p.position.y) for p in message.poses]
    elif msgtype == _POSITION_TYPES[1]:
        xy = [(message.pose.position.x, message.pose.position.y)]
    elif msgtype == _POSITION_TYPES[2]:
        xy = [(message.point.x, message.point.y)]
    else:
        msg = f"{where}: type {msgtype}; expected one of {', '.join(_POSITION_TYPES)}"
        raise DataFileError(msg)
    stamp = message.header.stamp
    seconds = int(stamp.sec) + int(stamp.nanosec) * 1e-9
    points = np.array(xy, np.float64).reshape(-1, 2)
    return seconds, str(message.header.frame_id), points


def read_positions(
    bag: Path,
    scan_topic: str,
    positions_topic: str,
    *,
    tolerance_s: float = DEFAULT_STAMP_TOLERANCE_S,
) -> tuple[list[Scan], list[NDArray[np.float64]]]:
    """Read the scans of a bag and the labelled positions that belong to each.

    Positions messages with stamps pair with the scan of the nearest stamp within
    ``tolerance_s``; several messages may fall on one scan (their positions are joined), and a
    message with no scan that near is dropped (and logged). Messages without stamps (all zero)
    pair by order: the i-th with the i-th scan, which needs as many messages as scans. Only x and
    y are read: positions are taken in the scan's own frame.

    Args:
        bag: A ROS 1 ``.bag`` file, a ROS 2 bag directory, or its ``.db3``/``.mcap`` file.
        scan_topic: The LaserScan topic.
        positions_topic: A topic of ``geometry_msgs/PoseArray``, ``PoseStamped`` or
            ``PointStamped`` messages.
        tolerance_s: Largest time between a stamped message and its scan (s).

    Returns:
        The scans in bag order, and for each scan its positions, shape (k, 2), in metres (k may
        be 0).

    Raises:
        DataFileError: If the bag or a topic cannot be read, the positions topic has another
            type, some messages have stamps and others not, unstamped messages and scans differ
            in number, or a message's frame differs from its scan's.
    """
    bag = Path(bag)
    where = f"{bag}:{positions_topic}"
    scans = list(read_scans(bag, scan_topic))
    messages = [_xy_of(m, where) for _, m in read_messages(bag, positions_topic)]
    stamps = np.array([stamp for stamp, _, _ in messages], np.float64)
    has_stamp = stamps != 0.0
    if has_stamp.all():
        scan_of = nearest_by_stamp(np.array([s.stamp for s in scans]), stamps, tolerance_s)
        if (scan_of < 0).any():
            logger.warning(
                "%s: %d of %d positions messages have no scan on %s within %g s; dropped",
                where,
                np.count_nonzero(scan_of < 0),
                len(messages),
                scan_topic,
                tolerance_s,
            )
    elif not has_stamp.any():
        if len(messages) != len(scans):
            msg = (
                f"{bag}: {len(messages)} messages on {positions_topic} but {len(scans)} scans on "
                f"{scan_topic}; positions without stamps pair with scans by order and need the "
                "same count"
            )
            raise DataFileError(msg)
        scan_of = np.arange(len(messages), dtype=np.int64)
    else:
        msg = (
            f"{where}: {np.count_nonzero(has_stamp)} of {len(messages)} messages have a stamp; "
            "expected all (pair by stamp) or none (pair by order)"
        )
        raise DataFileError(msg)
    parts: list[list[NDArray[np.float64]]] = [[] for _ in scans]
    for index, ((_, frame, points), scan) in enumerate(zip(messages, scan_of, strict=True)):
        if scan < 0:
            continue
        scan_frame = scans[scan].frame_id
        if frame and scan_frame and frame.lstrip("/") != scan_frame.lstrip("/"):
            msg = (
                f"{where}: message {index} is in frame {frame!r} but its scan {scan} on "
                f"{scan_topic} in {scan_frame!r}; positions must be in the scan's frame"
            )
            raise DataFileError(msg)
        parts[scan].append(points)
    positions = [np.concatenate(p) if p else np.zeros((0, 2)) for p in parts]
    return scans, positions


def match_positions(
    table: FeatureTable,
    positions_per_scan: list[NDArray[np.float64]],
    radius_m: float = DEFAULT_RADIUS_M,
) -> PositionMatches:
    """Find the segments within ``radius_m`` of the labelled positions of their scan.

    Args:
        table: Feature table of one recording; ``scan_index`` indexes ``positions_per_scan``.
        positions_per_scan: For each scan, its positions, shape (k, 2), in the laser frame (m).
        radius_m: Largest distance between a segment's centroid and a position (m).

    Returns:
        Every (row, position) pair closer than ``radius_m``.

    Raises:
        FeatureError: If the table holds several recordings, a row's scan has no entry in
            ``positions_per_scan``, a positions array is not (k, 2) and finite, or the radius is
            not positive.
    """
    if not radius_m > 0.0:
        msg = f"match positions: radius_m {radius_m}; expected > 0"
        raise FeatureError(msg)
    recordings = np.unique(table.recording)
    if recordings.size > 1:
        msg = (
            f"match positions: the table holds {recordings.size} recordings "
            f"({', '.join(recordings.tolist())}); label one recording at a time"
        )
        raise FeatureError(msg)
    if table.n_rows and int(table.scan_index.max()) >= len(positions_per_scan):
        msg = (
            f"match positions: a row of scan {int(table.scan_index.max())} but positions for "
            f"{len(positions_per_scan)} scans"
        )
        raise FeatureError(msg)
    arrays = [np.asarray(p, np.float64) for p in positions_per_scan]
    for scan, p in enumerate(arrays):
        if p.ndim != 2 or p.shape[1] != 2 or not np.isfinite(p).all():
            msg = (
                f"match positions: positions of scan {scan} have shape {p.shape} or are not "
                "finite; expected finite values of shape (k, 2)"
            )
            raise FeatureError(msg)
    counts = np.array([p.shape[0] for p in arrays], np.int64)
    flat = np.concatenate(arrays) if arrays else np.zeros((0, 2))
    position_scan = np.repeat(np.arange(len(arrays), dtype=np.int64), counts)
    order = np.argsort(table.scan_index, kind="stable")
    sorted_scans = table.scan_index[order]
    start = np.searchsorted(sorted_scans, position_scan, side="left")
    n_candidates = np.searchsorted(sorted_scans, position_scan, side="right") - start
    pair_position = np.repeat(np.arange(flat.shape[0], dtype=np.int64), n_candidates)
    first_of_position = np.repeat(np.cumsum(n_candidates) - n_candidates, n_candidates)
    within = np.arange(pair_position.size) - first_of_position
    pair_row = order[np.repeat(start, n_candidates) + within].astype(np.int64)
    distance = np.hypot(
        table.x[pair_row] - flat[pair_position, 0], table.y[pair_row] - flat[pair_position, 1]
    )
    is_close = distance <= radius_m
    return PositionMatches(
        row=pair_row[is_close], position=pair_position[is_close], n_positions=int(flat.shape[0])
    )


def label_by_positions(
    table: FeatureTable,
    positions_per_scan: list[NDArray[np.float64]],
    radius_m: float = DEFAULT_RADIUS_M,
) -> FeatureTable:
    """Label leg every segment within ``radius_m`` of a labelled position; the rest unknown.

    Args:
        table: Feature table of one recording; ``scan_index`` indexes ``positions_per_scan``.
        positions_per_scan: For each scan, its leg positions, shape (k, 2), in the laser frame (m).
        radius_m: Largest distance between a segment's centroid and a position (m).

    Returns:
        The table with labels 1 (at a position) and -1 (every other row, whatever it had).

    Raises:
        FeatureError: As :func:`match_positions`.
    """
    matches = match_positions(table, positions_per_scan, radius_m)
    label = np.full(table.n_rows, LABEL_UNKNOWN, np.int8)
    label[matches.row] = LABEL_LEG
    return table.with_labels(label)


def all_negative(table: FeatureTable) -> FeatureTable:
    """Label every row not a leg (0), for recordings in which nobody is present.

    Args:
        table: Any feature table.

    Returns:
        The table with label 0 everywhere.
    """
    return table.with_labels(np.full(table.n_rows, LABEL_NOT_LEG, np.int8))


def _with_labels_note(table: FeatureTable, note: str) -> FeatureTable:
    return replace(table, metadata={**table.metadata, "labels": note})


def labelled_positions_table(
    bag: Path,
    scan_topic: str,
    positions_topic: str,
    config: Config,
    radius_m: float = DEFAULT_RADIUS_M,
    recording: str | None = None,
    decimate: int = 1,
) -> FeatureTable:
    """Extract the features of a bag's scans and label legs by the positions beside them.

    Args:
        bag: A ROS 1 ``.bag`` file, a ROS 2 bag directory, or its ``.db3``/``.mcap`` file.
        scan_topic: The LaserScan topic.
        positions_topic: The topic of leg positions (see :func:`read_positions`).
        config: Segmentation and feature settings.
        radius_m: Largest distance between a segment's centroid and a position (m).
        recording: Recording name stored in every row; None gives ``"{bag name}:{scan_topic}"``.
        decimate: Keep every ``decimate``-th beam of each scan (:meth:`Scan.decimated`): the
            recording as a coarser scanner would have seen it.

    Returns:
        One row per segment, labelled 1 (leg) or -1 (unknown); source ``bag``.

    Raises:
        DataFileError: As :func:`read_positions`.
        FeatureError: As :func:`match_positions`.
    """
    bag = Path(bag)
    scans, positions = read_positions(bag, scan_topic, positions_topic)
    scans = [scan.decimated(decimate) for scan in scans]
    name = f"{bag.name}:{scan_topic}" if recording is None else recording
    _, table = extract_features(scans, config, source="bag", recording=name)
    labelled = label_by_positions(table, positions, radius_m)
    note = f"legs: segments within {radius_m} m of {positions_topic}; others unknown"
    return _with_labels_note(labelled, note)


def negatives_table(
    bag: Path, topics: list[str] | None, config: Config, decimate: int = 1
) -> FeatureTable:
    """Extract the features of a bag recorded with nobody present, every segment a negative.

    Args:
        bag: A ROS 1 ``.bag`` file, a ROS 2 bag directory, or its ``.db3``/``.mcap`` file.
        topics: LaserScan topics to read; None reads every LaserScan topic of the bag.
        config: Segmentation and feature settings.
        decimate: Keep every ``decimate``-th beam of each scan (:meth:`Scan.decimated`).

    Returns:
        One row per segment of every topic, labelled 0; recording ``"{bag name}:{topic}"``,
        source ``bag``.

    Raises:
        DataFileError: If the bag or a topic cannot be read, or the bag has no LaserScan topic.
    """
    bag = Path(bag)
    chosen = laserscan_topics(bag) if topics is None else list(topics)
    if not chosen:
        msg = f"{bag}: no LaserScan topic to read negatives from"
        raise DataFileError(msg)
    tables = []
    for topic in chosen:
        scans = [scan.decimated(decimate) for scan in read_scans(bag, topic)]
        _, table = extract_features(scans, config, source="bag", recording=f"{bag.name}:{topic}")
        tables.append(all_negative(table))
    return _with_labels_note(
        FeatureTable.concatenate(tables), "not legs: nobody present, every segment"
    )


def leg_tracker_table(folder: Path, config: Config, decimate: int = 1) -> FeatureTable:
    """Build the labelled table of the ``angusleigh/leg_tracker`` training bags.

    Positives come from every ``positive_*_extracted.bag`` (``/training_scan`` labelled by
    ``/leg_cluster_positions``, other segments unknown), negatives from the three scan topics of
    ``negative_2.bag``.

    Args:
        folder: The folder holding the bags.
        config: Segmentation and feature settings.
        decimate: Keep every ``decimate``-th beam of each scan (:meth:`Scan.decimated`): the
            recordings as a coarser scanner would have seen them (2: 0.70 degrees a beam, 3:
            1.05), with the same labels by position.

    Returns:
        The positive bags' rows (in name order), then the negatives.

    Raises:
        DataFileError: If the folder has no positive bag or no ``negative_2.bag``, or a bag
            cannot be read.
    """
    folder = Path(folder)
    positives = sorted(folder.glob("positive_*_extracted.bag"))
    negative = folder / "negative_2.bag"
    if not positives or not negative.is_file():
        msg = (
            f"{folder}: expected positive_*_extracted.bag and negative_2.bag (the leg_tracker "
            f"training bags); found {len(positives)} positive bags and "
            f"{'a' if negative.is_file() else 'no'} negative_2.bag"
        )
        raise DataFileError(msg)
    tables = [
        labelled_positions_table(
            bag, "/training_scan", "/leg_cluster_positions", config, decimate=decimate
        )
        for bag in positives
    ]
    tables.append(
        negatives_table(negative, list(LEG_TRACKER_NEGATIVE_TOPICS), config, decimate=decimate)
    )
    note = (
        f"leg_tracker: legs within {DEFAULT_RADIUS_M} m of /leg_cluster_positions (others "
        "unknown); negative_2.bag: every segment not a leg"
    )
    return _with_labels_note(FeatureTable.concatenate(tables), note)
