"""The Fig. 4-like overlay: projected segments coloured by label, keypoints and assignments."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from legdet.autolabel.keypoints import Frame, Keypoints
from legdet.autolabel.rule import label_scan
from legdet.autolabel.run import LabelledFrame
from legdet.config import Config, SimConfig
from legdet.errors import DataFileError
from legdet.pipeline import extract_features
from legdet.plot.overlay import LABEL_COLOURS, overlay_image, write_overlay
from legdet.sim.camera import image_stamp, render_image, sim_calibration, truth_keypoints
from legdet.sim.scenarios import make_scenario
from legdet.sim.simulate import simulate

CAL = sim_calibration()
CONFIG = Config()


def people_from_truth(truth: np.ndarray) -> Keypoints:
    """Exact keypoints of the simulated people (knees and ankles only)."""
    uv, ok = CAL.project(truth.reshape(-1, 3))
    n = truth.shape[0]
    xy = np.zeros((n, 17, 2))
    conf = np.zeros((n, 17), np.float32)
    xy[:, 13:17] = uv.reshape(n, 4, 2)
    conf[:, 13:17] = np.where(ok.reshape(n, 4), 0.9, 0.0)
    return Keypoints(xy, conf, np.full(n, 0.9, np.float32))


@pytest.fixture(scope="module")
def item() -> LabelledFrame:
    recording = simulate(make_scenario("group", 3, 4), SimConfig())
    for k, scan in enumerate(recording.scans()):
        segments, _ = extract_features([scan], CONFIG, source="sim", recording="group")
        keypoints = people_from_truth(truth_keypoints(recording, k))
        labels = label_scan(segments, keypoints, CAL, CONFIG.autolabel)
        if (labels.label == 1).any() and (labels.label == 0).any():
            frame = Frame(render_image(recording, k, CAL), image_stamp(recording, k))
            return LabelledFrame(k, scan, frame, segments, keypoints, labels)
    pytest.fail("no scan of the scene shows a leg and a negative")


def colour_count(image: np.ndarray, bgr: tuple[int, int, int]) -> int:
    return int(np.all(image == np.array(bgr, np.uint8), axis=2).sum())


def test_the_overlay_draws_labels_keypoints_and_assignments(item: LabelledFrame) -> None:
    image = overlay_image(item, CAL, CONFIG.autolabel)
    assert image.shape == item.frame.image.shape
    assert image.dtype == np.uint8
    assert colour_count(image, LABEL_COLOURS[1]) > 0  # leg rings
    assert colour_count(image, (60, 220, 60)) > 0  # assignment lines
    assert colour_count(image, (255, 0, 255)) > 0  # ankles
    assert not np.array_equal(image, item.frame.image)
    assert colour_count(item.frame.image, LABEL_COLOURS[1]) == 0  # the frame is left as it was


def test_write_overlay_writes_a_png_atomically(item: LabelledFrame, tmp_path: Path) -> None:
    path = write_overlay(item, CAL, CONFIG.autolabel, tmp_path / "sub" / "overlay.png")
    read = cv2.imread(str(path))
    assert read is not None
    np.testing.assert_array_equal(read, overlay_image(item, CAL, CONFIG.autolabel))
    assert [p.name for p in path.parent.iterdir()] == ["overlay.png"]


def test_an_unwritable_place_is_reported(item: LabelledFrame, tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(DataFileError, match="cannot create directory"):
        write_overlay(item, CAL, CONFIG.autolabel, blocker / "overlay.png")
