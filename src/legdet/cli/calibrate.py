"""The ``legdet calibrate`` commands: camera intrinsics, laser-camera extrinsics, and a look.

``intrinsics`` writes a calibration file. If the output file exists already, its extrinsics,
laser height and extrinsic error are kept (so the two steps can be run in either order and
intrinsics redone without losing the extrinsics); otherwise the extrinsics are a placeholder,
the camera at the laser origin looking along the laser's x axis, with no extrinsic error, until
``extrinsics`` replaces them.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from legdet.cli.options import REPLACED_FILE, ConfigOption, console
from legdet.errors import ConfigError, DataFileError

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import NDArray
    from rich.table import Table

    from legdet.sensors.camera import Calibration, Camera, Extrinsics

__all__ = ["calibrate_app", "parse_board", "parse_pose"]

calibrate_app = typer.Typer(
    help="Calibrate the camera used for auto-labelling: intrinsics, extrinsics, show, check.",
    no_args_is_help=True,
)

BoardOption = Annotated[
    str, typer.Option("--board", help="Inner corners COLSxROWS, as OpenCV counts them, e.g. 9x6.")
]
SquareOption = Annotated[float, typer.Option("--square", help="Side of a board square (m).")]
OutOption = Annotated[
    Path, typer.Option("--out", help="Calibration file to write (JSON). " + REPLACED_FILE)
]
LaserHeightOption = Annotated[
    float | None,
    typer.Option("--laser-height", help="Height of the scan plane above the floor (m)."),
]


def parse_board(text: str) -> tuple[int, int]:
    """Return (cols, rows) of a ``COLSxROWS`` board string such as ``9x6``.

    Raises:
        ConfigError: If the text is not two whole numbers >= 2 joined by ``x``.
    """
    match = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
    if match is None or int(match[1]) < 2 or int(match[2]) < 2:
        msg = f"--board {text!r}: expected COLSxROWS inner corners of at least 2x2, e.g. 9x6"
        raise ConfigError(msg)
    return int(match[1]), int(match[2])


def parse_pose(text: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Return (rotation, translation) of an ``x,y,z,roll,pitch,yaw`` string (m, deg).

    Raises:
        ConfigError: If the text is not six finite comma-separated numbers.
    """
    import numpy as np

    from legdet.autolabel.calibration import rotation_rpy

    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != 6 or not np.isfinite(values).all():
        msg = f"--board-pose {text!r}: expected x,y,z,roll,pitch,yaw (m, deg), six numbers"
        raise ConfigError(msg)
    roll, pitch, yaw = np.radians(values[3:])
    return rotation_rpy(roll, pitch, yaw), np.array(values[:3])


def _positive(value: float, option: str, unit: str) -> float:
    import numpy as np

    if not np.isfinite(value) or value <= 0.0:
        msg = f"{option} {value!r}: expected a positive number ({unit})"
        raise ConfigError(msg)
    return value


def _describe(calibration: Calibration) -> Table:
    import numpy as np
    from rich.table import Table

    from legdet.sensors.camera import look_angles

    camera, extrinsics = calibration.camera, calibration.extrinsics
    k = camera.matrix
    table = Table("", "value", show_header=False)
    hfov = 2.0 * np.degrees(np.arctan2(camera.width / 2.0, k[0, 0]))
    vfov = 2.0 * np.degrees(np.arctan2(camera.height / 2.0, k[1, 1]))
    table.add_row("image", f"{camera.width} x {camera.height} px")
    table.add_row("fx, fy", f"{k[0, 0]:.2f}, {k[1, 1]:.2f} px")
    table.add_row("cx, cy", f"{k[0, 2]:.2f}, {k[1, 2]:.2f} px")
    table.add_row("field of view", f"{hfov:.1f} x {vfov:.1f} deg (pinhole)")
    names = ("k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6", "s1", "s2", "s3", "s4", "tx", "ty")
    table.add_row(
        "distortion",
        ", ".join(f"{n} {v:.5g}" for n, v in zip(names, camera.distortion, strict=False)),
    )
    error = calibration.reprojection_error_px
    table.add_row("intrinsic error", "not calibrated" if error is None else f"{error:.3f} px")
    x, y, z = extrinsics.camera_position
    yaw, pitch, roll = np.round(np.degrees(look_angles(extrinsics.rotation)), 2) + 0.0  # no -0.00
    table.add_row("camera position", f"x {x:.3f}, y {y:.3f}, z {z:.3f} m (laser frame)")
    table.add_row(
        "camera looks", f"yaw {yaw:.2f} (left), pitch {pitch:.2f} (down), roll {roll:.2f} deg"
    )
    error = calibration.extrinsic_error_px
    table.add_row(
        "extrinsic error",
        "not calibrated (placeholder or given)" if error is None else f"{error:.3f} px",
    )
    table.add_row("laser height", f"{calibration.laser_height_m:.3f} m")
    return table


