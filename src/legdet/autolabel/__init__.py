"""Auto-labelling: laser segments labelled from a calibrated camera and a pose model."""

from legdet.autolabel.camera import Calibration, Camera, Extrinsics, look_rotation
from legdet.autolabel.keypoints import Frame, KeypointDetector, Keypoints

__all__ = [
    "Calibration",
    "Camera",
    "Extrinsics",
    "Frame",
    "KeypointDetector",
    "Keypoints",
    "look_rotation",
]
