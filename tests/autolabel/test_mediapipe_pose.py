from __future__ import annotations

import logging
import os
import sys
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np
import pytest
from numpy.typing import NDArray

from legdet.autolabel.keypoints import (
    LEFT_ANKLE,
    LEFT_KNEE,
    RIGHT_ANKLE,
    RIGHT_KNEE,
    Frame,
    Keypoints,
)
from legdet.autolabel.mediapipe_pose import MediaPipePose, merge_people, quiet_stderr
from legdet.errors import ConfigError, LegdetError

IMAGES = Path(__file__).resolve().parents[3] / "shared" / "data" / "images"
LEGS = [LEFT_KNEE, RIGHT_KNEE, LEFT_ANKLE, RIGHT_ANKLE]

# Pedestrians of vtest.avi frame 100, about 80 px tall, found by looking at the frame: boxes
# x0, y0, x1, y1 (px) around a woman in black, a man in jeans beside her, a man on the right.
VTEST_PEOPLE = np.array([[348, 198, 383, 276], [375, 178, 412, 258], [590, 152, 618, 234]])
# Two people walking side by side; both boxes hold the left one best.
VTEST_PAIR = np.array([[493, 148, 545, 222], [493, 148, 520, 222]])


@pytest.fixture(scope="module")
def detector() -> Iterator[MediaPipePose]:
    try:
        pose = MediaPipePose()
    except LegdetError as err:
        pytest.skip(f"MediaPipe pose is not available: {err}")
    with pose:
        yield pose


def _image(name: str) -> NDArray[np.uint8]:
    path = IMAGES / name
    if not path.is_file():
        pytest.skip(f"test image {path} is absent (shared data not available)")
    if not name.endswith(".avi"):
        return np.asarray(cv2.imread(str(path), cv2.IMREAD_COLOR), np.uint8)
    capture = cv2.VideoCapture(str(path))
    frames = [capture.read() for _ in range(101)]  # up to frame 100
    capture.release()
    ok, image = frames[-1]
    assert ok
    return np.asarray(image, np.uint8)


def test_basketball_player_without_rois(detector: MediaPipePose) -> None:
    found = detector.detect(Frame(_image("basketball1.png"), 0.0))
    assert found.n == 1
    expected = [(117, 370), (72, 372), (122, 439), (66, 449)]  # shared/data/README.md
    np.testing.assert_allclose(found.xy[0, LEGS], expected, atol=15.0)
    assert (found.confidence[0, LEGS] > 0.8).all()
    assert 0.0 < found.score[0] <= 1.0


def test_small_people_through_rois(detector: MediaPipePose) -> None:
    found = detector.detect(Frame(_image("vtest.avi"), 10.0, rois=VTEST_PEOPLE))
    assert found.n == len(VTEST_PEOPLE)
    for x0, y0, x1, y1 in VTEST_PEOPLE:
        legs = found.xy[:, LEGS]
        inside = (
            (legs[..., 0] >= x0) & (legs[..., 0] < x1) & (legs[..., 1] >= y0) & (legs[..., 1] < y1)
        ).all(axis=1)
        assert inside.sum() == 1, f"box {(x0, y0, x1, y1)}"
        person = legs[np.argmax(inside)]
        knees, ankles = person[:2], person[2:]
        assert (knees[:, 1] < ankles[:, 1]).all()  # knees above ankles
        # In the lower half of the box: a person's knees are below their hips.
        assert (knees[:, 1] > (y0 + y1) / 2).all()
        assert (found.confidence[np.argmax(inside), LEGS] > 0.5).all()


def test_one_person_found_from_two_rois_is_kept_once(detector: MediaPipePose) -> None:
    found = detector.detect(Frame(_image("vtest.avi"), 10.0, rois=VTEST_PAIR))
    assert found.n == 1


def test_the_full_frame_misses_small_people(detector: MediaPipePose) -> None:
    # Why rois exist: 80 px pedestrians are not found in the 768x576 frame itself.
    assert detector.detect(Frame(_image("vtest.avi"), 10.0)).n == 0


