"""The leg detector: a scan in, legs and people out, with the model file's own settings.

A :class:`LegDetector` applies what the model was trained with: the segmentation settings of its
manifest (``config.segment`` where the manifest records none) and its feature set, whose columns
must be the manifest's (followed by their ``history_`` means for a model whose manifest has
``history_features``, then the segment's speed, ``history_speed``, for one that has
``history_speed``). Per scan: segment, compute the features, classify every segment in one
batched call, average each segment's probability over the segments it continues in the last
scans of the same laser (``detect.history_scans``, :mod:`legdet.detect.history`), keep the
segments at or above the leg threshold (``detect.leg_threshold``, else the model's own), and pair
legs into people (:mod:`legdet.detect.people`).

Documented behaviour on odd input:

* A scan in which no beam has a return (all NaN, inf, 0 or out of range) has no segments: its
  :class:`Detections` hold no legs and no people (``n_segments`` 0).
* A scan from another sensor than the model's (``manifest.sensor`` names a preset of
  :data:`legdet.sensors.laser.SENSORS`; beam count, angle step or field of view differ) is
  detected all the same; the detector logs one warning, the first time, naming both.
* The beam count may change from one scan to the next (each scan is segmented on its own); the
  detector logs one warning the first time it does.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from pydantic import ValidationError

from legdet.config import Config, SegmentConfig
from legdet.detect.history import HistorySettings, LegHistory, model_columns
from legdet.detect.people import PairSettings, pair_legs
from legdet.errors import FeatureError, ModelFileError
from legdet.features.registry import FeatureSet, feature_set
from legdet.jit import compiled
from legdet.model.default import load_default_model, shipped_model_path
from legdet.model.file import LoadedModel, load_model
from legdet.model.trees import Classifier, compiled_classifier
from legdet.results.detections import Detections, Legs, People
from legdet.segment.segmenter import Segmenter
from legdet.segment.segments import Segments
from legdet.sensors.laser import SENSORS, Scan, SensorSpec

__all__ = ["LegDetector", "select_legs"]

logger = logging.getLogger(__name__)

_NO_LEGS, _NOBODY = Legs.empty(), People.empty()  # read-only: shared by every empty scan
PORTABLE_STEP_RATIO = 1.5
"""A model of ``portable`` features is warned about for scans whose angle step differs from its
sensor's by more than this factor (0.25 to 0.5 degrees a beam for the shipped model's 0.35)."""

_ANGLE_TOLERANCE = 1e-3  # relative difference of angle steps and fields of view that is the same


@compiled
def select_legs(
    probability: NDArray[np.float32],
    threshold: float,
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    offsets: NDArray[np.int64],
) -> tuple[NDArray[np.float64], NDArray[np.float32], NDArray[np.int64]]:
    """Pick the legs: the segments whose probability is at or above the threshold.

    Args:
        probability: Leg probability of each segment, float32 (n_segments,).
        threshold: Leg threshold.
        x: x of the segments' points (m), segment after segment.
        y: y of the points (m).
        offsets: Segment starts, (n_segments + 1,).

    Returns:
        The legs' centroids (2, n_legs): x, y; their probabilities; their segment indices (the
        arguments of :meth:`Legs.from_kernel`).
    """
    segment = np.flatnonzero(probability >= threshold)
    n = segment.size
    xy = np.zeros((2, n))
    for r in range(n):
        a, b = offsets[segment[r]], offsets[segment[r] + 1]
        for k in range(a, b):
            xy[0, r] += x[k]
            xy[1, r] += y[k]
        xy[0, r] /= b - a
        xy[1, r] /= b - a
    return xy, probability[segment], segment.astype(np.int64)


def _describe_scan(scan: Scan) -> str:
    return (
        f"{scan.n_beams} beams at {math.degrees(abs(scan.angle_increment)):.4g} deg "
        f"(fov {math.degrees(scan.fov):.1f} deg, frame {scan.frame_id!r})"
    )


def _describe_sensor(spec: SensorSpec) -> str:
    return (
        f"{spec.name} ({spec.n_beams} beams at {math.degrees(abs(spec.angle_increment)):.4g} deg, "
        f"fov {spec.fov_deg:.1f} deg)"
    )


def _is_same_sensor(scan: Scan, spec: SensorSpec, is_resolution_free: bool) -> bool:
    step, fov = abs(scan.angle_increment), scan.fov
    spec_step = abs(spec.angle_increment)
    spec_fov = spec_step * spec.n_beams
    if is_resolution_free:  # only a far other resolution matters
        return 1.0 / PORTABLE_STEP_RATIO <= step / spec_step <= PORTABLE_STEP_RATIO
    return (
        scan.n_beams == spec.n_beams
        and math.isclose(step, spec_step, rel_tol=_ANGLE_TOLERANCE)
        and math.isclose(fov, spec_fov, rel_tol=_ANGLE_TOLERANCE)
    )


def _segment_config(model: LoadedModel, config: Config) -> SegmentConfig:
    settings = model.manifest.segmentation
    if not settings:
        return config.segment
    try:
        return SegmentConfig.model_validate(settings)
    except ValidationError as err:
        problems = "; ".join(f"{'.'.join(map(str, e['loc']))}: {e['msg']}" for e in err.errors())
        msg = f"{model.path}: the manifest's segmentation is not valid: {problems}"
        raise ModelFileError(msg) from err


def _feature_set(model: LoadedModel) -> FeatureSet:
    m = model.manifest
    try:
        fs = feature_set(m.feature_set)
    except FeatureError as err:
        msg = f"{model.path}: a model file for other features: {err}"
        raise ModelFileError(msg) from err
    expected = model_columns(fs.columns, m.history_features, m.history_speed)
    if expected != m.columns:
        msg = (
            f"{model.path}: a model file for other features: it takes columns "
            f"{', '.join(m.columns)}; feature set {fs.name!r} computes {', '.join(expected)}"
            + (
                f" (history_features {m.history_features}, history_speed {m.history_speed})"
                if m.history_features or m.history_speed
                else ""
            )
        )
        raise ModelFileError(msg)
    return fs


def _warm_up_scan(sensor: SensorSpec | None) -> Scan:
    """A scan of two leg-sized circles 0.3 m apart, 1.5 m ahead, before a wall 4 m away.

    Of ``sensor``, or of the paper's SICK LMS200 (180 degrees, 0.5 degrees a beam) when None.
    """
    spec = sensor or SENSORS["sick_lms200"]
    angles = spec.angle_min + spec.angle_increment * np.arange(spec.n_beams)
    ranges = np.full(spec.n_beams, min(4.0, 0.9 * spec.range_max))
    for cx, cy in ((1.5, -0.15), (1.5, 0.15)):  # leg centres (m), radius 0.06 m
        along = cx * np.cos(angles) + cy * np.sin(angles)
        across2 = cx * cx + cy * cy - along * along
        hit = (along > 0) & (across2 < 0.06**2)
        ranges[hit] = np.minimum(ranges[hit], along[hit] - np.sqrt(0.06**2 - across2[hit]))
    return spec.make_scan(ranges)


class LegDetector:
    """Finds legs and people in scans with a trained model file.

    Attributes:
        model: The model file.
        config: The configuration (its ``detect`` section is used).
        segment_config: The segmentation applied: the model's own (from its manifest).
        segmenter: Cuts scans with ``segment_config`` (its kernel settings built once).
        feature_set: The model's feature set.
        threshold: Leg probability at or above which a segment is a leg, at the resolution of
            the model's training data (``detect.leg_threshold`` where set: then at every one).
            A scan of a coarser scanner takes :meth:`threshold_for` its angle step.
        classifier: What computes the probabilities: compiled trees where the model is a tree
            ensemble (checked against onnxruntime when built), else the model's onnxruntime
            session (:func:`legdet.model.trees.compiled_classifier`).
        sensor: The sensor the model was trained for, where the manifest names a known preset.
    """

    def __init__(
        self, model: LoadedModel | Path | str | None = None, config: Config | None = None
    ) -> None:
        """Load the model and prepare its settings.

        Args:
            model: A loaded model, a model file, a shipped model's name (``default``,
                ``simulator``), or None for the shipped default model.
            config: Settings (default: the defaults).

        Raises:
            ModelFileError: If the model file cannot be loaded, names an unknown feature set, its
                columns differ from the feature set's (the message names both), or its
                segmentation settings are invalid.
        """
        if model is None:
            model = load_default_model()
        elif not isinstance(model, LoadedModel):
            model = load_model(shipped_model_path(model))
        self.model = model
        self.config = config or Config()
        self.segment_config = _segment_config(model, self.config)
        self.segmenter = Segmenter(self.segment_config)
        self.feature_set = _feature_set(model)
        leg_threshold = self.config.detect.leg_threshold
        self.threshold = model.manifest.threshold if leg_threshold is None else leg_threshold
        self._by_step = model.manifest.thresholds_by_step if leg_threshold is None else ()
        self._scan_threshold = self.threshold
        self._told_steps: set[float] = set()
        self.pairing = PairSettings.of(self.config.detect)
        self.history_settings = HistorySettings.of(self.config.detect)
        self._histories: dict[str, LegHistory] = {}
        self.classifier: Classifier = compiled_classifier(model)
        name = model.manifest.sensor
        self.sensor = SENSORS.get(name) if name else None
        if name and self.sensor is None:
            logger.info("%s: trained on sensor %r, which is not a preset", model.path, name)
        self._geometry: tuple[int, float, float] | None = None
        self._has_warned_sensor = False
        self._has_warned_beams = False

    def _new_history(self) -> LegHistory:
        m = self.model.manifest
        return LegHistory(self.history_settings, m.history_features, m.history_speed)

    def _classify(self, scan: Scan, segments: Segments, history: LegHistory) -> NDArray[np.float32]:
        """The segments' leg probabilities, averaged over the history (which this scan joins)."""
        features = self.feature_set.compute(segments)
        history.begin(scan.stamp, *segments.centroids())
        if self.model.manifest.history_features:
            features = np.hstack([features, history.feature_means(features)])
        if self.model.manifest.history_speed:
            features = np.column_stack([features, history.speeds()])
        return history.probability_means(self.classifier.predict_proba(features))

    def reset(self) -> None:
        """Forget the scans seen so far (the probability history): a new recording follows."""
        self._histories.clear()

    def warm_up(self) -> tuple[Scan, Detections]:
        """Load (or compile) every kernel of detection now, before the first real scan.

        Numba loads a kernel from its cache, or compiles it, on the kernel's first call: about a
        second in all with the cache, a minute or more on a fresh install, which a robot's first
        scan would otherwise wait for (the ROS node calls this before it subscribes). A
        synthetic scan of two legs in front of a wall, of the model's sensor (or 180 degrees at
        0.5 degrees a beam), goes through segmentation, features, the classifier and pairing,
        every segment taken for a leg so that pairing runs too. Nothing is warned about and no
        state changes.

        Returns:
            The synthetic scan and its detections (two people at most), to warm a tracker with.
        """
        scan = _warm_up_scan(self.sensor)
        segments = self.segmenter.segment(scan)
        probability = self._classify(scan, segments, self._new_history())
        legs = Legs.from_kernel(
            *select_legs(probability, 0.0, segments.x, segments.y, segments.offsets)
        )
        people = pair_legs(legs, self.pairing)
        return scan, Detections(scan.stamp, scan.frame_id, 0, segments.n_segments, legs, people)

    @property
    def applied_threshold(self) -> float:
        """The leg threshold of the most recent scan (:meth:`threshold_for` its angle step)."""
        return self._scan_threshold

    def threshold_for(self, angle_increment: float) -> float:
        """The leg threshold for scans of this angle step.

        The model's ``thresholds_by_step`` (chosen on its training recordings decimated to
        coarser steps), interpolated linearly in the step and held beyond the last; at the
        training data's step or finer, and for a model without them or under
        ``detect.leg_threshold``, :attr:`threshold`.

        Args:
            angle_increment: The scan's angle step (rad; its sign does not matter).

        Returns:
            The threshold, in [0, 1].
        """
        step = abs(math.degrees(angle_increment))
        if not self._by_step or step <= self._by_step[0][0]:
            return self.threshold
        steps = [s for s, _ in self._by_step]
        values = [t for _, t in self._by_step]
        return float(np.interp(step, steps, values))

    def _check_geometry(self, scan: Scan, scan_index: int) -> None:
        geometry = (scan.n_beams, scan.angle_min, scan.angle_increment)
        if geometry == self._geometry:
            return
        self._scan_threshold = self.threshold_for(scan.angle_increment)
        step = round(abs(math.degrees(scan.angle_increment)), 4)
        if self._scan_threshold != self.threshold and step not in self._told_steps:
            self._told_steps.add(step)
            logger.info(
                "scan %d: %.3g degrees a beam: leg threshold %.3g, the model's for that "
                "resolution (%.3g at its training data's %.3g degrees)",
                scan_index,
                step,
                self._scan_threshold,
                self.threshold,
                self._by_step[0][0],
            )
        previous = self._geometry
        if previous is not None and scan.n_beams != previous[0] and not self._has_warned_beams:
            self._has_warned_beams = True
            logger.warning(
                "scan %d: the beam count changed from %d to %d; each scan is segmented on its "
                "own (warned once)",
                scan_index,
                previous[0],
                scan.n_beams,
            )
        self._geometry = geometry
        if (
            self.sensor is not None
            and not self._has_warned_sensor
            and not _is_same_sensor(scan, self.sensor, self.feature_set.is_resolution_free)
        ):
            self._has_warned_sensor = True
            adapted = ""
            if self._scan_threshold != self.threshold:
                adapted = (
                    f" (at the leg threshold it has for this resolution, "
                    f"{self._scan_threshold:.3g}, chosen on its training recordings decimated "
                    "to coarser steps)"
                )
            logger.warning(
                "scan %d: %s is not from the sensor the model %s was trained for, %s; detection "
                "goes on%s but may be less reliable: label recordings of this scanner (legdet "
                "label --features surround; --background for a standing scanner) and train a "
                "model for it (legdet train --natural), then pass it with --model (warned once)",
                scan_index,
                _describe_scan(scan),
                self.model.path.name,
                _describe_sensor(self.sensor),
                adapted,
            )

    def detect(self, scan: Scan, scan_index: int = 0) -> Detections:
        """Find the legs and people of one scan.

        Args:
            scan: The scan.
            scan_index: Index of the scan in its stream, recorded in the result.

        Returns:
            Legs (segment centroids, probability averaged over the laser's last scans, segment
            index) and people, in the laser frame. A scan without any return gives no legs and
            no people (and leaves the history as it is).
        """
        self._check_geometry(scan, scan_index)
        segments = self.segmenter.segment(scan)
        n = segments.n_segments
        if n == 0:
            return Detections(scan.stamp, scan.frame_id, scan_index, 0, _NO_LEGS, _NOBODY)
        history = self._histories.get(scan.frame_id)
        if history is None:
            history = self._histories[scan.frame_id] = self._new_history()
        probability = self._classify(scan, segments, history)
        legs = Legs.from_kernel(
            *select_legs(
                probability, self._scan_threshold, segments.x, segments.y, segments.offsets
            )
        )
        return Detections(
            scan.stamp, scan.frame_id, scan_index, n, legs, pair_legs(legs, self.pairing)
        )
