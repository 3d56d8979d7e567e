"""``legdet bench detect``: latency per scan of detection and tracking, against a plain reference.

What is timed, per scan, on one thread (numpy's BLAS limited by threadpoolctl, onnxruntime and
XGBoost with one thread), after a warm-up, median and 99th percentile:

* legdet, end to end: :meth:`LegDetector.detect` (segment, features, classify, pair legs into
  people) and :meth:`Tracker.update` on the scans in order (the tracker is reset before each pass;
  scans are re-stamped one sensor period apart so that tracking sees a stream). Reading is
  excluded: the scans are in memory, as in a ROS node that has just received its message. For
  real bags the cost of reading (rosbags decoding and :class:`Scan` checks) is reported apart.
* each stage on its own: segment, features, classify, pair, track.
* the reference: the same stream through per-segment Python segmentation and the paper's nine
  features (:mod:`legdet.experiments.bench.reference`), ``XGBClassifier.predict_proba`` once per
  scan (200 trees of depth 6, as the shipped simulator model, trained here on simulated
  features), the same pairing and the same tracker. legdet's side runs the same classifier, saved
  as a model file with the shipped ``simulator`` model's settings, so that both compute the same
  features with the same trees (the shipped models' own features, ``surround``, have no plain
  reference).
* the shipped ``simulator`` model's :meth:`LegDetector.detect` on the simulated scans, apart
  (``shipped_detect``: its 57 features instead of nine).
* the classifier options at the per-scan batch size (the scans' own feature matrices, about 20
  rows): the model file's onnxruntime session, XGBoost's ``Booster.inplace_predict`` and
  ``XGBClassifier.predict_proba`` (on the bench's classifier of the same size), and the compiled
  tree predictor of :mod:`legdet.model.trees` (on the model file).

Scans: busy simulated SICK LMS200 scans (361 beams, 16-26 segments, as ``legdet bench core``) and,
with ``real``, the 768-beam scans of the leg_tracker bags (the default model is applied as it is:
the figures are about speed, not accuracy).
"""

from __future__ import annotations

import importlib
import logging
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from tempfile import TemporaryDirectory
from typing import TYPE_CHECKING, TypeVar

import numpy as np
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

from legdet.config import Config
from legdet.detect.detector import LegDetector, select_legs
from legdet.detect.people import pair_legs
from legdet.experiments.bench.core import Timing, bench_scans
from legdet.experiments.bench.machine import machine
from legdet.experiments.bench.reference import reference_features, reference_segments
from legdet.io.bags import laserscan_topics, read_scans
from legdet.model.trees import CompiledTrees
from legdet.results.detections import Detections, Legs
from legdet.sensors.laser import Scan

__all__ = ["GOAL_MEDIAN_US", "GOAL_SPEEDUP", "DetectBenchmark", "PipelineCase", "bench_detect"]

GOAL_MEDIAN_US = 150.0
"""Goal: median end-to-end latency per 361-beam scan (us)."""
GOAL_SPEEDUP = 20.0
"""Goal: times faster than the reference (medians)."""
REAL_BEAMS = 768
"""Beams of the leg_tracker bags' scans."""

if TYPE_CHECKING:
    from xgboost import XGBClassifier

    from legdet.model.file import Manifest
    from legdet.track.tracker import Tracker

_T = TypeVar("_T")
_WARMUP = 20
_STAGES = ("segment", "features", "classify", "pair", "track")


@dataclass(frozen=True)
class PipelineCase:
    """The figures of one kind of scan.

    Attributes:
        name: ``lms200_sim`` or ``real_768``.
        scans: Distinct scans.
        beams: Beams per scan.
        segments_per_scan: Mean segments per scan.
        legs_per_scan: Mean legs per scan.
        people_per_scan: Mean people per scan.
        legdet: End to end (detect, then track when a tracker exists), per scan.
        legdet_detect: Detection alone (:meth:`LegDetector.detect`), per scan.
        stages: Each stage on its own, per scan.
        reference: The reference pipeline, per scan.
        speedup_median: Reference median over legdet median.
        read_us_per_scan: Mean cost of reading a scan from its bag (us), not part of ``legdet``;
            None for simulated scans.
    """

    name: str
    scans: int
    beams: int
    segments_per_scan: float
    legs_per_scan: float
    people_per_scan: float
    legdet: Timing
    legdet_detect: Timing
    stages: dict[str, Timing]
    reference: Timing
    speedup_median: float
    read_us_per_scan: float | None


