"""The leg detector on simulated scans, with the shipped models, and on bad input."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pytest
from numpy.typing import NDArray
from sklearn.linear_model import LogisticRegression

from legdet.config import Config, SegmentConfig, SimConfig
from legdet.detect import LegDetector
from legdet.detect.history import SPEED_COLUMN, history_columns
from legdet.errors import ModelFileError
from legdet.features.paper import PAPER
from legdet.learn.export import save_model
from legdet.model.default import default_model_path, load_default_model, simulator_model_path
from legdet.model.file import LoadedModel, Manifest, load_model
from legdet.model.trees import CompiledTrees
from legdet.sensors.laser import Scan, sensor
from legdet.sim import Recording, make_scenario, simulate


@pytest.fixture(scope="module")
def recording() -> Recording:
    return simulate(make_scenario("group", 3, n_scans=10), SimConfig())


# The simulator's scans go to the shipped simulator model, with its detection settings.
SIM_CONFIG = Config().with_overrides("detect", single_leg_min_probability=0.0)


@pytest.fixture(scope="module")
def detector() -> LegDetector:
    return LegDetector("simulator", SIM_CONFIG)


def _people_in_laser_frame(rec: Recording, k: int) -> NDArray[np.float64]:
    """True positions (n, 2) of the people at scan k hit by at least six beams."""
    rows = np.flatnonzero(rec.person_scan == k)
    hits = rec.beam_person()[k]
    counts = np.bincount(hits[hits >= 0], minlength=int(rec.person_id.max()) + 1)
    rows = rows[counts[rec.person_id[rows]] >= 6]
    x, y, yaw = rec.robot_pose[k]
    d = rec.person_xy[rows] - [x, y]
    c, s = np.cos(yaw), np.sin(yaw)
    return np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]])


def test_defaults_come_from_the_shipped_model() -> None:
    detector = LegDetector()
    m = detector.model.manifest
    assert detector.model.path == default_model_path()
    assert detector.segment_config == SegmentConfig.model_validate(m.segmentation)
    assert detector.feature_set.columns == m.columns
    assert m.history_features == 0  # one scan's features (recipe real-history: their means too)
    assert detector.feature_set.name == "surround"
    assert detector.threshold == m.threshold
    assert isinstance(detector.classifier, CompiledTrees)
    assert detector.sensor is not None
    assert detector.sensor.name == "leg_tracker"


def test_the_simulator_model_is_shipped_too(detector: LegDetector) -> None:
    assert detector.model.path == simulator_model_path()
    assert detector.feature_set.name == "surround"
    assert detector.sensor is not None
    assert detector.sensor.name == "sick_lms200"


def test_most_visible_people_are_found(detector: LegDetector, recording: Recording) -> None:
    found = total = 0
    for k, scan in enumerate(recording.scans()):
        d = detector.detect(scan, k)
        assert d.scan_index == k
        assert d.stamp == scan.stamp
        assert d.frame_id == scan.frame_id
        assert 0 <= d.legs.segment.min(initial=0) <= d.legs.segment.max(initial=0) < d.n_segments
        for array in (d.legs.probability, d.people.probability):
            assert np.all((array >= 0.0) & (array <= 1.0))
        assert np.all(d.legs.probability >= detector.threshold)
        for px, py in _people_in_laser_frame(recording, k):
            total += 1
            found += bool(d.people.n and np.hypot(d.people.x - px, d.people.y - py).min() < 0.5)
    assert total > 50
    assert found / total > 0.6


def test_the_threshold_is_configurable(recording: Recording) -> None:
    scan = recording.scans()[0]
    strict = LegDetector("simulator", Config().with_overrides("detect", leg_threshold=0.99))
    assert strict.threshold == 0.99
    assert strict.detect(scan).legs.n < LegDetector("simulator").detect(scan).legs.n


@pytest.mark.parametrize("value", [np.nan, np.inf, 0.0, 100.0])
def test_a_scan_without_any_return_gives_empty_detections(
    detector: LegDetector, value: float
) -> None:
    spec = sensor("sick_lms200")
    d = detector.detect(spec.make_scan(np.full(spec.n_beams, value), stamp=2.5), 7)
    assert (d.n_segments, d.legs.n, d.people.n) == (0, 0, 0)
    assert (d.stamp, d.scan_index) == (2.5, 7)


def test_another_sensor_warns_once_naming_both(
    recording: Recording, caplog: pytest.LogCaptureFixture
) -> None:
    detector = LegDetector("simulator")
    spec = sensor("hokuyo_utm30lx")
    ranges = np.full(spec.n_beams, 4.0)
    ranges[500:520] = 1.5
    with caplog.at_level(logging.WARNING, logger="legdet.detect.detector"):
        for k in range(3):
            detector.detect(spec.make_scan(ranges, stamp=float(k)), k)
    sensor_warnings = [r for r in caplog.records if "trained for" in r.getMessage()]
    assert len(sensor_warnings) == 1
    message = sensor_warnings[0].getMessage()
    assert "1081 beams" in message
    assert "sick_lms200" in message
    assert "361 beams" in message
    # and it says what to do: the commands that make a model for this scanner
    assert "legdet label --features surround" in message
    assert "legdet train --natural" in message
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="legdet.detect.detector"):
        LegDetector("simulator").detect(recording.scans()[0])  # its own sensor: no warning
    assert not caplog.records


@pytest.mark.parametrize(("name", "warns"), [("hokuyo_utm30lx", False), ("rplidar_a1", True)])
def test_a_portable_model_warns_only_for_a_far_other_resolution(
    name: str, warns: bool, caplog: pytest.LogCaptureFixture
) -> None:
    spec = sensor(name)  # 0.25 degrees: within 1.5x of the model's 0.35; 1 degree: not
    ranges = np.full(spec.n_beams, 4.0)
    with caplog.at_level(logging.WARNING, logger="legdet.detect.detector"):
        LegDetector().detect(spec.make_scan(ranges, stamp=0.0))
    told = [r.getMessage() for r in caplog.records if "trained for" in r.getMessage()]
    assert bool(told) == warns
    if warns:  # a threshold of its own for 1 degree is named; the recorded one is not repeated
        detector = LegDetector()
        threshold = detector.threshold_for(spec.angle_increment)
        named = f"at the leg threshold it has for this resolution, {threshold:.3g}" in told[0]
        assert named == (threshold != detector.threshold)


def test_a_beam_count_change_warns_once(
    recording: Recording, caplog: pytest.LogCaptureFixture
) -> None:
    detector = LegDetector()
    lms = recording.scans()[:2]
    spec = sensor("rplidar_a2")
    other = spec.make_scan(np.full(spec.n_beams, 3.0), stamp=1.0)
    with caplog.at_level(logging.WARNING, logger="legdet.detect.detector"):
        results = [detector.detect(s, k) for k, s in enumerate([lms[0], other, lms[1], other])]
    changes = [r for r in caplog.records if "beam count changed" in r.getMessage()]
    assert len(changes) == 1
    assert "from 361 to 400" in changes[0].getMessage()
    assert results[0].n_segments > 0
    assert results[2].n_segments > 0  # every scan is segmented on its own


def _save(tmp_path: Path, manifest: Manifest) -> Path:
    rng = np.random.default_rng(0)
    X = rng.normal(size=(200, len(manifest.columns)))
    clf = LogisticRegression().fit(X, (X[:, 0] > 0).astype(int))
    return save_model(clf, manifest, tmp_path / manifest.model_name)


def test_a_model_file_for_other_features_is_refused(tmp_path: Path) -> None:
    columns = (
        "depth",
        "width",
        "girth",
        "radius",
        "sigma",
        "area",
        "distance",
        "n_points",
        "angles",
    )
    path = _save(tmp_path, Manifest("renamed", "paper", 1, columns))
    with pytest.raises(ModelFileError, match="a model file for other features") as err:
        LegDetector(path)
    assert str(path) in str(err.value)
    assert "girth" in str(err.value)
    assert "perimeter" in str(err.value)
    no_means = _save(tmp_path, Manifest("no_means", "paper", 1, PAPER.columns, history_features=8))
    with pytest.raises(ModelFileError, match="history_depth") as err:  # it expects their means
        LegDetector(no_means)
    unknown = _save(tmp_path, Manifest("unknown", "no_such_set", 1, PAPER.columns))
    with pytest.raises(ModelFileError, match="no feature set 'no_such_set'"):
        LegDetector(unknown)


def test_a_model_of_history_features_takes_their_means_of_the_last_scans(tmp_path: Path) -> None:
    columns = (*PAPER.columns, *history_columns(PAPER.columns))
    path = _save(tmp_path, Manifest("means", "paper", 1, columns, history_features=4))
    detector = LegDetector(path, Config().with_overrides("detect", leg_threshold=0.0))
    scans = simulate(make_scenario("group", 3, n_scans=4), SimConfig()).scans()
    found = [detector.detect(s, k) for k, s in enumerate(scans)]  # 18 columns in, each scan
    assert all(f.legs.n == f.n_segments > 0 for f in found)
    assert all(np.all((f.legs.probability >= 0) & (f.legs.probability <= 1)) for f in found)


def test_a_model_of_the_speed_takes_it_last_and_refuses_a_file_without_it(tmp_path: Path) -> None:
    columns = (*PAPER.columns, SPEED_COLUMN)
    path = _save(tmp_path, Manifest("speed", "paper", 1, columns, history_speed=4))
    detector = LegDetector(path, Config().with_overrides("detect", leg_threshold=0.0))
    scans = simulate(make_scenario("group", 3, n_scans=4), SimConfig()).scans()
    found = [detector.detect(s, k) for k, s in enumerate(scans)]  # 10 columns in, each scan
    assert all(f.legs.n == f.n_segments > 0 for f in found)
    assert all(np.all((f.legs.probability >= 0) & (f.legs.probability <= 1)) for f in found)
    no_speed = _save(tmp_path, Manifest("no_speed", "paper", 1, columns))
    with pytest.raises(ModelFileError, match="history_speed") as err:  # it does not measure it
        LegDetector(no_speed)
    assert str(no_speed) in str(err.value)


def test_a_bad_segmentation_in_the_manifest_is_refused(tmp_path: Path) -> None:
    manifest = Manifest("seg", "paper", 1, PAPER.columns, segmentation={"jump_distance_m": -1.0})
    with pytest.raises(ModelFileError, match="jump_distance_m"):
        LegDetector(_save(tmp_path, manifest))


def test_a_model_without_segmentation_uses_the_config(tmp_path: Path, recording: Recording) -> None:
    path = _save(tmp_path, Manifest("linear", "paper", 1, PAPER.columns, sensor="sick_lms200"))
    config = Config().with_overrides("segment", jump_distance_m=0.2)
    detector = LegDetector(str(path), config)
    assert detector.segment_config.jump_distance_m == 0.2
    assert isinstance(detector.classifier, LoadedModel)  # not trees: onnxruntime
    scan: Scan = recording.scans()[0]
    d = detector.detect(scan)
    assert d.n_segments > 0
    assert np.all((d.legs.probability >= 0.0) & (d.legs.probability <= 1.0))


def test_a_loaded_model_is_taken_as_it_is() -> None:
    model = load_model(default_model_path())
    assert LegDetector(model).model is model
    assert LegDetector(load_default_model()).threshold == model.manifest.threshold


@pytest.mark.parametrize("name", ["default", "simulator"])
def test_warm_up_runs_every_step_and_changes_nothing(
    name: str, recording: Recording, caplog: pytest.LogCaptureFixture
) -> None:
    detector = LegDetector(name)
    with caplog.at_level(logging.WARNING, logger="legdet.detect.detector"):
        scan, warm = detector.warm_up()
    assert not caplog.records
    assert scan.n_beams == (768 if name == "default" else 361)  # the model's own sensor
    # Two legs before a wall: every segment a leg, and the two legs paired into one person.
    assert warm.legs.n == warm.n_segments >= 3
    assert warm.people.n == 1
    assert abs(warm.people.x[0] - 1.5) < 0.1
    assert abs(warm.people.y[0]) < 0.1
    # The detector's own state is untouched: the first real scan of another sensor still warns.
    spec = sensor("rplidar_a1")
    with caplog.at_level(logging.WARNING, logger="legdet.detect.detector"):
        detector.detect(spec.make_scan(np.full(spec.n_beams, 4.0)))
    assert any("trained for" in r.getMessage() for r in caplog.records)


def test_a_coarser_scan_takes_the_models_threshold_for_its_step(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    by_step = ((0.5, 0.6), (1.0, 0.2))  # the LMS200's 0.5 degrees, and 1 degree
    path = _save(
        tmp_path,
        Manifest("steps", "paper", 1, PAPER.columns, threshold=0.6, thresholds_by_step=by_step),
    )
    detector = LegDetector(path)
    assert detector.threshold == 0.6
    assert detector.threshold_for(np.radians(0.25)) == 0.6  # finer: the training data's
    assert detector.threshold_for(np.radians(0.5)) == 0.6
    assert detector.threshold_for(-np.radians(0.75)) == pytest.approx(0.4)  # linear in the step
    assert detector.threshold_for(np.radians(2.0)) == pytest.approx(0.2)  # held beyond the last
    fixed = LegDetector(path, Config().with_overrides("detect", leg_threshold=0.7))
    assert fixed.threshold_for(np.radians(1.0)) == 0.7  # the user's threshold: at every step

    spec = sensor("rplidar_a1")  # 1 degree a beam
    rng = np.random.default_rng(1)
    scan = spec.make_scan(rng.uniform(0.5, 6.0, spec.n_beams))
    segments = detector.segmenter.segment(scan)
    p = detector.classifier.predict_proba(detector.feature_set.compute(segments))
    with caplog.at_level(logging.INFO, logger="legdet.detect.detector"):
        legs = detector.detect(scan).legs
        detector.detect(scan)
    assert legs.n == int(np.sum(p >= 0.2)) > int(np.sum(p >= 0.6))
    told = [
        r.getMessage()
        for r in caplog.records
        if "the model's for that resolution" in r.getMessage()
    ]
    assert len(told) == 1
    assert "leg threshold 0.2" in told[0]
    assert "0.6 at its training data's 0.5 degrees" in told[0]


def test_the_sensor_warning_names_the_threshold_for_the_scans_step(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    by_step = ((0.5, 0.6), (1.0, 0.2))
    manifest = Manifest(
        "steps",
        "paper",
        1,
        PAPER.columns,
        threshold=0.6,
        sensor="sick_lms200",
        thresholds_by_step=by_step,
    )
    detector = LegDetector(_save(tmp_path, manifest))
    spec = sensor("rplidar_a1")  # 1 degree a beam: another sensor, with a threshold of its own
    with caplog.at_level(logging.WARNING, logger="legdet.detect.detector"):
        detector.detect(spec.make_scan(np.full(spec.n_beams, 4.0)))
    told = [r.getMessage() for r in caplog.records if "trained for" in r.getMessage()]
    assert len(told) == 1
    assert "at the leg threshold it has for this resolution, 0.2" in told[0]
