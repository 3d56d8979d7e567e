"""The calibration file and the correspondence CSV: round trips and every malformed field."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from legdet.autolabel.calibfile import (
    CALIBRATION_FORMAT_VERSION,
    read_calibration,
    read_correspondences,
    write_calibration,
)
from legdet.errors import DataFileError
from legdet.sensors.camera import Calibration, Camera, Extrinsics, look_rotation

CALIBRATION = Calibration(
    Camera(
        640,
        480,
        np.array([[520.123456789, 0.0, 322.5], [0.0, 516.0, 236.25], [0.0, 0.0, 1.0]]),
        np.array([-0.28, 0.09, 0.0008, -0.0005, 1e-7]),
    ),
    Extrinsics.from_mount((0.05, -0.02, 0.45), look_rotation(0.05, 0.25, 0.01)),
    laser_height_m=0.32,
    reprojection_error_px=0.077,
    extrinsic_error_px=None,
)


def test_round_trip_is_exact(tmp_path: Path) -> None:
    path = write_calibration(CALIBRATION, tmp_path / "sub" / "calib.json", comment="test rig")
    assert path == tmp_path / "sub" / "calib.json"
    assert [p.name for p in path.parent.iterdir()] == ["calib.json"]  # no temporary left
    back = read_calibration(path)
    np.testing.assert_array_equal(back.camera.matrix, CALIBRATION.camera.matrix)
    np.testing.assert_array_equal(back.camera.distortion, CALIBRATION.camera.distortion)
    np.testing.assert_allclose(
        back.extrinsics.rotation, CALIBRATION.extrinsics.rotation, atol=1e-15
    )
    np.testing.assert_array_equal(back.extrinsics.translation, CALIBRATION.extrinsics.translation)
    assert (back.camera.width, back.camera.height) == (640, 480)
    assert back.laser_height_m == 0.32
    assert back.reprojection_error_px == 0.077
    assert back.extrinsic_error_px is None
    document = json.loads(path.read_text())
    assert document["format"] == "legdet-calibration"
    assert document["format_version"] == CALIBRATION_FORMAT_VERSION
    assert document["comment"] == "test rig"
    assert isinstance(document["legdet_version"], str)


def _document() -> dict[str, Any]:
    return {
        "format": "legdet-calibration",
        "format_version": 1,
        "camera": {
            "width": 640,
            "height": 480,
            "matrix": [[500.0, 0.0, 320.0], [0.0, 500.0, 240.0], [0.0, 0.0, 1.0]],
            "distortion": [0.0, 0.0, 0.0, 0.0, 0.0],
        },
        "extrinsics": {
            # a hand-written rotation with four decimals: snapped to the nearest rotation
            "rotation": [[0.0, -1.0, 0.0], [0.1736, 0.0, -0.9848], [0.9848, 0.0, 0.1736]],
            "translation": [0.0, 0.1, 0.0],
        },
        "laser_height_m": 0.3,
    }


def _write(tmp_path: Path, document: object) -> Path:
    path = tmp_path / "calib.json"
    path.write_text(json.dumps(document))
    return path


def test_a_minimal_hand_written_file_reads(tmp_path: Path) -> None:
    calibration = read_calibration(_write(tmp_path, _document()))
    rotation = calibration.extrinsics.rotation
    np.testing.assert_allclose(rotation @ rotation.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(rotation[1], [0.1736, 0.0, -0.9848], atol=1e-3)
    assert calibration.reprojection_error_px is None
    assert calibration.camera.distortion.shape == (5,)


def _set(document: dict[str, Any], field: str, value: object) -> dict[str, Any]:
    *parents, last = field.split(".")
    target = document
    for name in parents:
        target = target[name]
    if value is _DELETE:
        del target[last]
    else:
        target[last] = value
    return document


_DELETE = object()


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("camera", _DELETE, r"field \(top level\): missing camera"),
        ("camera.matrix", _DELETE, "field camera: missing matrix"),
        ("laser_height_m", _DELETE, "missing laser_height_m"),
        ("lazer_height_m", 0.3, r"unknown keys \['lazer_height_m'\]"),
        ("camera.fx", 500, r"field camera: unknown keys \['fx'\]"),
        ("format", "other", "field format: expected 'legdet-calibration', got 'other'"),
        ("format_version", 2, "field format_version: 2 is newer than this legdet"),
        ("format_version", "1", "field format_version: expected a whole number >= 1, got '1'"),
        (
            "camera.width",
            0,
            "field camera.width: expected a whole number of pixels from 1 to 100,000, got 0",
        ),
        (
            "camera.width",
            10**30,
            f"field camera.width: expected a whole number of pixels .* got {10**30}",
        ),
        ("camera.height", 480.5, "field camera.height: expected a whole number of pixels"),
        (
            "camera.matrix",
            [[500.0, 0.0, 320.0], [0.0, 500.0, 240.0]],
            r"field camera.matrix: expected finite numbers of shape \(3, 3\), got \[\[500.0",
        ),
        ("camera.matrix", "eye", r"field camera.matrix: expected finite numbers .* got 'eye'"),
        (
            "camera.matrix",
            [[500.0, 0.0, 320.0], [0.0, 500.0, 240.0], [0.0, 0.0, True]],
            "field camera.matrix: expected finite numbers",
        ),
        (
            "camera.matrix",
            [[500.0, 0.0, 320.0], [0.0, -500.0, 240.0], [0.0, 0.0, 1.0]],
            r"calib.json: camera matrix must be .* with fx, fy > 0",
        ),
        ("camera.distortion", [0.1, 0.0, 0.0], "must have 4, 5, 8, 12 or 14 coefficients, got 3"),
        ("camera.distortion", 0.1, "field camera.distortion: expected finite numbers of a list"),
        (
            "extrinsics.rotation",
            [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]],
            r"field extrinsics.rotation: not a rotation \(max \|R R\^T - I\| = 0, det = -1\)",
        ),
        (
            "extrinsics.rotation",
            [[1.0, 0.1, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            r"not a rotation \(max \|R R\^T - I\| = 0.1",
        ),
        ("extrinsics.translation", [0.0, 0.1], r"extrinsics.translation: .* shape \(3,\)"),
        ("laser_height_m", -0.3, "field laser_height_m: expected a value >= 0, got -0.3"),
        ("laser_height_m", None, "field laser_height_m: expected a finite number, got None"),
        ("reprojection_error_px", "low", "field reprojection_error_px: expected a finite number"),
        ("comment", 3, "field comment: expected text, got 3"),
    ],
)
def test_malformed_fields_name_file_field_and_value(
    tmp_path: Path, field: str, value: object, match: str
) -> None:
    path = _write(tmp_path, _set(_document(), field, value))
    with pytest.raises(DataFileError, match=match) as caught:
        read_calibration(path)
    assert str(caught.value).startswith(str(path))


def test_non_finite_numbers_and_broken_files(tmp_path: Path) -> None:
    path = tmp_path / "calib.json"
    text = json.dumps(_document()).replace(
        '"translation": [0.0, 0.1, 0.0]', '"translation": [NaN, 0, 0]'
    )
    path.write_text(text)
    with pytest.raises(DataFileError, match=r"field extrinsics.translation: non-finite value"):
        read_calibration(path)
    path.write_text('{"format": ')
    with pytest.raises(DataFileError, match=r"calib.json: not JSON \(line 1 column 12"):
        read_calibration(path)
    path.write_text("[1, 2]")
    with pytest.raises(
        DataFileError, match=r"field \(top level\): expected an object, got \[1, 2\]"
    ):
        read_calibration(path)
    with pytest.raises(DataFileError, match=r"missing\.json: cannot read the calibration file"):
        read_calibration(tmp_path / "missing.json")


def test_correspondences_csv(tmp_path: Path) -> None:
    path = tmp_path / "pairs.csv"
    path.write_text("# laser point, pixel\nu, v, x, y, z\n\n10,20,1.5,0.25,0\n30.5,40,2,-0.5,0.1\n")
    points, pixels = read_correspondences(path)
    np.testing.assert_array_equal(points, [[1.5, 0.25, 0.0], [2.0, -0.5, 0.1]])
    np.testing.assert_array_equal(pixels, [[10.0, 20.0], [30.5, 40.0]])


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("", "pairs.csv: empty; expected a header x,y,z,u,v"),
        ("x,y,z,u\n1,2,3,4\n", "pairs.csv: header x,y,z,u; expected the columns x,y,z,u,v"),
        ("x,y,z,u,v\n1,2,3,4\n", "pairs.csv: line 2: 4 cells, expected 5"),
        ("x,y,z,u,v\n1,2,3,4,5\n1,2,abc,4,5\n", r"line 3 column z: not a finite number: 'abc'"),
        ("x,y,z,u,v\n1,2,3,4,inf\n", r"line 2 column v: not a finite number: 'inf'"),
    ],
)
def test_bad_correspondence_files(tmp_path: Path, text: str, match: str) -> None:
    path = tmp_path / "pairs.csv"
    path.write_text(text)
    with pytest.raises(DataFileError, match=match):
        read_correspondences(path)
    with pytest.raises(DataFileError, match="cannot read the correspondences"):
        read_correspondences(tmp_path / "none.csv")
