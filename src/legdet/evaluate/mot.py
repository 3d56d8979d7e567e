"""Tracking scored with the CLEAR-MOT metrics (Bernardin and Stiefelhagen 2008): MOTA, MOTP, IDSW.

Tracks (positions with track ids) and ground-truth people (positions with person ids) of the
same scans (paired by :func:`legdet.evaluate.truth.align`) are matched scan by scan, at most
``threshold_m`` apart (0.75 m, as Leigh et al. 2015 evaluate their leg tracker):

1. **Keep correspondences.** Each person remembers the track it was last matched to (in any
   earlier scan, as py-motmetrics does; the paper states the previous scan). If both are
   present in this scan and at most ``threshold_m`` apart, the pair is matched again.
2. **Match the rest.** Among the people and tracks left, the Hungarian algorithm
   (:func:`legdet.assignment.linear_sum_assignment`, scipy's algorithm) finds the most pairs
   within the threshold and,
   among those, the least total distance.
3. **Count.** A person matched in step 2 to another track than the one it remembers is an
   **ID switch**; it then remembers the new track. Tracks left unmatched are **false
   positives**, people left unmatched **misses** (false negatives).

``MOTA = 1 - (misses + false positives + ID switches) / people``, summed over all scans (it can
be negative); ``MOTP`` is the mean distance of the matched pairs in metres (lower is better;
Bernardin's MOTP for distances), undefined (None) without matches.

**False tracks** count whole tracks rather than scans: a track id is false when, in under half
of the scans that report it, some person is within ``threshold_m`` of it (a pole tracked for a
minute is one false track, however many scans it spans). Per minute of recording they tell a
user how often the robot would react to somebody who is not there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from legdet.assignment import linear_sum_assignment
from legdet.errors import DataFileError
from legdet.results.positions import ScanPositions

__all__ = ["MOT_THRESHOLD_M", "ClearMot", "clear_mot", "duration_s"]

MOT_THRESHOLD_M = 0.75
"""Largest distance of a track from the person it follows (m), as in Leigh et al. 2015."""


@dataclass(frozen=True)
class ClearMot:
    """The CLEAR-MOT counts and figures of a tracking run.

    Attributes:
        threshold_m: Match threshold (m).
        n_scans: Scans compared.
        n_truth: Ground-truth people over all scans.
        n_matches: Matched (person, track) pairs over all scans.
        n_false_positives: Unmatched tracks over all scans.
        n_misses: Unmatched people over all scans.
        n_id_switches: Times a person's track changed.
        total_distance_m: Sum of the matched pairs' distances (m).
        n_tracks: Distinct track ids reported.
        n_false_tracks: Track ids near a person in under half of their reports.
        duration_s: Time the scans span (s), one scan period added; 0 when the stamps are
            unknown.
    """

    threshold_m: float
    n_scans: int
    n_truth: int
    n_matches: int
    n_false_positives: int
    n_misses: int
    n_id_switches: int
    total_distance_m: float
    n_tracks: int = 0
    n_false_tracks: int = 0
    duration_s: float = 0.0

    @property
    def mota(self) -> float:
        """Multiple object tracking accuracy: 1 - (misses + FP + IDSW) / people."""
        errors = self.n_misses + self.n_false_positives + self.n_id_switches
        return 1.0 - errors / self.n_truth

    @property
    def motp_m(self) -> float | None:
        """Multiple object tracking precision: mean distance of matched pairs (m); None if none."""
        return self.total_distance_m / self.n_matches if self.n_matches else None

    @property
    def false_tracks_per_minute(self) -> float | None:
        """False tracks per minute of recording; None when the duration is unknown."""
        return 60.0 * self.n_false_tracks / self.duration_s if self.duration_s > 0.0 else None

    def as_dict(self) -> dict[str, float | int | None]:
        """Return the counts and figures, for JSON."""
        return {
            "threshold_m": self.threshold_m,
            "mota": self.mota,
            "motp_m": self.motp_m,
            "id_switches": self.n_id_switches,
            "false_positives": self.n_false_positives,
            "misses": self.n_misses,
            "matches": self.n_matches,
            "n_truth": self.n_truth,
            "n_scans": self.n_scans,
            "tracks": self.n_tracks,
            "false_tracks": self.n_false_tracks,
            "duration_s": self.duration_s,
            "false_tracks_per_minute": self.false_tracks_per_minute,
        }


def duration_s(stamps: NDArray[np.float64]) -> float:
    """Return the time scans span (s): first to last stamp plus one median period.

    Args:
        stamps: Stamps of the scans in time order (s); all 0 when unknown.

    Returns:
        The duration; 0 for fewer than two scans or stamps that do not increase.
    """
    if stamps.size < 2:
        return 0.0
    period = float(np.median(np.diff(stamps)))
    span = float(stamps[-1] - stamps[0])
    return span + period if period > 0.0 and span > 0.0 else 0.0


def clear_mot(
    tracks: ScanPositions, truth: ScanPositions, threshold_m: float = MOT_THRESHOLD_M
) -> ClearMot:
    """Score tracks against ground truth with CLEAR-MOT.

    Args:
        tracks: Track positions, ids the track ids; scan ``k`` paired with scan ``k`` of
            ``truth``, in time order.
        truth: Ground-truth positions, ids the person ids.
        threshold_m: Largest distance of a matched pair (m).

    Returns:
        The counts; MOTA and MOTP as properties.

    Raises:
        DataFileError: If the two have different numbers of scans, the ground truth has nobody
            in it, ids repeat within a scan, or the threshold is not positive.
    """
    if not threshold_m > 0.0:
        msg = f"clear-mot: threshold_m {threshold_m}; expected > 0"
        raise DataFileError(msg)
    if tracks.n_scans != truth.n_scans:
        msg = f"clear-mot: {tracks.n_scans} track scans but {truth.n_scans} ground-truth scans"
        raise DataFileError(msg)
    if truth.n == 0:
        msg = f"clear-mot: the ground truth of {truth.n_scans} scans has nobody in it"
        raise DataFileError(msg)
    last: dict[int, int] = {}  # person id -> track id it was last matched to
    reports: dict[int, list[int]] = {}  # track id -> [scans reported, scans near a person]
    matches = false_positives = misses = switches = 0
    total = 0.0
    for k in range(truth.n_scans):
        gt_ids = truth.ids[truth.of(k)].tolist()
        hyp_ids = tracks.ids[tracks.of(k)].tolist()
        if len(set(gt_ids)) < len(gt_ids) or len(set(hyp_ids)) < len(hyp_ids):
            msg = f"clear-mot: ids repeat in scan {int(truth.scan_index[k])}"
            raise DataFileError(msg)
        gt_xy, hyp_xy = truth.xy[truth.of(k)], tracks.xy[tracks.of(k)]
        distance = np.linalg.norm(gt_xy[:, None, :] - hyp_xy[None, :, :], axis=2)
        is_near = distance <= threshold_m
        column = {h: j for j, h in enumerate(hyp_ids)}
        for h, near_someone in zip(hyp_ids, is_near.any(axis=0).tolist(), strict=True):
            counts = reports.setdefault(h, [0, 0])
            counts[0] += 1
            counts[1] += near_someone
        pairs: list[tuple[int, int]] = []
        taken_gt, taken_hyp = set(), set()
        for i, g in enumerate(gt_ids):  # step 1: keep correspondences still within reach
            j = column.get(last.get(g, -1), -1)
            if j >= 0 and j not in taken_hyp and is_near[i, j]:
                pairs.append((i, j))
                taken_gt.add(i)
                taken_hyp.add(j)
        rest_gt = [i for i in range(len(gt_ids)) if i not in taken_gt]
        rest_hyp = [j for j in range(len(hyp_ids)) if j not in taken_hyp]
        if rest_gt and rest_hyp:  # step 2: the Hungarian algorithm for the others
            sub = distance[np.ix_(rest_gt, rest_hyp)]
            near = sub <= threshold_m
            outside = threshold_m * (min(sub.shape) + 1) + 1.0
            rows, cols, _ = linear_sum_assignment(
                np.ascontiguousarray(np.where(near, sub, outside), dtype=np.float64)
            )
            for r, c in zip(rows.tolist(), cols.tolist(), strict=True):
                if not near[r, c]:
                    continue
                i, j = rest_gt[r], rest_hyp[c]
                if gt_ids[i] in last and last[gt_ids[i]] != hyp_ids[j]:
                    switches += 1
                pairs.append((i, j))
        for i, j in pairs:
            last[gt_ids[i]] = hyp_ids[j]
            total += float(distance[i, j])
        matches += len(pairs)
        false_positives += len(hyp_ids) - len(pairs)
        misses += len(gt_ids) - len(pairs)
    return ClearMot(
        threshold_m=float(threshold_m),
        n_scans=truth.n_scans,
        n_truth=truth.n,
        n_matches=matches,
        n_false_positives=false_positives,
        n_misses=misses,
        n_id_switches=switches,
        total_distance_m=total,
        n_tracks=len(reports),
        n_false_tracks=sum(2 * near < seen for seen, near in reports.values()),
        duration_s=duration_s(truth.stamp),
    )
