"""The auto-labelling job: pairs to labelled chunks, rois, and resumable runs over a bag."""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from numpy.typing import NDArray

from legdet.autolabel.keypoints import Frame, Keypoints
from legdet.autolabel.run import (
    AutolabelStats,
    LabelledFrame,
    autolabel_pairs,
    autolabel_recording,
    segment_rois,
)
from legdet.autolabel.synthetic import SyntheticPose
from legdet.config import Config, SimConfig
from legdet.errors import DataFileError, LegdetError
from legdet.features.table import FeatureTable
from legdet.io.tables import read_feature_table
from legdet.pipeline import extract_features
from legdet.plot.overlay import overlay_writer
from legdet.segment import Segments
from legdet.sensors.camera import Calibration
from legdet.sensors.laser import Scan
from legdet.sim.camera import image_stamp, sim_calibration, truth_keypoints
from legdet.sim.export import write_recording_bag
from legdet.sim.recording import Recording
from legdet.sim.scenarios import make_scenario
from legdet.sim.simulate import simulate

CAL = sim_calibration()


@pytest.fixture(scope="module")
def recording() -> Recording:
    return simulate(make_scenario("group", 3, 10), SimConfig())


def pairs(recording: Recording, calibration: Calibration = CAL) -> Iterator[tuple[Scan, Frame]]:
    cam = calibration.camera
    blank = np.zeros((cam.height, cam.width, 3), np.uint8)
    for k, scan in enumerate(recording.scans()):
        truth = truth_keypoints(recording, k)
        yield scan, Frame(blank, image_stamp(recording, k), truth=truth)


def config(chunk: int = 4) -> Config:
    return Config().with_overrides("autolabel", chunk_scans=chunk)


def test_pairs_are_labelled_in_chunks_with_the_rows_of_extract_features(
    recording: Recording,
) -> None:
    cfg = config(4)
    detector = SyntheticPose(CAL, cfg.autolabel, seed=1)
    chunks = list(autolabel_pairs(pairs(recording), detector, CAL, cfg, recording="group"))
    assert [c.stats.pairs for c in chunks] == [4, 4, 2]
    table = FeatureTable.concatenate([c.table for c in chunks])
    _, expected = extract_features(recording.scans(), cfg, source="bag", recording="group")
    np.testing.assert_array_equal(table.values, expected.values)
    np.testing.assert_array_equal(table.scan_index, expected.scan_index)
    np.testing.assert_array_equal(table.segment_index, expected.segment_index)
    total = sum((c.stats for c in chunks), AutolabelStats())
    assert total.legs == int(np.sum(table.label == 1)) > 0
    assert total.negatives == int(np.sum(table.label == 0)) > 0
    assert total.unknown == int(np.sum(table.label == -1)) > 0
    assert total.legs + total.negatives + total.unknown == table.n_rows
    assert total.people > 0
    assert chunks[0].table.metadata["autolabel.backend"] == "synthetic"
    assert json.loads(chunks[0].table.metadata["autolabel.stats"])["pairs"] == 4


def test_frames_reach_the_callback_with_rois(recording: Recording) -> None:
    cfg = config(100)
    seen: list[int] = []

    def on_frame(item: LabelledFrame) -> None:
        assert item.labels.label.size == item.segments.n_segments
        assert item.frame.rois.shape[1] == 4
        seen.append(item.scan_index)

    detector = SyntheticPose(CAL, cfg.autolabel)
    list(
        autolabel_pairs(
            pairs(recording),
            detector,
            CAL,
            cfg,
            recording="g",
            first_scan_index=5,
            on_frame=on_frame,
        )
    )
    assert seen == list(range(5, 15))


def segments(parts: list[NDArray[np.float64]]) -> Segments:
    points = np.concatenate(parts)
    n = len(parts)
    return Segments(
        x=points[:, 0],
        y=points[:, 1],
        beam=np.arange(len(points), dtype=np.int32),
        offsets=np.concatenate([[0], np.cumsum([len(p) for p in parts])]).astype(np.int64),
        scan_index=np.zeros(n, np.int64),
        occluded_before=np.zeros(n, bool),
        occluded_after=np.zeros(n, bool),
    )


def test_rois_cover_people_and_skip_walls() -> None:
    left = np.column_stack([np.full(5, 3.0), np.linspace(0.08, 0.16, 5)])
    right = np.column_stack([np.full(5, 3.0), np.linspace(-0.16, -0.08, 5)])
    wall = np.column_stack([np.full(20, 6.0), np.linspace(-2.0, 0.0, 20)])
    boxes = segment_rois(segments([left, right, wall]), CAL, Config().autolabel)
    assert boxes.shape == (1, 4)  # the two legs' boxes merge; the wall gets none
    x0, y0, x1, y1 = boxes[0].tolist()
    uv, _ = CAL.project_scan_points([3.0], [0.0])
    assert x0 < uv[0, 0] < x1
    assert y0 < uv[0, 1] < y1
    assert 0 <= x0 < x1 <= CAL.camera.width
    assert 0 <= y0 < y1 <= CAL.camera.height
    assert segment_rois(Segments.empty(), CAL, Config().autolabel).shape == (0, 4)


def test_an_image_of_another_size_is_refused(recording: Recording) -> None:
    scan = recording.scans()[0]
    frame = Frame(np.zeros((10, 10, 3), np.uint8), 0.0, truth=np.zeros((0, 4, 3)))
    cfg = config()
    with pytest.raises(
        DataFileError, match=r"pair 0 .* is 10x10 px; the calibration is for 640x480"
    ):
        list(
            autolabel_pairs(
                [(scan, frame)], SyntheticPose(CAL, cfg.autolabel), CAL, cfg, recording="r"
            )
        )