@calibrate_app.command()
def intrinsics(
    images: Annotated[Path, typer.Option("--images", help="Folder of checkerboard images.")],
    board: BoardOption,
    square: SquareOption,
    out: OutOption,
    laser_height: LaserHeightOption = None,
    max_image_rms: Annotated[
        float | None,
        typer.Option(help="Reject images with a larger reprojection error and refit (px)."),
    ] = None,
    fit_k3: Annotated[bool, typer.Option("--fit-k3", help="Also fit k3 (many views).")] = False,
) -> None:
    """Calibrate the camera's intrinsics from checkerboard images; keeps OUT's extrinsics."""
    from rich.table import Table

    from legdet.autolabel.calibfile import read_calibration, write_calibration
    from legdet.autolabel.calibration import calibrate_intrinsics, image_files
    from legdet.sensors.camera import Calibration, Extrinsics, look_rotation

    cols_rows = parse_board(board)
    _positive(square, "--square", "m")
    if max_image_rms is not None:
        _positive(max_image_rms, "--max-image-rms", "px")
    previous = read_calibration(out) if out.exists() else None
    files = image_files(images)
    with console().status(f"calibrating from {len(files)} images"):
        result = calibrate_intrinsics(
            files, cols_rows, square, fix_k3=not fit_k3, max_image_rms_px=max_image_rms
        )
    table = Table(
        "image", "reprojection error (px)", title=f"{images}: {cols_rows[0]}x{cols_rows[1]} board"
    )
    for image in result.images:
        text = f"{image.rms_px:.3f}" if image.rms_px is not None else f"rejected: {image.rejected}"
        table.add_row(image.name, text)
    console().print(table)
    if previous is None:
        extrinsics = Extrinsics.from_mount((0.0, 0.0, 0.0), look_rotation())
        height = 0.3 if laser_height is None else laser_height
        calibration = Calibration(result.camera, extrinsics, height, result.rms_px)
        note = "extrinsics: placeholder (camera at the laser origin looking along x)"
    else:
        height = previous.laser_height_m if laser_height is None else laser_height
        calibration = Calibration(
            result.camera,
            previous.extrinsics,
            height,
            result.rms_px,
            previous.extrinsic_error_px,
        )
        note = f"extrinsics: kept from {out}"
    write_calibration(calibration, out)
    console().print(_describe(calibration))
    console().print(
        f"rms {result.rms_px:.3f} px over {len(result.used)} of {len(result.images)} images; "
        f"{note} -> {out}"
    )


def _from_correspondences(
    camera: Camera, path: Path, ransac: float | None
) -> tuple[Extrinsics, float, str]:
    """Fit the extrinsics to a correspondence CSV; returns them, the RMS error and a summary."""
    import numpy as np

    from legdet.autolabel.calibfile import read_correspondences
    from legdet.autolabel.calibration import extrinsics_from_correspondences
    from legdet.sensors.camera import Calibration

    points, pixels = read_correspondences(path)
    try:
        found, rms = extrinsics_from_correspondences(camera, points, pixels, ransac_px=ransac)
    except ConfigError as err:
        msg = f"{path}: {err}"
        raise ConfigError(msg) from err
    uv, _ = Calibration(camera, found).project(points)
    errors = np.linalg.norm(uv - pixels, axis=1)
    summary = (
        f"{len(points)} pairs in {path.name} (error per pair: median {np.median(errors):.3f} px, "
        f"max {errors.max():.3f} px"
    )
    if ransac is not None:
        summary += f"; {int((errors <= ransac).sum())} within {ransac:g} px"
    return found, rms, summary + ")"


