"""Checking a calibration before labelling: do the laser points fall on the people's legs?

A wrong extrinsic (a sign error in a hand-entered translation, a camera knocked by a few degrees)
does not fail: it moves the projected scan off the people, and the labelling rule then quietly
matches fewer legs, or wrong ones. :func:`check_calibration` scores a calibration on a
recording: for every scan-image pair it finds the people with the keypoint detector (independent
of the calibration checked) and measures, for every leg the pose model found, the distance from
its reference point to the nearest segment in view, as the labelling rule does (in metres at the
segment's depth, the segment projected at the reference height; :func:`legdet.autolabel.rule.
label_scan`), but with the thresholds opened (``CHECK_SEARCH_M``) and without the depth, shape and
ignore-zone steps, so that a wrong calibration shows as offsets rather than as fewer matches.
A pose model's keypoints scatter around the legs; a calibration error moves every segment the
same way. So the score is the length of the median offset (across and along the image, in metres
at the segments' depth) of the segments' centroids from the legs' reference points over all legs
of all frames: near 0 for a right calibration, about the error's size across the view for a
wrong one. (An error along the camera's axis moves nothing in the image: it cannot be seen, and
it does not change the labels either.) The share of legs within the rule's
``max_leg_distance_m`` says how many the rule could label.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from legdet.autolabel.keypoints import Frame, KeypointDetector
from legdet.autolabel.rule import label_scan
from legdet.autolabel.run import LabelledFrame, segment_rois
from legdet.config import AutolabelConfig, Config
from legdet.segment.segmenter import segment_scan
from legdet.sensors.camera import Calibration
from legdet.sensors.laser import Scan

__all__ = ["CHECK_SEARCH_M", "CalibrationCheck", "check_calibration", "check_rule_config"]

CHECK_SEARCH_M = 0.5
"""How far from a leg's reference point the check looks for its segment (m)."""


@dataclass(frozen=True)
class CalibrationCheck:
    """How well a calibration puts a recording's laser points on the people's legs.

    Attributes:
        frames: Pairs checked.
        people: People the keypoint detector found.
        legs: Legs found with enough keypoints, of confident people.
        distance_m: Distance of each leg matched within :data:`CHECK_SEARCH_M` to its
            segment (m), shape (n_matched,).
        offset_m: The image offset of each such leg's segment from its reference point,
            across and along the image (u, v), in metres at the segment's depth, shape
            (n_matched, 2).
        max_leg_distance_m: The labelling rule's threshold (m).
    """

    frames: int
    people: int
    legs: int
    distance_m: NDArray[np.float64]
    offset_m: NDArray[np.float64]
    max_leg_distance_m: float

    @property
    def matched(self) -> int:
        """Legs with a segment within :data:`CHECK_SEARCH_M`."""
        return int(self.distance_m.size)

    @property
    def median_m(self) -> float:
        """The score: the median leg-to-segment distance (m); inf without a matched leg."""
        return float(np.median(self.distance_m)) if self.distance_m.size else float("inf")

    @property
    def bias_m(self) -> NDArray[np.float64]:
        """The median offset (u, v) of the segments from the legs (m): a calibration error."""
        if not self.distance_m.size:
            return np.full(2, np.inf)
        return np.asarray(np.median(self.offset_m, axis=0), np.float64)

    @property
    def score_m(self) -> float:
        """The score: the length of :attr:`bias_m` (m); near 0 for a right calibration."""
        return float(np.hypot(*self.bias_m))

    @property
    def within_share(self) -> float:
        """Share of the legs found whose segment is within the rule's threshold."""
        if self.legs == 0:
            return 0.0
        return float(np.sum(self.distance_m <= self.max_leg_distance_m)) / self.legs


def check_rule_config(config: AutolabelConfig) -> AutolabelConfig:
    """Return the labelling settings the check measures with: the rule's thresholds opened.

    Args:
        config: The labelling settings.

    Returns:
        The same with distance and spread up to :data:`CHECK_SEARCH_M` / 4x, and no depth
        check, shape check or ignore zones.
    """
    return config.model_copy(
        update={
            "max_leg_distance_m": CHECK_SEARCH_M,
            "max_leg_spread_m": 4.0 * CHECK_SEARCH_M,
            "match_point": "centroid",
            "depth_check": False,
            "shape_check": False,
            "ignore_zones": False,
        }
    )


def check_calibration(
    pairs: Iterable[tuple[Scan, Frame]],
    detector: KeypointDetector,
    calibration: Calibration,
    config: Config,
    *,
    on_frame: Callable[[LabelledFrame], None] | None = None,
) -> CalibrationCheck:
    """Score a calibration on a recording's scan-image pairs.

    Args:
        pairs: The synchronised pairs (:meth:`LabellingRecording.pairs`).
        detector: The keypoint detector; it must not depend on ``calibration`` (a pose model on
            the images, or the simulator's truth seen with the true camera).
        calibration: The calibration to check.
        config: Segmentation and labelling settings.
        on_frame: Called with every measured pair (for overlays), its labels from the opened
            rule.

    Returns:
        The check's counts and distances.
    """
    rule = check_rule_config(config.autolabel)
    distances: list[NDArray[np.float64]] = []
    offsets: list[NDArray[np.float64]] = []
    frames = people = legs = 0
    for index, (scan, frame) in enumerate(pairs):
        segments = segment_scan(scan, config.segment)
        framed = Frame(
            frame.image,
            frame.stamp,
            truth=frame.truth,
            rois=segment_rois(segments, calibration, config.autolabel),
        )
        keypoints = detector.detect(framed)
        labels = label_scan(segments, keypoints, calibration, rule)
        frames += 1
        people += keypoints.n
        legs += int(labels.leg_valid.sum())
        matched = labels.leg_matched & (labels.leg_distance_px > 0)
        px = labels.leg_distance_px[matched]
        metres_per_px = labels.leg_distance_m[matched] / px
        offset = labels.match_uv[matched] - labels.reference_uv[matched]
        distances.append(labels.leg_distance_m[matched])
        offsets.append(offset * metres_per_px[:, None])
        if on_frame is not None:
            on_frame(LabelledFrame(index, scan, framed, segments, keypoints, labels))
    return CalibrationCheck(
        frames=frames,
        people=people,
        legs=legs,
        distance_m=np.concatenate(distances) if distances else np.zeros(0),
        offset_m=np.concatenate(offsets) if offsets else np.zeros((0, 2)),
        max_leg_distance_m=config.autolabel.max_leg_distance_m,
    )