class Failing:
    """A detector that fails after some frames, as an interrupted run would."""

    name = "synthetic"

    def __init__(self, inner: SyntheticPose, fail_after: int | None) -> None:
        self.inner = inner
        self.seed = inner.seed
        self.fail_after = fail_after
        self.calls = 0

    def detect(self, frame: Frame) -> Keypoints:
        if self.fail_after is not None and self.calls >= self.fail_after:
            msg = "simulated crash"
            raise LegdetError(msg)
        self.calls += 1
        return self.inner.detect(frame)


@pytest.fixture(scope="module")
def bag(recording: Recording, tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("bags") / "group.bag"
    write_recording_bag(recording, path, "ros1", camera=CAL, frame_drop=0.2, seed=1)
    return path


def test_a_recording_is_labelled_and_written(bag: Path, tmp_path: Path) -> None:
    cfg = config(3)
    out = tmp_path / "labelled.parquet"
    progress: list[tuple[int, int]] = []
    stats = autolabel_recording(
        bag,
        out,
        CAL,
        SyntheticPose(CAL, cfg.autolabel, seed=2),
        cfg,
        on_frame=overlay_writer(tmp_path / "overlays", CAL, cfg.autolabel),
        progress=lambda done, total: progress.append((done, total)),
        calibration_file=Path("cam.json"),
    )
    table = read_feature_table(out)
    assert stats.scans == 10
    assert stats.frames + stats.unmatched_scans == 10
    assert stats.pairs == stats.frames
    assert stats.legs + stats.negatives + stats.unknown == table.n_rows
    assert set(np.unique(table.label).tolist()) <= {-1, 0, 1}
    assert table.metadata["autolabel.calibration_file"] == "cam.json"
    assert json.loads(table.metadata["autolabel.stats"]) == stats.as_dict()
    assert json.loads(table.metadata["autolabel.config"])["max_leg_distance_m"] == 0.15
    assert table.metadata["autolabel.backend"] == "synthetic"
    assert not out.with_name(out.name + ".parts").exists()
    assert len(list((tmp_path / "overlays").glob("*.png"))) == stats.pairs
    assert progress[0] == (0, stats.pairs)
    assert progress[-1] == (stats.pairs, stats.pairs)


def test_an_interrupted_run_resumes_after_its_last_chunk(bag: Path, tmp_path: Path) -> None:
    cfg = config(3)
    whole = tmp_path / "whole.parquet"
    autolabel_recording(bag, whole, CAL, SyntheticPose(CAL, cfg.autolabel, seed=4), cfg)
    out = tmp_path / "resumed.parquet"
    crashing = Failing(SyntheticPose(CAL, cfg.autolabel, seed=4), fail_after=5)
    with pytest.raises(LegdetError, match="simulated crash"):
        autolabel_recording(bag, out, CAL, crashing, cfg)
    parts = out.with_name(out.name + ".parts")
    assert sorted(p.name for p in parts.glob("*.parquet")) == ["chunk-000000.parquet"]
    assert not out.exists()
    again = Failing(SyntheticPose(CAL, cfg.autolabel, seed=4), fail_after=None)
    stats = autolabel_recording(bag, out, CAL, again, cfg)
    assert again.calls == stats.pairs - 3  # the first chunk was not labelled again
    a, b = read_feature_table(whole), read_feature_table(out)
    np.testing.assert_array_equal(a.label, b.label)
    np.testing.assert_array_equal(a.values, b.values)
    np.testing.assert_array_equal(a.scan_index, b.scan_index)


def test_parts_of_a_run_with_other_settings_are_discarded(bag: Path, tmp_path: Path) -> None:
    out = tmp_path / "out.parquet"
    cfg = config(3)
    crashing = Failing(SyntheticPose(CAL, cfg.autolabel), fail_after=4)
    with pytest.raises(LegdetError):
        autolabel_recording(bag, out, CAL, crashing, cfg)
    other = cfg.with_overrides("autolabel", max_leg_distance_m=0.2)
    detector = Failing(SyntheticPose(CAL, other.autolabel), fail_after=None)
    stats = autolabel_recording(bag, out, CAL, detector, other)
    assert detector.calls == stats.pairs


def test_parts_of_a_run_with_another_seed_or_recording_are_discarded(
    bag: Path, tmp_path: Path
) -> None:
    out = tmp_path / "out.parquet"
    cfg = config(3)
    with pytest.raises(LegdetError):
        autolabel_recording(bag, out, CAL, Failing(SyntheticPose(CAL, cfg.autolabel), 4), cfg)
    reseeded = Failing(SyntheticPose(CAL, cfg.autolabel, seed=1), fail_after=None)
    stats = autolabel_recording(bag, out, CAL, reseeded, cfg)
    assert reseeded.calls == stats.pairs  # nothing of the seed-0 run was kept
    copy = tmp_path / "copy.bag"
    copy.write_bytes(bag.read_bytes())
    with pytest.raises(LegdetError):
        autolabel_recording(copy, out, CAL, Failing(SyntheticPose(CAL, cfg.autolabel), 4), cfg)
    copy.write_bytes(bag.read_bytes())  # the recording at that path is replaced
    os.utime(copy, ns=(1, 1))
    again = Failing(SyntheticPose(CAL, cfg.autolabel), fail_after=None)
    stats = autolabel_recording(copy, out, CAL, again, cfg)
    assert again.calls == stats.pairs


def test_a_recording_without_any_pair_is_refused(bag: Path, tmp_path: Path) -> None:
    cfg = Config().with_overrides("autolabel", max_sync_s=0.001)
    with pytest.raises(DataFileError, match=r"no scan has an image within max_sync_s"):
        autolabel_recording(
            bag, tmp_path / "x.parquet", CAL, SyntheticPose(CAL, cfg.autolabel), cfg
        )