@dataclass(frozen=True)
class DetectBenchmark:
    """Result of ``legdet bench detect``."""

    read: str
    track: str
    repeats: int
    classifier_rows_per_call: float
    classifiers: dict[str, Timing]
    classifier_used: str
    classifier_fastest: str
    shipped_detect: Timing
    """:meth:`LegDetector.detect` of the shipped ``simulator`` model on the simulated scans."""
    goal_median_us: float
    goal_speedup: float
    cases: list[PipelineCase]
    machine: dict[str, str]

    def as_dict(self) -> dict[str, object]:
        """Return the result as plain data, for JSON."""
        return asdict(self)


def _timing(samples_ns: Sequence[int]) -> Timing:
    us = np.asarray(samples_ns, np.float64) / 1e3
    return Timing(
        median_us=float(np.median(us)),
        p99_us=float(np.percentile(us, 99)),
        mean_us=float(us.mean()),
    )


def _tracker() -> Tracker | None:
    """A tracker, or None where :mod:`legdet.track.tracker` is not there."""
    try:
        module = importlib.import_module("legdet.track.tracker")
    except ImportError:
        return None
    tracker: Tracker = module.Tracker()
    return tracker


def _stream(scans: Sequence[Scan], period_s: float) -> list[Scan]:
    """The scans re-stamped one period apart, so that a tracker sees an ordered stream."""
    return [replace(scan, stamp=k * period_s) for k, scan in enumerate(scans)]


def _time_stream(
    step: Callable[[int, _T], object],
    items: Sequence[_T],
    repeats: int,
    reset: Callable[[], None] = lambda: None,
) -> Timing:
    """Time ``step`` on every item in order: a warm-up, then passes with ``reset`` before each."""
    reset()
    for k, item in enumerate(items[:_WARMUP]):
        step(k, item)  # compile, fill caches
    samples = []
    for _ in range(repeats):
        reset()
        for k, item in enumerate(items):
            t0 = time.perf_counter_ns()
            step(k, item)
            samples.append(time.perf_counter_ns() - t0)
    return _timing(samples)


def _stages(
    detector: LegDetector,
    tracker: Tracker | None,
    scans: Sequence[Scan],
    repeats: int,
) -> dict[str, Timing]:
    """Time each stage of detection (and tracking) on its own, in one pass per repeat."""
    samples: dict[str, list[int]] = {name: [] for name in _STAGES}

    for r in range(repeats + 1):  # the first pass warms up
        if tracker is not None:
            tracker.reset()
        for k, scan in enumerate(scans):
            t0 = time.perf_counter_ns()
            segments = detector.segmenter.segment(scan)
            t1 = time.perf_counter_ns()
            features = detector.feature_set.compute(segments)
            t2 = time.perf_counter_ns()
            if segments.n_segments:
                p = detector.classifier.predict_proba(features)
                legs = Legs.from_kernel(
                    *select_legs(p, detector.threshold, segments.x, segments.y, segments.offsets)
                )
            else:
                legs = Legs.empty()
            t3 = time.perf_counter_ns()
            people = pair_legs(legs, detector.config.detect)
            t4 = time.perf_counter_ns()
            if tracker is not None:
                found = Detections(scan.stamp, scan.frame_id, k, segments.n_segments, legs, people)
                tracker.update(found)
            t5 = time.perf_counter_ns()
            if r:
                for name, a, b in zip(
                    _STAGES, (t0, t1, t2, t3, t4), (t1, t2, t3, t4, t5), strict=True
                ):
                    samples[name].append(b - a)
    return {
        name: _timing(s) for name, s in samples.items() if tracker is not None or name != "track"
    }


