"""``legdet calibrate``: intrinsics, extrinsics and show on rendered images, in-process."""

from __future__ import annotations

import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
from typer.testing import CliRunner

from legdet.autolabel.calibfile import read_calibration, write_calibration
from legdet.autolabel.calibration import render_board, rotation_rpy
from legdet.cli.calibrate import parse_board, parse_pose
from legdet.cli.main import app, main
from legdet.errors import ConfigError, DataFileError
from legdet.sensors.camera import Calibration, Camera, Extrinsics, look_rotation

runner = CliRunner(env={"COLUMNS": "200"})  # rich wraps nothing
CAMERA = Camera(
    640,
    480,
    np.array([[520.0, 0.0, 322.0], [0.0, 516.0, 236.0], [0.0, 0.0, 1.0]]),
    np.array([-0.28, 0.09, 0.0008, -0.0005, 0.0]),
)
MOUNT = Extrinsics.from_mount((0.05, -0.02, 0.45), look_rotation(0.05, 0.25, 0.01))
POSE = "1.2,0.25,0.25,-90,0,-90"


@pytest.fixture(scope="module")
def images(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("boards")
    middle = np.array([4.0, 2.5, 0.0]) * 0.03
    views = [
        (0, 0, 0, (0.0, 0.0, 0.55)),
        (25, 0, 5, (-0.1, -0.07, 0.6)),
        (-25, 10, -5, (0.1, 0.08, 0.6)),
        (10, 30, 0, (-0.12, 0.08, 0.6)),
        (-10, -30, 10, (0.12, -0.08, 0.6)),
        (20, 20, 180, (0.0, 0.1, 0.5)),
    ]
    for k, (roll, pitch, yaw, centre) in enumerate(views):
        rotation = rotation_rpy(*np.radians([roll, pitch, yaw]))
        image = render_board(CAMERA, (9, 6), 0.03, rotation, centre - rotation @ middle, seed=k)
        cv2.imwrite(str(folder / f"view{k}.png"), image)
    cv2.imwrite(str(folder / "empty.png"), np.full((480, 640), 90, np.uint8))
    return folder


@pytest.fixture(scope="module")
def board_image(tmp_path_factory: pytest.TempPathFactory) -> Path:
    rotation, translation = parse_pose(POSE)
    image = render_board(
        CAMERA,
        (9, 6),
        0.06,
        MOUNT.rotation @ rotation,
        MOUNT.rotation @ translation + MOUNT.translation,
        seed=9,
    )
    path = tmp_path_factory.mktemp("extrinsics") / "board.png"
    cv2.imwrite(str(path), image)
    return path


def _intrinsics(images: Path, out: Path, *extra: str) -> str:
    result = runner.invoke(
        app,
        [
            *("calibrate", "intrinsics", "--board", "9x6", "--square", "0.03"),
            *("--images", str(images), "--out", str(out), *extra),
        ],
    )
    assert result.exit_code == 0, result.output
    return result.output


def test_intrinsics_writes_a_calibration_with_a_placeholder(images: Path, tmp_path: Path) -> None:
    out = tmp_path / "calib.json"
    output = _intrinsics(images, out, "--laser-height", "0.35")
    assert "empty.png" in output
    assert "rejected: no 9x6 board found" in output
    assert "view5.png" in output
    assert "over 6 of 7 images" in output
    assert "extrinsics: placeholder" in output
    calibration = read_calibration(out)
    assert calibration.camera.matrix[0, 0] == pytest.approx(520.0, rel=0.01)
    assert calibration.camera.distortion[0] == pytest.approx(-0.28, abs=0.02)
    assert calibration.reprojection_error_px is not None
    assert calibration.reprojection_error_px < 0.5
    assert calibration.extrinsic_error_px is None
    assert calibration.laser_height_m == 0.35
    np.testing.assert_allclose(calibration.extrinsics.rotation, look_rotation())
    np.testing.assert_allclose(calibration.extrinsics.translation, 0.0)


def test_extrinsics_from_a_board_then_intrinsics_again_keeps_them(
    images: Path, board_image: Path, tmp_path: Path
) -> None:
    calib = tmp_path / "calib.json"
    _intrinsics(images, calib)
    result = runner.invoke(
        app,
        [
            *(
                "calibrate",
                "extrinsics",
                "--board",
                "9x6",
                "--square",
                "0.06",
                "--board-pose",
                POSE,
            ),
            *("--calib", str(calib), "--image", str(board_image), "--out", str(calib)),
        ],
    )
    assert result.exit_code == 0, result.output
    assert "extrinsics from a 9x6 board in board.png: rms" in result.output
    calibration = read_calibration(calib)
    np.testing.assert_allclose(
        calibration.extrinsics.camera_position, MOUNT.camera_position, atol=0.01
    )
    assert calibration.extrinsic_error_px is not None
    assert calibration.extrinsic_error_px < 0.5
    assert calibration.laser_height_m == 0.3
    output = _intrinsics(images, calib)
    assert f"extrinsics: kept from {calib}" in output
    again = read_calibration(calib)
    np.testing.assert_array_equal(again.extrinsics.rotation, calibration.extrinsics.rotation)
    assert again.extrinsic_error_px == calibration.extrinsic_error_px


def test_extrinsics_from_correspondences(tmp_path: Path) -> None:
    calib = tmp_path / "calib.json"
    write_calibration(Calibration(CAMERA, Extrinsics(np.eye(3), np.zeros(3))), calib)
    rng = np.random.default_rng(0)
    points = np.column_stack([rng.uniform(1, 6, 30), rng.uniform(-2, 2, 30), np.zeros(30)])
    uv, valid = Calibration(CAMERA, MOUNT).project(points)
    pixels = uv[valid] + rng.normal(0.0, 0.3, (int(valid.sum()), 2))
    rows = [f"{x},{y},{z},{u},{v}" for (x, y, z), (u, v) in zip(points[valid], pixels, strict=True)]
    pairs = tmp_path / "pairs.csv"
    pairs.write_text("x,y,z,u,v\n" + "\n".join(rows) + "\n")
    out = tmp_path / "out.json"
    result = runner.invoke(
        app,
        [
            *("calibrate", "extrinsics", "--ransac", "2", "--laser-height", "0.4"),
            *("--calib", str(calib), "--correspondences", str(pairs), "--out", str(out)),
        ],
    )
    assert result.exit_code == 0, result.output
    assert f"{int(valid.sum())} pairs in pairs.csv" in result.output
    calibration = read_calibration(out)
    np.testing.assert_allclose(
        calibration.extrinsics.camera_position, MOUNT.camera_position, atol=0.01
    )
    assert calibration.laser_height_m == 0.4


def test_show_describes_a_calibration(tmp_path: Path) -> None:
    path = write_calibration(Calibration(CAMERA, MOUNT, 0.3, None, 0.2), tmp_path / "c.json")
    shown = runner.invoke(app, ["calibrate", "show", str(path)])
    assert shown.exit_code == 0, shown.output
    for text in (
        "640 x 480 px",
        "520.00, 516.00 px",
        "63.2 x 49.9 deg",
        "k1 -0.28, k2 0.09, p1 0.0008, p2 -0.0005, k3 0",
        "intrinsic error │ not calibrated",
        "x 0.050, y -0.020, z 0.450 m",
        "yaw 2.86 (left), pitch 14.32 (down), roll 0.57 deg",
        "extrinsic error │ 0.200 px",
        "laser height    │ 0.300 m",
    ):
        assert text in shown.output


INTRINSICS = "intrinsics --images {images} --out {out}"
EXTRINSICS = "extrinsics --calib {calib} --out {out}"
FROM_BOARD = EXTRINSICS + " --image {image} --square 0.06 --board-pose " + POSE


@pytest.mark.parametrize(
    ("command", "error", "match"),
    [
        (
            INTRINSICS + " --board 9by6 --square 0.03",
            ConfigError,
            "--board '9by6': expected COLSxROWS",
        ),
        (INTRINSICS + " --board 1x6 --square 0.03", ConfigError, "at least 2x2"),
        (INTRINSICS + " --board 9x6 --square 0", ConfigError, "--square 0.0: expected a positive"),
        (INTRINSICS + " --board 9x6 --square 0.03 --max-image-rms -1", ConfigError, "positive"),
        (
            EXTRINSICS + " --image {image} --board 9x6 --square 0.06 --board-pose 1,2,3",
            ConfigError,
            "--board-pose '1,2,3': expected x,y,z,roll,pitch,yaw (m, deg), six numbers",
        ),
        (FROM_BOARD, ConfigError, "give --correspondences PAIRS.csv, or all of --image"),
        (
            FROM_BOARD + " --board 9x6 --correspondences p.csv",
            ConfigError,
            "give --correspondences or",
        ),
        (FROM_BOARD + " --board 8x6", ConfigError, "board.png: board 8x6 looks the same"),
        (
            FROM_BOARD + " --board 9x6 --laser-height -1",
            ConfigError,
            "--laser-height -1.0: expected",
        ),
        (
            EXTRINSICS + " --image {out} --board 9x6 --square 0.06 --board-pose " + POSE,
            DataFileError,
            "out.json: cannot be read as an image",
        ),
        (
            EXTRINSICS + " --correspondences {out}",
            DataFileError,
            "out.json: cannot read the correspondences",
        ),
        ("show {out}", DataFileError, "out.json: cannot read the calibration file"),
    ],
)
def test_bad_options_are_one_clear_error(
    tmp_path: Path,
    images: Path,
    board_image: Path,
    command: str,
    error: type[Exception],
    match: str,
) -> None:
    calib = tmp_path / "calib.json"
    write_calibration(Calibration(CAMERA, MOUNT), calib)
    out = tmp_path / "out.json"
    words = command.format(images=images, image=board_image, calib=calib, out=out).split()
    result = runner.invoke(app, ["calibrate", *words])
    assert isinstance(result.exception, error), result.output
    assert match in str(result.exception)
    assert not out.exists()


def test_parsers() -> None:
    assert parse_board(" 9X6 ") == (9, 6)
    rotation, translation = parse_pose(POSE)
    np.testing.assert_allclose(rotation, [[0, 0, 1], [-1, 0, 0], [0, -1, 0]], atol=1e-12)
    np.testing.assert_allclose(translation, [1.2, 0.25, 0.25])
    with pytest.raises(ConfigError, match="six numbers"):
        parse_pose("1,2,3,4,5,nan")


def test_a_broken_calibration_file_is_one_line_on_stderr(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "calib.json"
    path.write_text('{"format": "legdet-calibration"}')
    monkeypatch.setattr(sys, "argv", ["legdet", "calibrate", "show", str(path)])
    with pytest.raises(SystemExit) as done:
        main()
    assert done.value.code == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"error: {path}: field (top level): missing")
    assert "\n" not in err


def test_calibrate_check_tells_a_sign_error_in_the_translation(tmp_path: Path) -> None:
    sim = tmp_path / "sim"
    made = runner.invoke(
        app, ["simulate", "--scenario", "group", "--scans", "12", "--camera", "--out", str(sim)]
    )
    assert made.exit_code == 0, made.output
    truth = sim / "group_calibration.json"
    right = read_calibration(truth)
    e = right.extrinsics
    flipped = e.camera_position.copy()
    flipped[1] -= 0.05  # a hand-entered translation 5 cm off
    wrong = write_calibration(
        Calibration(right.camera, Extrinsics.from_mount(flipped, e.rotation), right.laser_height_m),
        tmp_path / "wrong.json",
    )
    base = ["calibrate", "check", str(sim / "group_bag"), "--keypoints", "synthetic"]
    good = runner.invoke(
        app,
        [
            *base,
            "--calib",
            str(truth),
            "--truth-calib",
            str(truth),
            "--overlays",
            str(tmp_path / "ov"),
        ],
    )
    assert good.exit_code == 0, good.output
    assert "good: the laser points fall on the legs" in good.output
    assert len(list((tmp_path / "ov").glob("*.png"))) == 12
    bad = runner.invoke(app, [*base, "--calib", str(wrong), "--truth-calib", str(truth)])
    assert bad.exit_code == 0, bad.output
    assert "WRONG: the laser points lie 0.0" in bad.output
    refused = runner.invoke(app, [*base, "--calib", str(wrong)])
    assert isinstance(refused.exception, ConfigError)
    assert "--keypoints synthetic needs --truth-calib" in str(refused.exception)
