"""Auto-labelling: laser segments labelled from a calibrated camera and a pose model."""

from legdet.autolabel.backends import KEYPOINT_BACKENDS, make_keypoint_detector
from legdet.autolabel.calibfile import read_calibration, write_calibration
from legdet.autolabel.camera import Calibration, Camera, Extrinsics, look_angles, look_rotation
from legdet.autolabel.keypoints import Frame, KeypointDetector, Keypoints
from legdet.autolabel.mediapipe_pose import MediaPipePose
from legdet.autolabel.onnx_pose import OnnxPose
from legdet.autolabel.synthetic import SyntheticPose

__all__ = [
    "KEYPOINT_BACKENDS",
    "Calibration",
    "Camera",
    "Extrinsics",
    "Frame",
    "KeypointDetector",
    "Keypoints",
    "MediaPipePose",
    "OnnxPose",
    "SyntheticPose",
    "look_angles",
    "look_rotation",
    "make_keypoint_detector",
    "read_calibration",
    "write_calibration",
]
