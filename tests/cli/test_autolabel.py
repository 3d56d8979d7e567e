"""``legdet autolabel`` end to end: a simulated bag with a camera, labelled and then trained on."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
from typer.testing import CliRunner

from legdet.autolabel.calibfile import write_calibration
from legdet.cli.main import app, main
from legdet.config import SimConfig
from legdet.errors import DataFileError
from legdet.io.files import write_scan_file
from legdet.io.outputs import claim_output
from legdet.io.tables import read_feature_table
from legdet.sim.camera import sim_calibration
from legdet.sim.export import write_recording_bag
from legdet.sim.scenarios import make_scenario
from legdet.sim.simulate import simulate

runner = CliRunner()


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """A ROS 1 bag of a simulated room with camera images and true keypoints, and its camera."""
    folder = tmp_path_factory.mktemp("sim")
    bag = folder / "random.bag"
    rec = simulate(make_scenario("random", 0, 24), SimConfig())
    write_recording_bag(rec, bag, "ros1", camera=sim_calibration(), frame_drop=0.1, seed=5)
    calib = write_calibration(sim_calibration(), folder / "camera.json")
    return bag, calib


@pytest.fixture(scope="module")
def labelled(
    recording: tuple[Path, Path], tmp_path_factory: pytest.TempPathFactory
) -> tuple[Path, Path, str]:
    bag, calib = recording
    folder = tmp_path_factory.mktemp("out")
    out, overlays = folder / "labelled.parquet", folder / "overlays"
    args = [
        "autolabel",
        str(bag),
        "--calib",
        str(calib),
        "--out",
        str(out),
        "--overlays",
        str(overlays),
        "--keypoints",
        "synthetic",
        "--seed",
        "3",
    ]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    return out, overlays, result.output


def test_autolabel_writes_a_labelled_table_overlays_and_a_summary(
    labelled: tuple[Path, Path, str],
) -> None:
    out, overlays, output = labelled
    table = read_feature_table(out)
    assert (table.label == 1).sum() > 0
    assert (table.label == 0).sum() > 0
    stats = json.loads(table.metadata["autolabel.stats"])
    assert stats["scans"] == 24
    assert stats["pairs"] + stats["unmatched_scans"] == 24
    assert len(list(overlays.glob("*.png"))) == stats["pairs"]
    for line in ("matched pairs", "unmatched scans", "unmatched images", "legs (1)"):
        assert line in output
    assert table.metadata["autolabel.backend"] == "synthetic"
    assert table.metadata["autolabel.calibration_file"].endswith("camera.json")


def test_legdet_train_takes_the_output(labelled: tuple[Path, Path, str], tmp_path: Path) -> None:
    out, _, _ = labelled
    args = ["train", str(out), "--out", str(tmp_path / "train"), "--models", "xgboost", "--quick"]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert (tmp_path / "train" / "models" / "xgboost.legdet.onnx").is_file()


def test_a_second_run_over_the_same_output_writes_the_same_table(
    recording: tuple[Path, Path], labelled: tuple[Path, Path, str], tmp_path: Path
) -> None:
    bag, calib = recording
    out = tmp_path / "again.parquet"
    args = ["autolabel", str(bag), "--calib", str(calib), "--out", str(out)]
    result = runner.invoke(app, [*args, "--keypoints", "synthetic", "--seed", "3"])
    assert result.exit_code == 0, result.output
    np.testing.assert_array_equal(
        read_feature_table(out).label, read_feature_table(labelled[0]).label
    )


def test_errors_are_one_line(
    recording: tuple[Path, Path],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    bag, calib = recording
    out = str(tmp_path / "x.parquet")
    cases = [
        (["--keypoints", "nope"], "nope"),
        (["--keypoints", "synthetic", "--image-topic", "/scan"], "image topic '/scan'"),
        (["--keypoints", "onnx"], "needs a pose model file"),
    ]
    for extra, message in cases:
        argv = ["legdet", "autolabel", str(bag), "--calib", str(calib), "--out", out, *extra]
        monkeypatch.setattr(sys, "argv", argv)
        with pytest.raises(SystemExit) as done:
            main()
        assert done.value.code == 1
        err = capsys.readouterr().err.strip()
        assert err.startswith("error: ")
        assert message in err
        assert "Traceback" not in err


def test_the_synthetic_backend_needs_the_simulators_truth(
    recording: tuple[Path, Path], tmp_path: Path
) -> None:
    _, calib = recording
    folder = tmp_path / "real"
    (folder / "images").mkdir(parents=True)
    rec = simulate(make_scenario("single", 0, 2), SimConfig())
    write_scan_file(folder / "scans.npz", rec.scans())
    for stamp in rec.stamp:
        cv2.imwrite(str(folder / "images" / f"{stamp:.3f}.png"), np.zeros((480, 640, 3), np.uint8))
    args = ["autolabel", str(folder), "--calib", str(calib), "--out", str(tmp_path / "o.parquet")]
    result = runner.invoke(app, [*args, "--keypoints", "synthetic"])
    assert result.exit_code != 0
    assert "no true knees and ankles" in str(result.exception)


def test_a_second_run_on_the_same_out_is_refused(
    recording: tuple[Path, Path], tmp_path: Path
) -> None:
    bag, calib = recording
    out = tmp_path / "x.parquet"
    args = ["autolabel", str(bag), "--calib", str(calib), "--keypoints", "synthetic"]
    with claim_output(out):  # the first run holds it
        result = runner.invoke(app, [*args, "--out", str(out)])
    assert isinstance(result.exception, DataFileError)
    assert str(result.exception).startswith(f"{out}: another legdet run is writing it")
    assert list(tmp_path.iterdir()) == []  # no OUT.parts/, no lock left
    result = runner.invoke(app, [*args, "--out", str(bag)])
    assert str(result.exception) == f"{bag}: cannot write suffix '.bag'; expected .parquet"
    result = runner.invoke(
        app, [*args, "--out", str(tmp_path / "o.parquet"), "--overlays", str(bag.parent)]
    )
    assert "holds the input" in str(result.exception)


@pytest.mark.parametrize("form", ["laserscan", "pointcloud2", "ply"])
def test_each_recording_form_auto_labels_from_the_readme_commands(
    tmp_path: Path, form: str
) -> None:
    """A LaserScan bag, a PointCloud2 bag and numbered .ply clouds with numbered images."""
    sim = tmp_path / "sim"
    simulate_args = ["simulate", "--scenario", "group", "--scans", "6", "--camera"]
    made = runner.invoke(app, [*simulate_args, "--scans-as", form, "--out", str(sim)])
    assert made.exit_code == 0, made.output
    source = sim / ("group_frames" if form == "ply" else "group_bag")
    out = tmp_path / "labelled.parquet"
    args = ["autolabel", str(source), "--calib", str(sim / "group_calibration.json")]
    result = runner.invoke(app, [*args, "--keypoints", "synthetic", "--out", str(out)])
    assert result.exit_code == 0, result.output
    table = read_feature_table(out)
    assert sorted(set(table.scan_index.tolist())) == list(range(6))
    assert int(np.sum(table.label == 1)) > 4
