"""Any COCO-17 pose model in ONNX format with the YOLO-pose layout, as a keypoint detector.

The model file is the user's (for example YOLO11n-pose exported by Ultralytics; see
docs/keypoints.md). Its layout:

- one input, float32 ``[1, 3, S, S]``: the image letterboxed into an S x S square (scaled to fit,
  centred, padded with grey 114), RGB, divided by 255;
- first output, float32 ``[1, 56, N]``: N candidate people, each ``cx, cy, w, h, score`` (box in
  input pixels, score in [0, 1]) followed by 17 x ``(x, y, confidence)`` in COCO order (input
  pixels, confidence already in [0, 1]).

Candidates scoring below ``score_threshold`` are dropped, overlapping boxes are reduced with
OpenCV's non-maximum suppression, and the letterbox is undone so that keypoints are in pixels of
the original image. A model of static input size S uses S; one of dynamic size uses
``input_size``.
"""

from __future__ import annotations

import logging
from pathlib import Path

import cv2
import numpy as np
import onnxruntime as ort
from numpy.typing import NDArray

from legdet.autolabel.keypoints import Frame, Keypoints
from legdet.errors import ConfigError, ModelFileError

__all__ = ["N_OUTPUT_ROWS", "PAD_VALUE", "OnnxPose", "letterbox"]

logger = logging.getLogger(__name__)

N_OUTPUT_ROWS = 5 + 17 * 3
"""Rows of the output per candidate: box (4), score (1), 17 keypoints x (x, y, confidence)."""

PAD_VALUE = 114
"""Grey level of the letterbox padding (YOLO's)."""


def letterbox(image: NDArray[np.uint8], size: int) -> tuple[NDArray[np.uint8], float, int, int]:
    """Fit an image into a size x size square: scale it, centre it, pad with grey.

    Args:
        image: The image, shape (h, w, 3).
        size: Side of the square (px).

    Returns:
        The square image (size, size, 3), the scale applied, and the left and top padding (px):
        an input pixel ``(x, y)`` is ``((x - left) / scale, (y - top) / scale)`` in the image.
    """
    height, width = image.shape[:2]
    scale = min(size / height, size / width)
    new_w, new_h = max(round(width * scale), 1), max(round(height * scale), 1)
    left, top = (size - new_w) // 2, (size - new_h) // 2
    resized = cv2.resize(image, (new_w, new_h), interpolation=cv2.INTER_LINEAR)
    square = np.full((size, size, 3), PAD_VALUE, np.uint8)
    square[top : top + new_h, left : left + new_w] = resized
    return square, scale, left, top


def _is_dim(value: object, expected: int) -> bool:
    """Whether an ONNX dimension is ``expected`` or dynamic (a name or None)."""
    return not isinstance(value, int) or value == expected


