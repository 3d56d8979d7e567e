"""MediaPipe pose (BlazePose) as a keypoint detector, run on crops around the laser's people.

MediaPipe's legacy ``solutions.pose`` (``mediapipe==0.10.21``, ``model_complexity=1``, the only
model whose weights ship in the wheel) finds one person per call and misses people smaller than
about 100 px. So, when a frame has rois, the detector runs once on each roi crop (widened by a
margin and upscaled until the roi is ``min_height_px`` tall), maps the landmarks back into the
whole image and merges the people found, dropping the same person found from two overlapping
rois. Without rois it runs once on the whole image.

The 33 BlazePose landmarks map to COCO-17 (:data:`COCO_FROM_BLAZEPOSE`); a keypoint's confidence
is the landmark's visibility clipped to [0, 1], a person's score the mean of its 17 confidences.

MediaPipe talks on stderr at every run: its protobuf bindings print ``AttributeError:
'MessageFactory' object has no attribute 'GetPrototype'`` on import (an API protobuf 5 removed,
which 0.10.21 only uses to register message types; poses come out all the same), and TensorFlow
Lite and absl print start-up notes. While MediaPipe is imported, set up or run, Python's and the
process's stderr are captured (:func:`quiet_stderr`); the lines known to be harmless
(:data:`HARMLESS_STDERR`) are logged at debug level, anything else at warning level, so a real
message is kept. Exceptions are raised as ever.
"""

from __future__ import annotations

import contextlib
import importlib
import io
import logging
import os
import re
import sys
import tempfile
import warnings
from collections.abc import Iterator
from types import ModuleType, TracebackType
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from legdet.autolabel.keypoints import (
    LEFT_ANKLE,
    LEFT_KNEE,
    RIGHT_ANKLE,
    RIGHT_KNEE,
    Frame,
    Keypoints,
)
from legdet.errors import ConfigError, LegdetError

__all__ = [
    "COCO_FROM_BLAZEPOSE",
    "HARMLESS_STDERR",
    "MediaPipePose",
    "merge_people",
    "quiet_stderr",
]

logger = logging.getLogger(__name__)

COCO_FROM_BLAZEPOSE = (0, 2, 5, 7, 8, 11, 12, 13, 14, 15, 16, 23, 24, 25, 26, 27, 28)
"""The BlazePose landmark index of each COCO-17 keypoint, in COCO's order."""

MAX_UPSCALE = 8.0
"""A roi crop is never enlarged more than this (a tiny roi holds no recognisable person)."""

SAME_PERSON_SHIN_FRACTION = 0.5
"""Two people are one when their knees and ankles are on average nearer than this fraction of
their mean knee-to-ankle length (px/px); left and right may be swapped."""

_LEGS = np.array([LEFT_KNEE, RIGHT_KNEE, LEFT_ANKLE, RIGHT_ANKLE])
_LEGS_SWAPPED = np.array([RIGHT_KNEE, LEFT_KNEE, RIGHT_ANKLE, LEFT_ANKLE])


HARMLESS_STDERR = re.compile(
    r"'MessageFactory' object has no attribute 'GetPrototype'"
    r"|Created TensorFlow Lite XNNPACK delegate"
    r"|All log messages before absl::InitializeLog\(\) is called"
    r"|inference_feedback_manager\.cc.*Feedback manager requires a model with a single signature"
    r"|landmark_projection_calculator\.cc.*Using NORM_RECT without IMAGE_DIMENSIONS"
    r"|gl_context\.cc|GL version"
)
"""Lines MediaPipe, TensorFlow Lite and absl print on stderr that say nothing wrong."""


@contextlib.contextmanager
def quiet_stderr() -> Iterator[None]:
    """Capture Python's and the process's stderr; log harmless lines at debug, others at warning.

    Yields:
        Nothing; the block's stderr output is logged when it ends (also when it raises).
    """
    sys.stderr.flush()
    saved_fd = os.dup(2)
    python_err = io.StringIO()
    with tempfile.TemporaryFile(mode="w+b") as native:
        os.dup2(native.fileno(), 2)
        try:
            with contextlib.redirect_stderr(python_err):
                yield
        finally:
            os.dup2(saved_fd, 2)
            os.close(saved_fd)
            native.seek(0)
            text = python_err.getvalue() + native.read().decode("utf-8", errors="replace")
            for line in text.splitlines():
                if line.strip():
                    level = logging.DEBUG if HARMLESS_STDERR.search(line) else logging.WARNING
                    logger.log(level, "mediapipe: %s", line.strip())


def _load_pose_module() -> ModuleType:
    try:
        with quiet_stderr():
            return importlib.import_module("mediapipe.python.solutions.pose")
    except ImportError as err:
        msg = (
            "the MediaPipe pose backend needs mediapipe==0.10.21, which cannot be imported "
            f"({err}): run make install"
        )
        raise LegdetError(msg) from err


