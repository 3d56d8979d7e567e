"""Auto-labelling: laser segments labelled from a calibrated camera and a pose model.

Light names only; the keypoint backends (MediaPipe, ONNX, synthetic) are made by
:func:`legdet.autolabel.backends.make_keypoint_detector`, which imports their engines.
"""

from legdet.autolabel.calibfile import read_calibration, write_calibration
from legdet.autolabel.keypoints import Frame, KeypointDetector, Keypoints

__all__ = ["Frame", "KeypointDetector", "Keypoints", "read_calibration", "write_calibration"]
