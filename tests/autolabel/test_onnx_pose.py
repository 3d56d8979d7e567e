from __future__ import annotations

from pathlib import Path

import numpy as np
import onnx
import pytest
from numpy.typing import NDArray
from onnx import TensorProto, helper, numpy_helper

from legdet.autolabel.keypoints import LEFT_ANKLE, Frame
from legdet.autolabel.onnx_pose import N_OUTPUT_ROWS, PAD_VALUE, OnnxPose, letterbox
from legdet.errors import ConfigError, ModelFileError

WIDTH, HEIGHT = 400, 300  # not square: letterboxed into 640 x 640 at scale 1.6, top pad 80
SCALE, LEFT, TOP = 1.6, 0, 80


def _model(
    path: Path,
    output: NDArray[np.float32],
    *,
    input_shape: list[int | str] | None = None,
    output_shape: list[int | str] | None = None,
) -> Path:
    """Write a model that ignores its image and outputs a constant tensor."""
    graph = helper.make_graph(
        [helper.make_node("Constant", [], ["output0"], value=numpy_helper.from_array(output))],
        "constant_pose",
        [
            helper.make_tensor_value_info(
                "images", TensorProto.FLOAT, input_shape or [1, 3, 640, 640]
            )
        ],
        [
            helper.make_tensor_value_info(
                "output0", TensorProto.FLOAT, output_shape or list(output.shape)
            )
        ],
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    onnx.checker.check_model(model)
    onnx.save(model, path)
    return path


def _people() -> tuple[NDArray[np.float64], NDArray[np.float32]]:
    """Two people's keypoints in original-image pixels (2, 17, 2), confidences (2, 17)."""
    rng = np.random.default_rng(3)
    xy = np.stack(
        [
            rng.uniform([40, 30], [160, 280], size=(17, 2)),
            rng.uniform([240, 30], [380, 280], size=(17, 2)),
        ]
    )
    conf = rng.uniform(0.05, 1.0, size=(2, 17)).astype(np.float32)
    return xy, conf


def _output(
    xy: NDArray[np.float64], conf: NDArray[np.float32], scores: list[float]
) -> NDArray[np.float32]:
    """Rows [1, 56, N] in letterboxed input pixels for people given in image pixels."""
    columns = []
    for person_xy, person_conf, score in zip(xy, conf, scores, strict=True):
        xy_in = person_xy * SCALE + [LEFT, TOP]
        lo, hi = xy_in.min(axis=0), xy_in.max(axis=0)
        box = [*((lo + hi) / 2), *(hi - lo)]
        points = np.column_stack([xy_in, person_conf]).reshape(-1)
        columns.append(np.concatenate([box, [score], points]))
    return np.array(columns, np.float32).T[None]


@pytest.fixture
def image() -> NDArray[np.uint8]:
    return np.full((HEIGHT, WIDTH, 3), 50, np.uint8)


def test_letterbox_scales_centres_and_pads(image: NDArray[np.uint8]) -> None:
    square, scale, left, top = letterbox(image, 640)
    assert square.shape == (640, 640, 3)
    assert (scale, left, top) == (SCALE, LEFT, TOP)
    assert (square[:TOP] == PAD_VALUE).all()
    assert (square[TOP + 480 :] == PAD_VALUE).all()
    assert (square[TOP : TOP + 480] == 50).all()


def test_returns_the_people_in_original_pixels(tmp_path: Path, image: NDArray[np.uint8]) -> None:
    xy, conf = _people()
    # Person 0, person 1, a weaker copy of person 0 (suppressed), and a candidate under the
    # score threshold.
    rows = _output(
        np.concatenate([xy, xy[:1], xy[1:]]), np.concatenate([conf, conf]), [0.9, 0.8, 0.6, 0.1]
    )
    detector = OnnxPose(_model(tmp_path / "pose.onnx", rows))
    assert detector.name == "onnx"
    assert detector.input_size == 640
    found = detector.detect(Frame(image, 0.0))
    assert found.n == 2
    order = np.argsort(-found.score)
    np.testing.assert_allclose(found.score[order], [0.9, 0.8], atol=1e-6)
    np.testing.assert_allclose(found.xy[order], xy, atol=1e-3)
    np.testing.assert_allclose(found.confidence[order], conf, atol=1e-6)


def test_static_input_size_wins(tmp_path: Path) -> None:
    rows = np.zeros((1, N_OUTPUT_ROWS, 4), np.float32)
    path = _model(tmp_path / "small.onnx", rows, input_shape=[1, 3, 320, 320])
    assert OnnxPose(path, input_size=640).input_size == 320


def test_dynamic_input_size_uses_the_setting(tmp_path: Path, image: NDArray[np.uint8]) -> None:
    xy, conf = _people()
    rows = _output(xy, conf, [0.9, 0.7])  # made for 640: read at 320 it is halved
    path = _model(tmp_path / "dyn.onnx", rows, input_shape=["batch", 3, "height", "width"])
    detector = OnnxPose(path, input_size=320)
    assert detector.input_size == 320
    found = detector.detect(Frame(image, 0.0))
    # At 320 the scale is 0.8 and the top pad 40: input pixel p is (p - (0, 40)) / 0.8.
    expected = (xy * SCALE + [LEFT, TOP] - [0, 40]) / 0.8
    np.testing.assert_allclose(found.xy[np.argsort(-found.score)], expected, atol=1e-3)


def test_nobody_above_the_threshold(tmp_path: Path, image: NDArray[np.uint8]) -> None:
    xy, conf = _people()
    rows = _output(xy, conf, [0.2, 0.1])
    found = OnnxPose(_model(tmp_path / "pose.onnx", rows)).detect(Frame(image, 0.0))
    assert found.n == 0
    lowered = OnnxPose(_model(tmp_path / "p.onnx", rows), score_threshold=0.15)
    assert lowered.detect(Frame(image, 0.0)).n == 1
    assert lowered.detect(Frame(image, 0.0)).confidence[0, LEFT_ANKLE] == pytest.approx(
        conf[0, LEFT_ANKLE]
    )


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ModelFileError, match=r"nope\.onnx: no such ONNX pose model file"):
        OnnxPose(tmp_path / "nope.onnx")


