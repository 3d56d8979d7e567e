"""The subset parser reads what ``onnx`` reads, and the checksum's bytes are ``onnx``'s own."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import onnx
import pytest
from onnx import TensorProto, helper

from legdet.model.default import default_model_path, simulator_model_path
from legdet.model.file import model_digest
from legdet.model.onnxproto import METADATA_FIELD, parse_onnx, without_field


def _onnx_digest(model: onnx.ModelProto, manifest_json: str) -> str:
    """The checksum as legdet defined it with the onnx package: the bare model re-serialized."""
    bare = onnx.ModelProto()
    bare.CopyFrom(model)
    del bare.metadata_props[:]
    digest = hashlib.sha256(bare.SerializeToString(deterministic=True))
    digest.update(b"\0")
    digest.update(manifest_json.encode("utf-8"))
    return digest.hexdigest()


def _model() -> onnx.ModelProto:
    weight = helper.make_tensor("w", TensorProto.FLOAT, [2], [1.5, -2.0])
    node = helper.make_node(
        "TreeEnsembleClassifier",
        ["features"],
        ["label", "probabilities"],
        domain="ai.onnx.ml",
        doc_string="not read",
        classlabels_int64s=[0, 1],
        nodes_values=[0.5, 0.25, -1e30],
        nodes_modes=["BRANCH_LT", "LEAF", "LEAF"],
        post_transform="LOGISTIC",
        base_values=[0.125],
        nodes_treeids=[0, 0, 2**40],
        tensor_attribute=weight,
    )
    x = helper.make_tensor_value_info("features", TensorProto.FLOAT, [None, 2])
    y = helper.make_tensor_value_info("probabilities", TensorProto.FLOAT, [None, 2])
    graph = helper.make_graph([node], "g", [x], [y], initializer=[weight])
    model = helper.make_model(graph, producer_name="test", doc_string="a doc after the graph")
    helper.set_model_props(model, {"legdet.manifest": "{}", "other": "x"})
    return model


def test_attributes_are_those_onnx_reads() -> None:
    model = _model()
    parsed = parse_onnx(model.SerializeToString())
    (node,) = parsed.nodes
    assert (node.op_type, node.domain) == ("TreeEnsembleClassifier", "ai.onnx.ml")
    assert node.inputs == ("features",)
    assert node.outputs == ("label", "probabilities")
    want = {a.name: helper.get_attribute_value(a) for a in model.graph.node[0].attribute}
    assert set(node.attributes) == set(want)
    for name, value in want.items():
        if name == "tensor_attribute":
            assert node.attributes[name].name == "w"
        else:
            assert node.attributes[name] == value, name
    assert parsed.metadata == {"legdet.manifest": "{}", "other": "x"}
    assert parsed.external == ()


def test_external_tensors_are_named() -> None:
    model = _model()
    model.graph.initializer[0].data_location = TensorProto.EXTERNAL
    assert parse_onnx(model.SerializeToString()).external == ("w",)


@pytest.mark.parametrize("text", ["{}", '{"a": "\u00e9"}'])
def test_the_checksum_equals_the_onnx_definition(text: str) -> None:
    model = _model()
    assert model_digest(model.SerializeToString(), text) == _onnx_digest(model, text)
    bare = onnx.ModelProto()
    bare.CopyFrom(model)
    del bare.metadata_props[:]
    assert without_field(model.SerializeToString(), METADATA_FIELD) == bare.SerializeToString()


@pytest.mark.parametrize("path", [default_model_path(), simulator_model_path()])
def test_the_shipped_models_checksum_both_ways(path: Path) -> None:
    data = path.read_bytes()
    model = onnx.load_model_from_string(data)
    meta = parse_onnx(data).metadata
    text = meta["legdet.manifest"]
    assert model_digest(data, text) == _onnx_digest(model, text) == meta["legdet.sha256"]
    (node,) = parse_onnx(data).nodes
    for a in model.graph.node[0].attribute:
        value = helper.get_attribute_value(a)
        assert np.array_equal(np.asarray(node.attributes[a.name]), np.asarray(value)), a.name


@pytest.mark.parametrize(
    ("data", "match"),
    [
        (b"\x0a\x05ab", r"runs past the end"),
        (b"\x08\xff\xff", r"varint runs past the end"),
        (b"\x0b", r"wire type 3"),
    ],
)
def test_malformed_records_are_refused(data: bytes, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        without_field(data, METADATA_FIELD)


def test_bytes_that_are_not_protobuf_are_refused() -> None:
    with pytest.raises(ValueError, match="not a protobuf message"):
        parse_onnx(b"\x0a\x05ab")
    truncated = _model().SerializeToString()[:-7]
    with pytest.raises(ValueError, match="not a protobuf message"):
        parse_onnx(truncated)
