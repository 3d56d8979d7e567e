from __future__ import annotations

import inspect
from pathlib import Path

import numpy as np
import onnx
import pytest
from onnx import TensorProto, helper, numpy_helper

from legdet.autolabel.backends import KEYPOINT_BACKENDS, make_keypoint_detector
from legdet.autolabel.mediapipe_pose import MediaPipePose
from legdet.autolabel.onnx_pose import N_OUTPUT_ROWS, OnnxPose
from legdet.autolabel.synthetic import SyntheticPose
from legdet.config import AutolabelConfig
from legdet.errors import ConfigError, LegdetError, ModelFileError
from legdet.sensors.camera import Calibration, Camera, Extrinsics, look_rotation

CALIBRATION = Calibration(
    Camera.from_fov(640, 480, 60.0), Extrinsics.from_mount([0.0, 0.0, 0.5], look_rotation())
)
CONFIG = AutolabelConfig(
    mediapipe_min_detection_confidence=0.3,
    mediapipe_roi_margin=0.2,
    mediapipe_min_height_px=200,
    onnx_input_size=320,
    onnx_score_threshold=0.4,
    onnx_iou_threshold=0.6,
)


def _onnx_model(path: Path) -> Path:
    rows = numpy_helper.from_array(np.zeros((1, N_OUTPUT_ROWS, 3), np.float32))
    graph = helper.make_graph(
        [helper.make_node("Constant", [], ["output0"], value=rows)],
        "constant_pose",
        [helper.make_tensor_value_info("images", TensorProto.FLOAT, [1, 3, "s", "s"])],
        [helper.make_tensor_value_info("output0", TensorProto.FLOAT, [1, N_OUTPUT_ROWS, 3])],
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    onnx.save(model, path)
    return path


def test_names() -> None:
    assert set(KEYPOINT_BACKENDS) == {"mediapipe", "onnx", "synthetic"}


def test_synthetic() -> None:
    detector = make_keypoint_detector("synthetic", calibration=CALIBRATION, config=CONFIG, seed=5)
    assert isinstance(detector, SyntheticPose)
    assert detector.name == "synthetic"
    assert (detector.seed, detector.config, detector.calibration) == (5, CONFIG, CALIBRATION)


def test_onnx_takes_its_settings_from_the_config(tmp_path: Path) -> None:
    path = _onnx_model(tmp_path / "pose.onnx")
    detector = make_keypoint_detector(
        "onnx", calibration=CALIBRATION, config=CONFIG, model_path=path
    )
    assert isinstance(detector, OnnxPose)
    assert (detector.input_size, detector.score_threshold, detector.iou_threshold) == (
        320,
        0.4,
        0.6,
    )


def test_onnx_needs_a_model_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="'onnx' needs a pose model file"):
        make_keypoint_detector("onnx", calibration=CALIBRATION, config=CONFIG)
    with pytest.raises(ModelFileError, match=r"absent\.onnx: no such ONNX pose model file"):
        make_keypoint_detector(
            "onnx", calibration=CALIBRATION, config=CONFIG, model_path=tmp_path / "absent.onnx"
        )


def test_mediapipe_takes_its_settings_from_the_config() -> None:
    try:
        detector = make_keypoint_detector("mediapipe", calibration=CALIBRATION, config=CONFIG)
    except LegdetError as err:
        pytest.skip(f"MediaPipe pose is not available: {err}")
    assert isinstance(detector, MediaPipePose)
    with detector:
        assert (
            detector.min_detection_confidence,
            detector.roi_margin,
            detector.min_height_px,
        ) == (0.3, 0.2, 200)


def test_unknown_name_lists_the_backends() -> None:
    with pytest.raises(
        ConfigError, match="no keypoint backend 'yolo'; backends: mediapipe, onnx, synthetic"
    ):
        make_keypoint_detector("yolo", calibration=CALIBRATION, config=CONFIG)


@pytest.mark.parametrize(
    ("backend", "argument", "field"),
    [
        (MediaPipePose, "min_detection_confidence", "mediapipe_min_detection_confidence"),
        (MediaPipePose, "roi_margin", "mediapipe_roi_margin"),
        (MediaPipePose, "min_height_px", "mediapipe_min_height_px"),
        (OnnxPose, "input_size", "onnx_input_size"),
        (OnnxPose, "score_threshold", "onnx_score_threshold"),
        (OnnxPose, "iou_threshold", "onnx_iou_threshold"),
    ],
)
def test_constructor_defaults_are_the_config_defaults(
    backend: type, argument: str, field: str
) -> None:
    default = inspect.signature(backend).parameters[argument].default
    assert default == getattr(AutolabelConfig(), field)