def _reference_classifier(seed: int) -> XGBClassifier:
    """XGBoost of the simulator model's size (200 trees, depth 6) fitted on simulated features."""
    from xgboost import XGBClassifier  # noqa: PLC0415

    from legdet.sim.labels import labelled_features  # noqa: PLC0415
    from legdet.sim.scenarios import make_scenario  # noqa: PLC0415
    from legdet.sim.simulate import simulate  # noqa: PLC0415

    config = Config()
    tables = [
        labelled_features(simulate(make_scenario(name, seed, 150), config.sim), config)
        for name in ("group", "objects")
    ]
    X = np.concatenate([t.values for t in tables])
    y = np.concatenate([t.label for t in tables])
    known = y >= 0
    clf = XGBClassifier(n_estimators=200, max_depth=6, n_jobs=1, random_state=seed)
    return clf.fit(X[known], y[known])


def _reference_detector(clf: XGBClassifier, shipped: Manifest, folder: Path) -> LegDetector:
    """A detector of the reference's own classifier, saved as a model file.

    Its features are the paper's nine, as the reference computes them; its segmentation,
    threshold and detection settings are those of ``shipped``, the ``simulator`` model's.
    """
    from legdet.features.paper import PAPER  # noqa: PLC0415
    from legdet.learn.export import save_model  # noqa: PLC0415

    manifest = replace(
        shipped,
        model_name="bench-reference",
        feature_set=PAPER.name,
        feature_set_version=PAPER.version,
        columns=PAPER.columns,
        hyper_parameters={},
        metrics={},
    )
    return LegDetector(save_model(clf, manifest, folder / "reference.legdet.onnx"))


def _reference_step(
    detector: LegDetector,
    clf: XGBClassifier,
    tracker: Tracker | None,
) -> Callable[[int, Scan], object]:
    config, threshold = detector.config, detector.threshold

    def step(k: int, scan: Scan) -> object:
        parts = reference_segments(scan, detector.segment_config)
        if parts:
            X = np.array([reference_features(p) for p in parts])
            p = clf.predict_proba(X)[:, 1]
            keep = np.flatnonzero(p >= threshold)
            centres = np.array([parts[i].mean(axis=0) for i in keep]).reshape(-1, 2)
            legs = Legs(centres[:, 0], centres[:, 1], p[keep], keep)
        else:
            legs = Legs.empty()
        found = Detections(
            scan.stamp, scan.frame_id, k, len(parts), legs, pair_legs(legs, config.detect)
        )
        return found if tracker is None else tracker.update(found)

    return step