class OnnxPose:
    """A COCO-17 pose model in ONNX format (YOLO-pose output layout), as a KeypointDetector.

    Args:
        path: The ``.onnx`` file.
        input_size: Side of the square input for a model of dynamic input size (px).
        score_threshold: Least person score kept, in [0, 1].
        iou_threshold: Boxes overlapping more than this (intersection over union) are one person.

    Raises:
        ModelFileError: If the file is missing, not an ONNX model, or its input or output is
            not of the YOLO-pose layout.
        ConfigError: If a setting is out of range.
    """

    name = "onnx"

    def __init__(
        self,
        path: Path,
        *,
        input_size: int = 640,
        score_threshold: float = 0.25,
        iou_threshold: float = 0.45,
    ) -> None:
        if input_size < 1:
            msg = f"input_size must be a positive number of pixels, got {input_size}"
            raise ConfigError(msg)
        if not 0.0 <= score_threshold <= 1.0 or not 0.0 < iou_threshold <= 1.0:
            msg = (
                f"score_threshold must lie in [0, 1] and iou_threshold in (0, 1], got "
                f"{score_threshold} and {iou_threshold}"
            )
            raise ConfigError(msg)
        self.path = Path(path)
        self.score_threshold = score_threshold
        self.iou_threshold = iou_threshold
        if not self.path.is_file():
            msg = f"{self.path}: no such ONNX pose model file"
            raise ModelFileError(msg)
        options = ort.SessionOptions()
        options.log_severity_level = 3
        try:
            self._session = ort.InferenceSession(
                str(self.path), options, providers=["CPUExecutionProvider"]
            )
        except Exception as err:
            msg = f"{self.path}: onnxruntime cannot load the pose model: {err}"
            raise ModelFileError(msg) from err
        self.input_size = self._check_layout(input_size)
        self._input_name: str = self._session.get_inputs()[0].name

    def _check_layout(self, input_size: int) -> int:
        """Check the model's input and output shapes; return the input side to use."""
        inputs = [(i.name, i.type, list(i.shape)) for i in self._session.get_inputs()]
        outputs = [(o.name, o.type, list(o.shape)) for o in self._session.get_outputs()]
        expected = (
            f"expected one float input [1, 3, S, S] and a float output [1, {N_OUTPUT_ROWS}, N] "
            "(YOLO-pose layout, see docs/keypoints.md)"
        )
        shape = inputs[0][2] if len(inputs) == 1 else []
        if (
            len(inputs) != 1
            or inputs[0][1] != "tensor(float)"
            or len(shape) != 4
            or not (_is_dim(shape[0], 1) and _is_dim(shape[1], 3))
            or (isinstance(shape[2], int) != isinstance(shape[3], int))
            or (isinstance(shape[2], int) and shape[2] != shape[3])
        ):
            msg = f"{self.path}: the model's inputs are {inputs}; {expected}"
            raise ModelFileError(msg)
        out = outputs[0][2] if outputs else []
        if (
            not outputs
            or outputs[0][1] != "tensor(float)"
            or len(out) != 3
            or not (_is_dim(out[0], 1) and _is_dim(out[1], N_OUTPUT_ROWS))
        ):
            msg = f"{self.path}: the model's outputs are {outputs}; {expected}"
            raise ModelFileError(msg)
        if isinstance(shape[2], int):
            if shape[2] != input_size:
                logger.info(
                    "%s: static input size %d used instead of %d", self.path, shape[2], input_size
                )
            return shape[2]
        return input_size

    def detect(self, frame: Frame) -> Keypoints:
        """Return the people the model finds in the whole image (rois are not used).

        Args:
            frame: The image (BGR).

        Returns:
            The people, in pixels of the original image.

        Raises:
            ModelFileError: If the model's output at run time is not ``[1, 56, N]``.
        """
        square, scale, left, top = letterbox(frame.image, self.input_size)
        blob = cv2.cvtColor(square, cv2.COLOR_BGR2RGB).transpose(2, 0, 1)[None]
        blob = np.ascontiguousarray(blob, np.float32) / np.float32(255.0)
        output = np.asarray(self._session.run(None, {self._input_name: blob})[0])
        if output.ndim != 3 or output.shape[:2] != (1, N_OUTPUT_ROWS):
            msg = (
                f"{self.path}: the model's output has shape {list(output.shape)}; "
                f"expected [1, {N_OUTPUT_ROWS}, N]"
            )
            raise ModelFileError(msg)
        rows = output[0].T.astype(np.float64)
        rows = rows[np.isfinite(rows).all(axis=1) & (rows[:, 4] >= self.score_threshold)]
        if rows.shape[0] == 0:
            return Keypoints.empty()
        boxes = np.column_stack([rows[:, :2] - rows[:, 2:4] / 2.0, rows[:, 2:4]])
        kept = cv2.dnn.NMSBoxes(
            boxes.tolist(), rows[:, 4].tolist(), self.score_threshold, self.iou_threshold
        )
        rows = rows[np.asarray(kept, np.int64).reshape(-1)]
        points = rows[:, 5:].reshape(-1, 17, 3)
        xy = (points[:, :, :2] - np.array([left, top], np.float64)) / scale
        return Keypoints(xy, np.clip(points[:, :, 2], 0.0, 1.0), np.clip(rows[:, 4], 0.0, 1.0))