@calibrate_app.command()
def extrinsics(
    calib: Annotated[Path, typer.Option("--calib", help="Calibration file with the intrinsics.")],
    out: OutOption,
    image: Annotated[
        Path | None, typer.Option("--image", help="Image of the board at --board-pose.")
    ] = None,
    board: Annotated[str | None, typer.Option("--board", help="Inner corners COLSxROWS.")] = None,
    square: Annotated[float | None, typer.Option("--square", help="Square side (m).")] = None,
    board_pose: Annotated[
        str | None,
        typer.Option(
            "--board-pose",
            help="Board frame in the laser frame: x,y,z,roll,pitch,yaw (m, deg; REP 103 "
            "fixed axes). Board origin: first inner corner; x along COLS, y along ROWS.",
        ),
    ] = None,
    correspondences: Annotated[
        Path | None,
        typer.Option(
            "--correspondences", help="CSV of laser points and their pixels: columns x,y,z,u,v."
        ),
    ] = None,
    ransac: Annotated[
        float | None,
        typer.Option(help="With --correspondences: RANSAC inlier threshold (px)."),
    ] = None,
    laser_height: LaserHeightOption = None,
) -> None:
    """Find the camera's pose relative to the laser: from a board at a known pose or from pairs."""
    import cv2
    import numpy as np

    from legdet.autolabel.calibfile import read_calibration, write_calibration
    from legdet.autolabel.calibration import extrinsics_from_board
    from legdet.sensors.camera import Calibration

    if laser_height is not None and (not np.isfinite(laser_height) or laser_height < 0.0):
        msg = f"--laser-height {laser_height!r}: expected a height >= 0 (m)"
        raise ConfigError(msg)
    board_options = (image, board, square, board_pose)
    if correspondences is not None:
        if any(v is not None for v in board_options):
            msg = "extrinsics: give --correspondences or --image/--board/--square/--board-pose"
            raise ConfigError(msg)
        previous = read_calibration(calib)
        found, rms, source = _from_correspondences(previous.camera, correspondences, ransac)
    else:
        if image is None or board is None or square is None or board_pose is None:
            msg = (
                "extrinsics: give --correspondences PAIRS.csv, or all of --image, --board, "
                "--square and --board-pose"
            )
            raise ConfigError(msg)
        cols_rows = parse_board(board)
        _positive(square, "--square", "m")
        pose = parse_pose(board_pose)
        previous = read_calibration(calib)
        picture = cv2.imread(str(image), cv2.IMREAD_GRAYSCALE)
        if picture is None:
            msg = f"{image}: cannot be read as an image"
            raise DataFileError(msg)
        try:
            found, rms = extrinsics_from_board(previous.camera, picture, cols_rows, square, pose)
        except ConfigError as err:
            msg = f"{image}: {err}"
            raise ConfigError(msg) from err
        source = f"a {cols_rows[0]}x{cols_rows[1]} board in {image.name}"
    camera = previous.camera
    height = previous.laser_height_m if laser_height is None else laser_height
    calibration = Calibration(camera, found, height, previous.reprojection_error_px, rms)
    write_calibration(calibration, out)
    console().print(_describe(calibration))
    console().print(f"extrinsics from {source}: rms {rms:.3f} px -> {out}")


@calibrate_app.command()
def show(
    calib: Annotated[Path, typer.Argument(help="Calibration file (JSON).")],
) -> None:
    """Show a calibration file: camera, field of view, camera pose, errors."""
    from legdet.autolabel.calibfile import read_calibration

    calibration = read_calibration(calib)
    console().print(f"[bold]{calib}[/bold]")
    console().print(_describe(calibration))


