"""The few fields of an ONNX file that legdet reads, parsed without the ``onnx`` package.

Reading a model file at run time needs its metadata (the manifest and checksum), whether it refers
to external data, and, for the compiled trees, the attributes of its graph's nodes. ``import onnx``
costs seconds (its ``ml_dtypes``), so this module declares that subset of ``onnx.proto`` (same
field numbers and types) to protobuf, which onnxruntime depends on anyway, and parses the file once
in protobuf's C code. Fields not declared here are kept as unknown fields and ignored.

The checksum is taken over the file's bytes with the top-level ``metadata_props`` records cut out:
a protobuf serializer writes fields in field-number order, so that is the serialization of the
model without its metadata, which :func:`legdet.model.file.model_digest` documents
(``tests/model/test_onnxproto.py`` holds it equal to ``onnx``'s own, generated and shipped models).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from typing import Any

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from google.protobuf.message import DecodeError

__all__ = ["METADATA_FIELD", "OnnxFile", "OnnxNode", "parse_onnx", "without_field"]

METADATA_FIELD = 14
"""Field number of ``ModelProto.metadata_props``."""
_EXTERNAL = 1  # TensorProto.DataLocation.EXTERNAL
_PACKAGE = "legdet_onnx_subset"  # not "onnx": the real onnx may share the process

_OPTIONAL = descriptor_pb2.FieldDescriptorProto.LABEL_OPTIONAL
_REPEATED = descriptor_pb2.FieldDescriptorProto.LABEL_REPEATED
_T = descriptor_pb2.FieldDescriptorProto
# message -> (field name, number, label, type, message type name)
_SUBSET: dict[str, list[tuple[str, int, int, int, str]]] = {
    "StringStringEntryProto": [
        ("key", 1, _OPTIONAL, _T.TYPE_STRING, ""),
        ("value", 2, _OPTIONAL, _T.TYPE_STRING, ""),
    ],
    "TensorProto": [
        ("name", 8, _OPTIONAL, _T.TYPE_STRING, ""),
        ("data_location", 14, _OPTIONAL, _T.TYPE_INT32, ""),
    ],
    "AttributeProto": [
        ("name", 1, _OPTIONAL, _T.TYPE_STRING, ""),
        ("f", 2, _OPTIONAL, _T.TYPE_FLOAT, ""),
        ("i", 3, _OPTIONAL, _T.TYPE_INT64, ""),
        ("s", 4, _OPTIONAL, _T.TYPE_BYTES, ""),
        ("t", 5, _OPTIONAL, _T.TYPE_MESSAGE, "TensorProto"),
        ("floats", 7, _REPEATED, _T.TYPE_FLOAT, ""),
        ("ints", 8, _REPEATED, _T.TYPE_INT64, ""),
        ("strings", 9, _REPEATED, _T.TYPE_BYTES, ""),
        ("tensors", 10, _REPEATED, _T.TYPE_MESSAGE, "TensorProto"),
        ("type", 20, _OPTIONAL, _T.TYPE_INT32, ""),
    ],
    "NodeProto": [
        ("input", 1, _REPEATED, _T.TYPE_STRING, ""),
        ("output", 2, _REPEATED, _T.TYPE_STRING, ""),
        ("op_type", 4, _OPTIONAL, _T.TYPE_STRING, ""),
        ("attribute", 5, _REPEATED, _T.TYPE_MESSAGE, "AttributeProto"),
        ("domain", 7, _OPTIONAL, _T.TYPE_STRING, ""),
    ],
    "GraphProto": [
        ("node", 1, _REPEATED, _T.TYPE_MESSAGE, "NodeProto"),
        ("initializer", 5, _REPEATED, _T.TYPE_MESSAGE, "TensorProto"),
    ],
    "ModelProto": [
        ("graph", 7, _OPTIONAL, _T.TYPE_MESSAGE, "GraphProto"),
        ("metadata_props", METADATA_FIELD, _REPEATED, _T.TYPE_MESSAGE, "StringStringEntryProto"),
    ],
}
# AttributeProto.type -> the field holding the value (onnx.helper.get_attribute_value's choice)
_VALUE_FIELD = {1: "f", 2: "i", 3: "s", 4: "t", 6: "floats", 7: "ints", 8: "strings", 9: "tensors"}


@cache
def _model_class() -> Any:  # noqa: ANN401 - a protobuf message class made at run time
    """The ``ModelProto`` class of the subset, declared to a private descriptor pool once."""
    file = descriptor_pb2.FileDescriptorProto(
        name=f"{_PACKAGE}.proto", package=_PACKAGE, syntax="proto2"
    )
    for message, declared in _SUBSET.items():
        proto = file.message_type.add(name=message)
        for name, number, label, kind, type_name in declared:
            field = proto.field.add(name=name, number=number, label=label, type=kind)
            if type_name:
                field.type_name = f".{_PACKAGE}.{type_name}"
    pool = descriptor_pool.DescriptorPool()
    pool.Add(file)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(f"{_PACKAGE}.ModelProto"))


@dataclass(frozen=True)
class OnnxNode:
    """One node of the graph: operator, inputs, outputs and attribute values by name.

    Attribute values are those of ``onnx.helper.get_attribute_value``: a float, int, bytes, a list
    of them, or a (subset) tensor message.
    """

    op_type: str
    domain: str
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    attributes: dict[str, Any]


@dataclass(frozen=True)
class OnnxFile:
    """What legdet reads of an ONNX file.

    Attributes:
        metadata: ``metadata_props`` as a dict (a key given twice keeps its last value).
        nodes: The graph's nodes, in order.
        external: Names of the tensors (initializers, node attributes) stored outside the file.
    """

    metadata: dict[str, str]
    nodes: tuple[OnnxNode, ...]
    external: tuple[str, ...]


def _tensors(nodes: Any, initializers: Any) -> list[Any]:  # noqa: ANN401 - protobuf messages
    found = list(initializers)
    for node in nodes:
        for attribute in node.attribute:
            if attribute.HasField("t"):
                found.append(attribute.t)
            found.extend(attribute.tensors)
    return found


def _value(attribute: Any) -> Any:  # noqa: ANN401 - protobuf messages and their values
    field = _VALUE_FIELD[attribute.type]
    value = getattr(attribute, field)
    return list(value) if field in ("floats", "ints", "strings", "tensors") else value


def parse_onnx(data: bytes) -> OnnxFile:
    """Parse the bytes of an ONNX model file (the subset legdet reads).

    Args:
        data: The file's bytes.

    Returns:
        Its metadata, nodes and external tensors.

    Raises:
        ValueError: If the bytes are not a protobuf message (truncated, another kind of file).
    """
    model = _model_class()()
    try:
        model.ParseFromString(data)
    except DecodeError as err:
        msg = f"not a protobuf message: {err}"
        raise ValueError(msg) from err
    nodes = tuple(
        OnnxNode(
            node.op_type,
            node.domain,
            tuple(node.input),
            tuple(node.output),
            {a.name: _value(a) for a in node.attribute if a.type in _VALUE_FIELD},
        )
        for node in model.graph.node
    )
    external = tuple(
        t.name or "unnamed"
        for t in _tensors(model.graph.node, model.graph.initializer)
        if t.data_location == _EXTERNAL
    )
    return OnnxFile({p.key: p.value for p in model.metadata_props}, nodes, external)


def _varint(data: bytes, at: int) -> tuple[int, int]:
    """The varint at ``data[at:]`` and the position after it."""
    value = shift = 0
    while True:
        if at >= len(data) or shift > 63:
            msg = f"a varint runs past the end or over 10 bytes at byte {at}"
            raise ValueError(msg)
        byte = data[at]
        at += 1
        value |= (byte & 0x7F) << shift
        shift += 7
        if byte < 0x80:
            return value, at


def without_field(data: bytes, number: int) -> bytes:
    """Return a serialized message with every top-level record of one field cut out.

    Args:
        data: A serialized protobuf message.
        number: The field number to cut.

    Returns:
        The other records, byte for byte and in their order.

    Raises:
        ValueError: If the bytes are not a well-formed sequence of records.
    """
    kept = []
    at = start = 0
    while at < len(data):
        tag, body = _varint(data, at)
        kind = tag & 7
        if kind == 0:
            _, end = _varint(data, body)
        elif kind == 1:
            end = body + 8
        elif kind == 2:
            size, body = _varint(data, body)
            end = body + size
        elif kind == 5:
            end = body + 4
        else:
            msg = f"wire type {kind} (a group or invalid) at byte {at}"
            raise ValueError(msg)
        if end > len(data):
            msg = f"a record at byte {at} runs past the end ({end} > {len(data)} bytes)"
            raise ValueError(msg)
        if tag >> 3 == number:
            kept.append(data[start:at])
            start = end
        at = end
    kept.append(data[start:])
    return b"".join(kept)