def test_empty_rois_and_nobody(detector: MediaPipePose) -> None:
    blank = np.full((120, 160, 3), 128, np.uint8)
    outside = np.array([[500, 500, 600, 600], [10, 10, 11, 50]])  # off the image; too thin
    assert detector.detect(Frame(blank, 0.0, rois=outside)).n == 0
    assert detector.detect(Frame(blank, 0.0)).n == 0


def _person(x: float, score: float) -> Keypoints:
    xy = np.zeros((1, 17, 2))
    xy[0, LEGS] = [(x + 10, 100), (x - 10, 100), (x + 10, 140), (x - 10, 140)]
    return Keypoints(xy, np.full((1, 17), 0.5), np.array([score]))


def test_merge_keeps_the_best_of_each_person() -> None:
    swapped = _person(52.0, 0.9)
    swapped_xy = swapped.xy.copy()
    swapped_xy[0, LEGS] = swapped.xy[0, [RIGHT_KNEE, LEFT_KNEE, RIGHT_ANKLE, LEFT_ANKLE]]
    swapped = Keypoints(swapped_xy, swapped.confidence, swapped.score)
    # 50 and 52 (left and right swapped) are one person; 85 is another (35 px apart, shin 40 px).
    merged = merge_people([_person(50.0, 0.6), swapped, _person(85.0, 0.7), Keypoints.empty()])
    assert merged.n == 2
    np.testing.assert_allclose(merged.score, [0.9, 0.7])
    np.testing.assert_array_equal(merged.xy[0], swapped.xy[0])
    assert merge_people([]).n == 0


def test_missing_mediapipe_is_explained(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "mediapipe.python.solutions.pose", None)
    with pytest.raises(LegdetError, match=r"mediapipe==0\.10\.21.*run make install"):
        MediaPipePose()


def test_settings_are_checked() -> None:
    with pytest.raises(ConfigError, match="min_detection_confidence"):
        MediaPipePose(min_detection_confidence=1.5)
    with pytest.raises(ConfigError, match="roi_margin"):
        MediaPipePose(roi_margin=-0.1)


def test_closed_detector_is_refused() -> None:
    try:
        pose = MediaPipePose()
    except LegdetError as err:
        pytest.skip(f"MediaPipe pose is not available: {err}")
    pose.close()
    pose.close()  # twice is harmless
    with pytest.raises(LegdetError, match="after close"):
        pose.detect(Frame(np.zeros((8, 8, 3), np.uint8), 0.0))


def test_harmless_mediapipe_chatter_is_silenced_and_the_rest_kept(
    capfd: pytest.CaptureFixture[str], caplog: pytest.LogCaptureFixture
) -> None:
    caplog.set_level(logging.DEBUG, logger="legdet.autolabel.mediapipe_pose")

    def chatter() -> None:
        with quiet_stderr():
            harmless = "AttributeError: 'MessageFactory' object has no attribute 'GetPrototype'"
            print(harmless, file=sys.stderr)
            os.write(2, b"INFO: Created TensorFlow Lite XNNPACK delegate for CPU.\n")
            os.write(2, b"E0000 something went wrong in the graph\n")
            msg = "a real error"
            raise RuntimeError(msg)

    with pytest.raises(RuntimeError, match="a real error"):
        chatter()
    out, err = capfd.readouterr()
    assert (out, err) == ("", "")
    levels = {r.getMessage(): r.levelno for r in caplog.records}
    assert levels["mediapipe: E0000 something went wrong in the graph"] == logging.WARNING
    assert (
        levels["mediapipe: AttributeError: 'MessageFactory' object has no attribute 'GetPrototype'"]
        == logging.DEBUG
    )
    assert (
        levels["mediapipe: INFO: Created TensorFlow Lite XNNPACK delegate for CPU."]
        == logging.DEBUG
    )