class MediaPipePose:
    """MediaPipe pose (BlazePose full model) on roi crops, as a :class:`KeypointDetector`.

    One MediaPipe ``Pose`` object is made per detector and reused; release it with
    :meth:`close` or use the detector as a context manager.

    Args:
        min_detection_confidence: Least person detection confidence, in [0, 1].
        roi_margin: Each side of a roi is widened by this fraction of the roi's height.
        min_height_px: A roi crop is upscaled (at most :data:`MAX_UPSCALE` times) until the roi
            is at least this tall (px).

    Raises:
        ConfigError: If a setting is out of range.
        LegdetError: If mediapipe is not installed.
    """

    name = "mediapipe"

    def __init__(
        self,
        *,
        min_detection_confidence: float = 0.5,
        roi_margin: float = 0.1,
        min_height_px: int = 256,
    ) -> None:
        if not 0.0 <= min_detection_confidence <= 1.0:
            msg = f"min_detection_confidence must lie in [0, 1], got {min_detection_confidence}"
            raise ConfigError(msg)
        if roi_margin < 0.0:
            msg = f"roi_margin must be >= 0, got {roi_margin}"
            raise ConfigError(msg)
        if min_height_px < 1:
            msg = f"min_height_px must be >= 1, got {min_height_px}"
            raise ConfigError(msg)
        self.min_detection_confidence = min_detection_confidence
        self.roi_margin = roi_margin
        self.min_height_px = min_height_px
        module = _load_pose_module()
        with warnings.catch_warnings(), quiet_stderr():
            # Its graph set-up calls a protobuf API that protobuf 6 deprecates: not ours to fix.
            warnings.filterwarnings("ignore", category=DeprecationWarning, module="mediapipe")
            self._pose: Any = module.Pose(
                static_image_mode=True,
                model_complexity=1,
                min_detection_confidence=min_detection_confidence,
            )

    def close(self) -> None:
        """Release MediaPipe's graph (the detector cannot be used afterwards)."""
        if self._pose is not None:
            self._pose.close()
            self._pose = None

    def __enter__(self) -> MediaPipePose:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close()

    def detect(self, frame: Frame) -> Keypoints:
        """Return the people found in the frame's rois, or in the whole image without rois.

        Args:
            frame: The image (BGR) and its rois.

        Returns:
            The people, in pixels of the whole image, duplicates from overlapping rois merged.

        Raises:
            LegdetError: If the detector was closed.
        """
        if self._pose is None:
            msg = "MediaPipe pose detector used after close()"
            raise LegdetError(msg)
        rgb = np.asarray(cv2.cvtColor(frame.image, cv2.COLOR_BGR2RGB), np.uint8)
        height, width = rgb.shape[:2]
        if frame.rois.shape[0] == 0:
            windows = [(0, 0, width, height, 1.0)]
        else:
            windows = [w for roi in frame.rois if (w := self._window(roi, width, height))]
        people = [p for w in windows if (p := self._run(rgb, *w)) is not None]
        return merge_people(people)

    def _window(
        self, roi: NDArray[np.int64], width: int, height: int
    ) -> tuple[int, int, int, int, float] | None:
        """Return the crop x0, y0, x1, y1 and the upscale of a roi, or None if it is empty."""
        x0, y0 = max(int(roi[0]), 0), max(int(roi[1]), 0)
        x1, y1 = min(int(roi[2]), width), min(int(roi[3]), height)
        if x1 - x0 < 2 or y1 - y0 < 2:
            return None
        margin = round(self.roi_margin * (y1 - y0))
        scale = float(np.clip(self.min_height_px / (y1 - y0), 1.0, MAX_UPSCALE))
        return (
            max(x0 - margin, 0),
            max(y0 - margin, 0),
            min(x1 + margin, width),
            min(y1 + margin, height),
            scale,
        )

    def _run(
        self, rgb: NDArray[np.uint8], x0: int, y0: int, x1: int, y1: int, scale: float
    ) -> Keypoints | None:
        """Run MediaPipe on one crop; return its person in whole-image pixels, or None."""
        crop = np.ascontiguousarray(rgb[y0:y1, x0:x1])
        if scale > 1.0:
            crop = np.asarray(
                cv2.resize(crop, None, fx=scale, fy=scale, interpolation=cv2.INTER_CUBIC), np.uint8
            )
        with quiet_stderr():
            result = self._pose.process(crop)
        if result.pose_landmarks is None:
            return None
        landmarks = result.pose_landmarks.landmark
        chosen = [landmarks[i] for i in COCO_FROM_BLAZEPOSE]
        # Normalised coordinates are relative to the crop, whatever its upscale.
        xy = np.array([[x0 + lm.x * (x1 - x0), y0 + lm.y * (y1 - y0)] for lm in chosen])
        confidence = np.clip(np.array([lm.visibility for lm in chosen], np.float32), 0.0, 1.0)
        logger.debug("MediaPipe found a person in crop %s", (x0, y0, x1, y1))
        return Keypoints(xy[None], confidence[None], np.array([confidence.mean()], np.float32))


def merge_people(people: list[Keypoints]) -> Keypoints:
    """Join people found in several crops, keeping one of each person found more than once.

    Two people are the same when their knees and ankles lie on average nearer than
    :data:`SAME_PERSON_SHIN_FRACTION` of their mean knee-to-ankle length (left and right may be
    swapped); of the same person the one with the higher score is kept.

    Args:
        people: Detections, each of any number of people.

    Returns:
        The distinct people, in the order first found.
    """
    joined = Keypoints.concatenate(people)
    kept: list[int] = []
    for i in range(joined.n):
        same = next((k for k, j in enumerate(kept) if _is_same(joined.xy[i], joined.xy[j])), None)
        if same is None:
            kept.append(i)
        elif joined.score[i] > joined.score[kept[same]]:
            kept[same] = i
    index = np.array(kept, np.int64)
    return Keypoints(joined.xy[index], joined.confidence[index], joined.score[index])


def _is_same(a: NDArray[np.float64], b: NDArray[np.float64]) -> bool:
    """Whether two people's keypoints (17, 2) are the same person's, judged by the legs."""
    shin = np.mean(
        [
            np.linalg.norm(p[[LEFT_KNEE, RIGHT_KNEE]] - p[[LEFT_ANKLE, RIGHT_ANKLE]], axis=1)
            for p in (a, b)
        ]
    )
    apart = min(
        float(np.linalg.norm(a[_LEGS] - b[order], axis=1).mean())
        for order in (_LEGS, _LEGS_SWAPPED)
    )
    return apart < max(SAME_PERSON_SHIN_FRACTION * float(shin), 2.0)
