"""Simulated recordings as bags: with a camera, images and true keypoints beside the scans."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from typer.testing import CliRunner

from legdet.autolabel.calibfile import read_calibration
from legdet.autolabel.run import autolabel_recording
from legdet.autolabel.synthetic import SyntheticPose
from legdet.cli.main import app
from legdet.config import Config, SimConfig
from legdet.errors import ConfigError, DataFileError
from legdet.experiments.label_quality import autolabel_simulated
from legdet.io import read_messages, read_scans
from legdet.io.bags import laserscan_topics
from legdet.io.tables import read_feature_table
from legdet.sim.camera import IMAGE_DELAY_S, render_image, sim_calibration, truth_keypoints
from legdet.sim.export import IMAGE_TOPIC, KEYPOINTS_TOPIC, kept_frames, write_recording_bag
from legdet.sim.recording import Recording
from legdet.sim.scenarios import make_scenario
from legdet.sim.simulate import simulate


@pytest.fixture(scope="module")
def recording() -> Recording:
    return simulate(make_scenario("random", 2, 8), SimConfig())


@pytest.mark.parametrize("name", ["bag", "run.bag"])
def test_a_camera_adds_images_and_keypoints(
    recording: Recording, tmp_path: Path, name: str
) -> None:
    calibration = sim_calibration()
    path = tmp_path / name
    write_recording_bag(
        recording, path, "ros1" if name.endswith(".bag") else "db3", camera=calibration
    )
    scans = list(read_scans(path, "/scan"))
    images = list(read_messages(path, IMAGE_TOPIC))
    keypoints = list(read_messages(path, KEYPOINTS_TOPIC))
    assert len(scans) == len(images) == len(keypoints) == recording.n_scans
    delay_ns = round(IMAGE_DELAY_S * 1e9)
    for k, ((t_img, image), (t_kp, poses)) in enumerate(zip(images, keypoints, strict=True)):
        scan_ns = round(recording.stamp[k] * 1e9)
        assert t_img == t_kp == scan_ns + delay_ns
        stamp = image.header.stamp.sec * 10**9 + image.header.stamp.nanosec
        assert stamp == t_img
        assert image.header.frame_id == "camera"
        assert image.format == "jpeg"
        pixels = cv2.imdecode(np.asarray(image.data, np.uint8), cv2.IMREAD_COLOR)
        assert pixels is not None
        assert pixels.shape == (480, 640, 3)
        # JPEG is lossy but close to the rendered picture.
        rendered = render_image(recording, k, calibration).astype(np.float64)
        assert np.abs(pixels.astype(np.float64) - rendered).mean() < 3.0
        assert poses.header.frame_id == "laser"
        points = np.array([[p.position.x, p.position.y, p.position.z] for p in poses.poses])
        truth = truth_keypoints(recording, k)
        assert points.shape == (truth.shape[0] * 4, 3)
        np.testing.assert_allclose(points.reshape(-1, 4, 3), truth)
    assert laserscan_topics(path) == ["/scan"]


def test_frames_are_dropped_by_seed(recording: Recording, tmp_path: Path) -> None:
    kept = kept_frames(1000, 0.1, seed=4)
    assert 50 < np.sum(~kept) < 150
    np.testing.assert_array_equal(kept, kept_frames(1000, 0.1, seed=4))
    assert not np.array_equal(kept, kept_frames(1000, 0.1, seed=5))
    assert kept_frames(10, 0.0, seed=0).all()
    write_recording_bag(recording, tmp_path / "bag", camera=sim_calibration(), frame_drop=0.5)
    images = [t for t, _ in read_messages(tmp_path / "bag", IMAGE_TOPIC)]
    want = [
        round(recording.stamp[k] * 1e9) + round(IMAGE_DELAY_S * 1e9)
        for k in np.flatnonzero(kept_frames(recording.n_scans, 0.5, seed=0))
    ]
    assert images == want
    assert len(images) < recording.n_scans
    assert len(list(read_scans(tmp_path / "bag", "/scan"))) == recording.n_scans
    with pytest.raises(ConfigError, match=r"frame_drop 1.0: expected a share .* in \[0, 1\)"):
        kept_frames(5, 1.0, seed=0)


def test_without_a_camera_there_are_no_images(recording: Recording, tmp_path: Path) -> None:
    write_recording_bag(recording, tmp_path / "bag")
    with pytest.raises(DataFileError, match="no topic '/camera/image/compressed'"):
        list(read_messages(tmp_path / "bag", IMAGE_TOPIC))


def test_cli_simulate_with_a_camera_writes_bag_and_calibration(tmp_path: Path) -> None:
    result = CliRunner().invoke(
        app,
        ["simulate", "--scenario", "single", "--scans", "3", "--out", str(tmp_path), "--camera"],
    )
    assert result.exit_code == 0, result.output
    calibration = read_calibration(tmp_path / "single_calibration.json")
    want = sim_calibration()
    np.testing.assert_allclose(calibration.camera.matrix, want.camera.matrix)
    np.testing.assert_allclose(
        calibration.extrinsics.rotation, want.extrinsics.rotation, atol=1e-12
    )
    np.testing.assert_allclose(
        calibration.extrinsics.translation, want.extrinsics.translation, atol=1e-12
    )
    assert len(list(read_messages(tmp_path / "single_bag", IMAGE_TOPIC))) == 3


def test_the_labeller_reads_the_bag_as_it_labels_in_process(tmp_path: Path) -> None:
    # The bag route (images, /sim/keypoints, pairing by stamp) gives the labels of the in-process
    # route, scan for scan; the dropped frames are counted as unmatched scans.
    recording = simulate(make_scenario("group", 2, 8), SimConfig())
    calibration = sim_calibration()
    write_recording_bag(recording, tmp_path / "bag", camera=calibration, frame_drop=0.25, seed=3)
    config = Config()
    detector = SyntheticPose(calibration, config.autolabel, 0)
    stats = autolabel_recording(
        tmp_path / "bag", tmp_path / "labels.parquet", calibration, detector, config
    )
    kept = kept_frames(recording.n_scans, 0.25, seed=3)
    assert stats.unmatched_scans == int(np.sum(~kept)) > 0
    assert stats.pairs == int(kept.sum())
    from_bag = read_feature_table(tmp_path / "labels.parquet")
    in_process = autolabel_simulated(recording, config, seed=0)
    keep = np.isin(np.round(in_process.stamp, 6), np.round(recording.stamp[kept], 6))
    np.testing.assert_allclose(from_bag.stamp, in_process.stamp[keep])
    np.testing.assert_array_equal(from_bag.segment_index, in_process.segment_index[keep])
    np.testing.assert_array_equal(from_bag.label, in_process.label[keep])
    assert np.sum(from_bag.label == 1) > 10
