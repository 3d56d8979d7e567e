"""Make a keypoint detector by name: ``mediapipe``, ``onnx`` or ``synthetic``."""

from __future__ import annotations

from pathlib import Path

from legdet.autolabel.keypoints import KeypointDetector
from legdet.autolabel.mediapipe_pose import MediaPipePose
from legdet.autolabel.onnx_pose import OnnxPose
from legdet.autolabel.synthetic import SyntheticPose
from legdet.config import AutolabelConfig
from legdet.errors import ConfigError
from legdet.sensors.camera import Calibration

__all__ = ["KEYPOINT_BACKENDS", "make_keypoint_detector"]

KEYPOINT_BACKENDS = {
    "mediapipe": "MediaPipe pose (BlazePose) on crops around the laser segments; offline",
    "onnx": "a COCO-17 pose model in ONNX format with the YOLO-pose layout (needs a model file)",
    "synthetic": "the simulator's true knees and ankles with noise, misses and false people",
}
"""The keypoint backends by name, with one line each."""


def make_keypoint_detector(
    name: str,
    *,
    calibration: Calibration,
    config: AutolabelConfig,
    model_path: Path | None = None,
    seed: int = 0,
) -> KeypointDetector:
    """Return the keypoint detector of a backend, set up from the config.

    Args:
        name: Backend name, one of :data:`KEYPOINT_BACKENDS`.
        calibration: The camera (used by the synthetic backend).
        config: The auto-labelling settings (each backend reads its own fields).
        model_path: The ONNX model file (``onnx`` only).
        seed: Seed of the synthetic backend's random draws.

    Returns:
        The detector. Close a MediaPipe detector (``close()``) when done with it.

    Raises:
        ConfigError: If the name is unknown, or ``onnx`` is asked for without a model file.
        ModelFileError: If the ONNX model file is missing or not of the expected layout.
        LegdetError: If mediapipe is not installed.
    """
    if name == "mediapipe":
        return MediaPipePose(
            min_detection_confidence=config.mediapipe_min_detection_confidence,
            roi_margin=config.mediapipe_roi_margin,
            min_height_px=config.mediapipe_min_height_px,
        )
    if name == "onnx":
        if model_path is None:
            msg = "keypoint backend 'onnx' needs a pose model file (model_path), none was given"
            raise ConfigError(msg)
        return OnnxPose(
            model_path,
            input_size=config.onnx_input_size,
            score_threshold=config.onnx_score_threshold,
            iou_threshold=config.onnx_iou_threshold,
        )
    if name == "synthetic":
        return SyntheticPose(calibration, config, seed)
    msg = f"no keypoint backend {name!r}; backends: {', '.join(KEYPOINT_BACKENDS)}"
    raise ConfigError(msg)