@calibrate_app.command()
def check(
    recording: Annotated[
        Path, typer.Argument(help="A labelling recording (a bag with images, or a folder).")
    ],
    calib: Annotated[Path, typer.Option("--calib", help="The calibration file to check.")],
    keypoints: Annotated[
        str, typer.Option("--keypoints", help="Keypoint backend: mediapipe, onnx or synthetic.")
    ] = "mediapipe",
    pose_model: Annotated[
        Path | None, typer.Option("--pose-model", help="ONNX COCO-17 pose model (for onnx).")
    ] = None,
    truth_calib: Annotated[
        Path | None,
        typer.Option(
            "--truth-calib",
            help="synthetic only: the camera the simulator's images were made with.",
        ),
    ] = None,
    scans: Annotated[
        int | None, typer.Option("--scans", min=1, help="Check at most this many pairs.")
    ] = None,
    overlays: Annotated[
        Path | None, typer.Option("--overlays", help="Folder for a PNG per pair checked.")
    ] = None,
    scan_topic: Annotated[str | None, typer.Option("--scan-topic")] = None,
    image_topic: Annotated[str | None, typer.Option("--image-topic")] = None,
    config_path: ConfigOption = None,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the synthetic backend.")] = 0,
) -> None:
    """Score a calibration on a recording: do its laser points fall on the people's legs?"""
    from itertools import islice

    from rich.table import Table

    from legdet.autolabel.backends import make_keypoint_detector
    from legdet.autolabel.calibfile import read_calibration
    from legdet.autolabel.check import check_calibration, check_rule_config
    from legdet.autolabel.recording import open_recording
    from legdet.config import load_config
    from legdet.io.outputs import check_output
    from legdet.plot.overlay import overlay_writer

    if keypoints == "synthetic" and truth_calib is None:
        msg = (
            "--keypoints synthetic needs --truth-calib: the simulator's keypoints must be seen "
            "with the camera that made the images, not with the calibration checked"
        )
        raise ConfigError(msg)
    if overlays is not None:
        check_output(overlays, [recording, calib, truth_calib, config_path], kind="folder")
    config = load_config(config_path)
    calibration = read_calibration(calib)
    rec = open_recording(
        recording,
        max_sync_s=config.autolabel.max_sync_s,
        scan_topic=scan_topic,
        image_topic=image_topic,
        cloud=config.pointcloud,
    )
    if rec.sync.n_pairs == 0:
        msg = f"{recording}: no scan has an image to check with ({rec.describe_stamps()})"
        raise DataFileError(msg)
    detector = make_keypoint_detector(
        keypoints,
        calibration=read_calibration(truth_calib) if truth_calib else calibration,
        config=config.autolabel,
        model_path=pose_model,
        seed=seed,
    )
    draw = (
        None
        if overlays is None
        else overlay_writer(overlays, calibration, check_rule_config(config.autolabel))
    )
    try:
        with console().status("checking the calibration"):
            result = check_calibration(
                islice(rec.pairs(), scans), detector, calibration, config, on_frame=draw
            )
    finally:
        close = getattr(detector, "close", None)
        if callable(close):
            close()
    table = Table("count", "value", title=f"calibration check: {calib.name}")
    bias_u, bias_v = result.bias_m
    for name, value in (
        ("pairs checked", f"{result.frames:,}"),
        ("people found", f"{result.people:,}"),
        ("legs found", f"{result.legs:,}"),
        ("legs with a segment within 0.5 m", f"{result.matched:,}"),
        ("median offset across / along the image (m)", f"{bias_u:+.3f} / {bias_v:+.3f}"),
        ("score: length of the median offset (m)", f"{result.score_m:.3f}"),
        (
            f"legs within max_leg_distance_m ({result.max_leg_distance_m:g} m)",
            f"{100.0 * result.within_share:.0f}%",
        ),
    ):
        table.add_row(name, value)
    console().print(table)
    limit = config.autolabel.check_max_bias_m
    if result.matched == 0:
        verdict = "no leg has a segment near it: the calibration is far off (or nobody is seen)"
    elif result.score_m <= limit:
        verdict = f"good: the laser points fall on the legs (score within {limit:g} m)"
    else:
        verdict = (
            f"WRONG: the laser points lie {result.score_m:.3f} m off the legs (more than "
            f"{limit:g} m); check the extrinsics (the sign of the translation, the angles)"
        )
    console().print(verdict + (f"; overlays -> {overlays}" if overlays is not None else ""))
