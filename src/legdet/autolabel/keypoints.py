"""Keypoint detectors: an image in, for each person the 17 COCO keypoints out.

Every backend (MediaPipe pose, an ONNX COCO-17 model given as a file, the simulator's synthetic
one) implements :class:`KeypointDetector`. The labelling rule uses the knees (COCO 13, 14) and
ankles (COCO 15, 16).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from legdet.errors import LegdetError

__all__ = [
    "COCO_KEYPOINTS",
    "LEFT_ANKLE",
    "LEFT_KNEE",
    "RIGHT_ANKLE",
    "RIGHT_KNEE",
    "Frame",
    "KeypointDetector",
    "Keypoints",
]

COCO_KEYPOINTS = (
    "nose",
    "left_eye",
    "right_eye",
    "left_ear",
    "right_ear",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
    "left_hip",
    "right_hip",
    "left_knee",
    "right_knee",
    "left_ankle",
    "right_ankle",
)
"""The 17 COCO keypoints, in COCO's order."""

LEFT_KNEE, RIGHT_KNEE, LEFT_ANKLE, RIGHT_ANKLE = 13, 14, 15, 16


@dataclass(frozen=True)
class Keypoints:
    """The people found in one image.

    Attributes:
        xy: Pixel x (column), y (row) of each keypoint, shape (n, 17, 2), finite (a keypoint not
            found has confidence 0 and any finite position).
        confidence: Confidence of each keypoint in [0, 1], shape (n, 17).
        score: Confidence of each person in [0, 1], shape (n,).
    """

    xy: NDArray[np.float64]
    confidence: NDArray[np.float32]
    score: NDArray[np.float32]

    def __post_init__(self) -> None:
        xy = np.array(self.xy, np.float64, copy=True).reshape(-1, 17, 2)
        n = xy.shape[0]
        conf = np.array(self.confidence, np.float32, copy=True).reshape(n, 17)
        score = np.array(self.score, np.float32, copy=True).reshape(n)
        if not np.isfinite(xy).all():
            msg = "keypoints: pixel positions must be finite (give a missing keypoint confidence 0)"
            raise LegdetError(msg)
        for what, values in (("confidence", conf), ("score", score)):
            if values.size and not (
                np.isfinite(values).all() and values.min() >= 0 and values.max() <= 1
            ):
                msg = f"keypoints: {what} must lie in [0, 1], got {values.min()}..{values.max()}"
                raise LegdetError(msg)
        for name, array in (("xy", xy), ("confidence", conf), ("score", score)):
            array.setflags(write=False)
            object.__setattr__(self, name, array)

    @property
    def n(self) -> int:
        """Number of people."""
        return int(self.score.size)

    @classmethod
    def empty(cls) -> Keypoints:
        """Return nobody."""
        return cls(np.zeros((0, 17, 2)), np.zeros((0, 17), np.float32), np.zeros(0, np.float32))

    @classmethod
    def concatenate(cls, parts: list[Keypoints]) -> Keypoints:
        """Join the people of several detections (e.g. of several crops)."""
        if not parts:
            return cls.empty()
        return cls(
            np.concatenate([p.xy for p in parts]),
            np.concatenate([p.confidence for p in parts]),
            np.concatenate([p.score for p in parts]),
        )


def _boxes(value: ArrayLike) -> NDArray[np.int64]:
    boxes = np.array(value, np.int64).reshape(-1, 4)
    boxes.setflags(write=False)
    return boxes


@dataclass(frozen=True)
class Frame:
    """One camera image and what a keypoint detector may use beside it.

    Attributes:
        image: The image, BGR (or grey as 3 equal channels), uint8, shape (height, width, 3).
        stamp: Time the image was taken (s).
        rois: Boxes ``x0, y0, x1, y1`` (px, x1 and y1 exclusive) around the projections of laser
            segments where a person may stand, shape (k, 4): where a one-person backend crops.
        truth: The simulator's true knees and ankles of each person, in the laser frame (m),
            shape (n, 4, 3), in the order left knee, right knee, left ankle, right ankle; None
            for real recordings. Only the synthetic backend reads it.
    """

    image: NDArray[np.uint8]
    stamp: float
    rois: NDArray[np.int64] = field(default_factory=lambda: np.zeros((0, 4), np.int64))
    truth: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        image = np.asarray(self.image)
        if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
            msg = f"frame image must be uint8 of shape (h, w, 3), got {image.dtype} {image.shape}"
            raise LegdetError(msg)
        object.__setattr__(self, "rois", _boxes(self.rois))
        if self.truth is not None:
            truth = np.array(self.truth, np.float64).reshape(-1, 4, 3)
            truth.setflags(write=False)
            object.__setattr__(self, "truth", truth)


class KeypointDetector(Protocol):
    """Anything that finds people's COCO-17 keypoints in a frame."""

    name: str
    """Short name of the backend (``mediapipe``, ``onnx``, ``synthetic``)."""

    def detect(self, frame: Frame) -> Keypoints:
        """Return the people found in the frame (pixel coordinates of the whole image)."""
        ...