def test_not_an_onnx_file(tmp_path: Path) -> None:
    path = tmp_path / "junk.onnx"
    path.write_bytes(b"\x00not a model")
    with pytest.raises(ModelFileError, match=r"junk\.onnx: onnxruntime cannot load"):
        OnnxPose(path)


def test_wrong_output_shape_is_refused(tmp_path: Path) -> None:
    path = _model(tmp_path / "seg.onnx", np.zeros((1, 51, 10), np.float32))
    with pytest.raises(
        ModelFileError, match=r"seg\.onnx: the model's outputs are .*\[1, 51, 10\].*\[1, 56, N\]"
    ):
        OnnxPose(path)


def test_transposed_output_is_refused(tmp_path: Path) -> None:
    path = _model(tmp_path / "t.onnx", np.zeros((1, 10, N_OUTPUT_ROWS), np.float32))
    with pytest.raises(ModelFileError, match=r"t\.onnx: the model's outputs"):
        OnnxPose(path)


def test_non_square_input_is_refused(tmp_path: Path) -> None:
    rows = np.zeros((1, N_OUTPUT_ROWS, 4), np.float32)
    path = _model(tmp_path / "rect.onnx", rows, input_shape=[1, 3, 480, 640])
    with pytest.raises(
        ModelFileError, match=r"rect\.onnx: the model's inputs are .*\[1, 3, 480, 640\]"
    ):
        OnnxPose(path)


def test_wrong_output_at_run_time(tmp_path: Path, image: NDArray[np.uint8]) -> None:
    # The output's shape [1, C, S] follows the input's dynamic shape [1, C, S, S], so only
    # running the model reveals that it has 3 rows, not 56.
    nodes = [
        helper.make_node("Shape", ["images"], ["tail"], start=1, end=3),
        helper.make_node(
            "Constant", [], ["head"], value=numpy_helper.from_array(np.array([1], np.int64))
        ),
        helper.make_node("Concat", ["head", "tail"], ["shape"], axis=0),
        helper.make_node(
            "Constant", [], ["zero"], value=numpy_helper.from_array(np.zeros((1, 1, 1), np.float32))
        ),
        helper.make_node("Expand", ["zero", "shape"], ["output0"]),
    ]
    graph = helper.make_graph(
        nodes,
        "dynamic_pose",
        [helper.make_tensor_value_info("images", TensorProto.FLOAT, [1, "c", "s", "s"])],
        [helper.make_tensor_value_info("output0", TensorProto.FLOAT, [1, "rows", "n"])],
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    path = tmp_path / "dyn.onnx"
    onnx.save(model, path)
    detector = OnnxPose(path, input_size=64)
    with pytest.raises(
        ModelFileError, match=r"dyn\.onnx: the model's output has shape \[1, 3, 64\]"
    ):
        detector.detect(Frame(image, 0.0))


def test_settings_are_checked(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="iou_threshold"):
        OnnxPose(tmp_path / "x.onnx", iou_threshold=0.0)
    with pytest.raises(ConfigError, match="input_size"):
        OnnxPose(tmp_path / "x.onnx", input_size=0)