def _case(
    name: str,
    scans: list[Scan],
    detector: LegDetector,
    clf: XGBClassifier,
    repeats: int,
    read_us: float | None,
) -> PipelineCase:
    tracker = _tracker()
    reset: Callable[[], None] = (lambda: None) if tracker is None else tracker.reset

    def ours(k: int, scan: Scan) -> object:
        found = detector.detect(scan, k)
        return found if tracker is None else tracker.update(found)

    found = [detector.detect(s, k) for k, s in enumerate(scans)]
    legdet = _time_stream(ours, scans, repeats, reset)
    detect_only = _time_stream(lambda k, s: detector.detect(s, k), scans, repeats)
    stages = _stages(detector, tracker, scans, repeats)
    reference = _time_stream(
        _reference_step(detector, clf, tracker), scans, max(1, repeats // 3), reset
    )
    return PipelineCase(
        name=name,
        scans=len(scans),
        beams=scans[0].n_beams,
        segments_per_scan=float(np.mean([f.n_segments for f in found])),
        legs_per_scan=float(np.mean([f.legs.n for f in found])),
        people_per_scan=float(np.mean([f.people.n for f in found])),
        legdet=legdet,
        legdet_detect=detect_only,
        stages=stages,
        reference=reference,
        speedup_median=reference.median_us / legdet.median_us,
        read_us_per_scan=read_us,
    )


def _classifiers(
    detector: LegDetector,
    clf: XGBClassifier,
    scans: Sequence[Scan],
    repeats: int,
) -> tuple[dict[str, Timing], float]:
    """Time each classifier option on the scans' own feature matrices."""
    matrices = [detector.feature_set.compute(detector.segmenter.segment(s)) for s in scans]
    matrices = [m for m in matrices if m.shape[0]]
    booster = clf.get_booster()
    booster.set_param({"nthread": 1})
    options: dict[str, Callable[[int, NDArray[np.float64]], object]] = {
        "onnxruntime (model file session)": lambda _, m: detector.model.predict_proba(m),
        "xgboost Booster.inplace_predict": lambda _, m: booster.inplace_predict(m),
        "xgboost XGBClassifier.predict_proba": lambda _, m: clf.predict_proba(m),
    }
    fast = detector.classifier
    if not isinstance(fast, CompiledTrees):
        from legdet.model.trees import compiled_classifier  # noqa: PLC0415

        fast = compiled_classifier(detector.model)
    if isinstance(fast, CompiledTrees):
        options[CompiledTrees.name] = lambda _, m: fast.predict_proba(m)
    timings = {name: _time_stream(fn, matrices, repeats) for name, fn in options.items()}
    return timings, float(np.mean([m.shape[0] for m in matrices]))


def _real_scans(folder: Path, n_scans: int) -> tuple[list[Scan], float]:
    """Up to ``n_scans`` 768-beam scans of the bags in ``folder``, and the read cost per scan."""
    scans: list[Scan] = []
    elapsed = 0
    for bag in sorted(Path(folder).glob("*.bag")):
        for topic in laserscan_topics(bag):
            t0 = time.perf_counter_ns()
            for scan in read_scans(bag, topic):
                if scan.n_beams == REAL_BEAMS:
                    scans.append(scan)
                if len(scans) >= n_scans:
                    break
            elapsed += time.perf_counter_ns() - t0
            if len(scans) >= n_scans:
                return scans, elapsed / 1e3 / len(scans)
    return scans, elapsed / 1e3 / max(len(scans), 1)


@contextmanager
def _quiet() -> Iterator[None]:
    """Silence warnings of the run (another sensor than the model's, stamps): speed only."""
    logging.disable(logging.WARNING)
    try:
        yield
    finally:
        logging.disable(logging.NOTSET)


def bench_detect(
    n_scans: int = 300, repeats: int = 3, real: Path | None = None, seed: int = 0
) -> DetectBenchmark:
    """Time detection (and tracking) per scan, stage by stage, against the reference.

    Args:
        n_scans: Distinct scans of each kind.
        repeats: Passes over the scans (the reference gets a third of them, at least one).
        real: Folder of the leg_tracker bags, for the 768-beam case; None skips it.
        seed: Seed of the simulated scans and of the reference classifier.

    Returns:
        The figures.
    """
    from legdet.sensors.laser import sensor  # noqa: PLC0415

    tracker = _tracker()
    with threadpool_limits(limits=1), _quiet(), TemporaryDirectory() as folder:
        clf = _reference_classifier(seed)
        shipped = LegDetector("simulator")
        # legdet's side: the reference's features and trees, the shipped model's settings
        detector = _reference_detector(clf, shipped.model.manifest, Path(folder))
        sim = _stream(bench_scans(n_scans, seed), sensor("sick_lms200").scan_time)
        cases = [_case("lms200_sim", sim, detector, clf, repeats, None)]
        shipped_detect = _time_stream(lambda k, s: shipped.detect(s, k), sim, repeats)
        classifiers, rows = _classifiers(detector, clf, sim, repeats)
        if real is not None:
            scans, read_us = _real_scans(real, n_scans)
            if scans:
                real_detector = LegDetector(detector.model)
                stream = _stream(scans, 1.0 / 7.5)  # the leg_tracker scanner runs at 7.5 Hz
                cases.append(_case("real_768", stream, real_detector, clf, repeats, read_us))
    used = getattr(detector.classifier, "name", "onnxruntime (model file session)")
    return DetectBenchmark(
        read="excluded from legdet and reference (scans in memory); read_us_per_scan apart",
        track=(
            "legdet.track.Tracker.update included (reset before each pass)"
            if tracker is not None
            else "skipped: legdet.track.tracker is not available"
        ),
        repeats=repeats,
        classifier_rows_per_call=rows,
        classifiers=classifiers,
        classifier_used=used,
        classifier_fastest=min(classifiers, key=lambda k: classifiers[k].median_us),
        shipped_detect=shipped_detect,
        goal_median_us=GOAL_MEDIAN_US,
        goal_speedup=GOAL_SPEEDUP,
        cases=cases,
        machine=machine(),
    )
