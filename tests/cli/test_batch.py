"""Many recordings per command (--out-dir), run in-process on a loopback Dask cluster."""

from __future__ import annotations

import json
import logging
import shutil
import subprocess
import sys
import textwrap
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from legdet.autolabel.calibfile import write_calibration
from legdet.cli.main import app
from legdet.config import SimConfig
from legdet.io import write_scan_file, write_scans
from legdet.io.outputs import claim_output
from legdet.io.tables import read_feature_table
from legdet.model.default import simulator_model_path
from legdet.sensors.laser import Scan, sensor
from legdet.sim.camera import sim_calibration
from legdet.sim.export import write_recording_bag
from legdet.sim.scenarios import make_scenario
from legdet.sim.simulate import simulate

pytest.importorskip("distributed", reason="the cluster extra (dask distributed) is not installed")
from distributed import LocalCluster

runner = CliRunner()


@pytest.fixture(scope="module")
def scheduler() -> Iterator[str]:
    """A LocalCluster of two worker threads on loopback (TCP): its scheduler's address."""
    with LocalCluster(  # type: ignore[no-untyped-call]
        n_workers=2,
        threads_per_worker=1,
        processes=False,
        protocol="tcp",
        host="127.0.0.1",
        dashboard_address=None,
        silence_logs=logging.ERROR,
    ) as cluster:
        yield str(cluster.scheduler_address)


def _scans(n: int) -> list[Scan]:
    spec = sensor("sick_lms200")
    scans = []
    for k in range(n):
        ranges = np.full(spec.n_beams, 5.0, np.float32)
        ranges[100:112] = 2.0
        ranges[200 + k : 206 + k] = 3.0
        scans.append(spec.make_scan(ranges, stamp=float(k)))
    return scans


@pytest.fixture
def bags(tmp_path: Path) -> list[Path]:
    """Two bags (3 and 4 scans, 5 segments a scan) and a damaged one between them."""
    first, second = tmp_path / "in" / "first.bag", tmp_path / "in" / "second.bag"
    first.parent.mkdir()
    write_scans(first, _scans(3), topic="/scan")
    write_scans(second, _scans(4), topic="/scan")
    broken = tmp_path / "in" / "broken.bag"
    broken.write_bytes(b"#ROSBAG V2.0\n" + bytes(range(256)))
    return [first, broken, second]


def test_extract_writes_one_table_per_recording_and_reports_the_failure(
    scheduler: str, bags: list[Path], tmp_path: Path
) -> None:
    out = tmp_path / "features"
    args = ["extract", *map(str, bags), "--out-dir", str(out), "--scheduler", scheduler]
    result = runner.invoke(app, args)
    assert result.exit_code == 1, result.output  # some failed
    assert sorted(p.name for p in out.iterdir()) == ["first.parquet", "second.parquet"]
    assert read_feature_table(out / "first.parquet").n_rows == 15
    assert read_feature_table(out / "second.parquet").n_rows == 20
    assert set(read_feature_table(out / "second.parquet").recording) == {"second.bag"}
    assert f"error: {bags[1]}" in result.stderr
    assert f"-> {out / 'first.parquet'}" in result.stdout
    assert "3 recordings: 2 written, 1 failed" in result.stdout


def test_extract_of_good_recordings_exits_0(
    scheduler: str, bags: list[Path], tmp_path: Path
) -> None:
    out = tmp_path / "features"
    csv = tmp_path / "in" / "scans.csv"
    write_scan_file(csv, _scans(2))
    args = ["extract", str(bags[0]), str(csv), "--out-dir", str(out), "--scheduler", scheduler]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert read_feature_table(out / "scans.parquet").n_rows == 10
    assert "2 recordings: 2 written, 0 failed" in result.stdout


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ([], "give --out FILE (one input) or --out-dir DIR (one output per input); got neither"),
        (["--out", "x.parquet", "--out-dir", "d"], "got both"),
        (["--out", "x.parquet"], "3 inputs and --out x.parquet: write one output per input"),
    ],
)
def test_extract_needs_one_output_option(
    bags: list[Path], options: list[str], message: str
) -> None:
    result = runner.invoke(app, ["extract", *map(str, bags), *options])
    assert result.exit_code != 0
    assert message in str(result.exception)


def test_two_recordings_of_one_name_are_refused_before_any_work(
    scheduler: str, bags: list[Path], tmp_path: Path
) -> None:
    twin = tmp_path / "other" / "first.bag"
    twin.parent.mkdir()
    shutil.copy(bags[0], twin)
    out = tmp_path / "features"
    args = ["extract", str(bags[0]), str(twin), "--out-dir", str(out), "--scheduler", scheduler]
    result = runner.invoke(app, args)
    assert result.exit_code != 0
    assert f"both {bags[0]} and {twin} would be written there" in str(result.exception)
    assert not out.exists()


def test_an_output_another_run_holds_is_refused_before_any_work(
    scheduler: str, bags: list[Path], tmp_path: Path
) -> None:
    out = tmp_path / "features"
    args = ["extract", str(bags[0]), str(bags[2]), "--out-dir", str(out), "--scheduler", scheduler]
    with claim_output(out / "second.parquet"):
        result = runner.invoke(app, args)
    assert result.exit_code != 0
    assert "another legdet run is writing it" in str(result.exception)
    assert not (out / "first.parquet").exists()


def test_an_output_over_an_input_is_refused(scheduler: str, tmp_path: Path) -> None:
    folder = tmp_path / "in"
    folder.mkdir()
    bag = folder / "run.bag"
    write_scans(bag, _scans(2), topic="/scan")
    other = folder / "other.csv"
    write_scan_file(other, _scans(2))
    args = ["detect", str(bag), str(other), "--out-dir", str(folder), "--format", "bag"]
    result = runner.invoke(app, [*args, "--scheduler", scheduler])
    assert result.exit_code != 0
    assert "the output is the input" in str(result.exception)


def test_label_writes_one_table_per_bag_or_one_of_all(
    scheduler: str, bags: list[Path], tmp_path: Path
) -> None:
    good = [str(bags[0]), str(bags[2])]
    out = tmp_path / "labels"
    args = ["label", *good, "--negative", "--out-dir", str(out), "--scheduler", scheduler]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    tables = [read_feature_table(out / f"{n}.parquet") for n in ("first", "second")]
    assert [t.n_rows for t in tables] == [15, 20]
    assert all((t.label == 0).all() for t in tables)
    # --out keeps one table of all the bags, as before
    single = tmp_path / "all.parquet"
    result = runner.invoke(app, ["label", *good, "--negative", "--out", str(single)])
    assert result.exit_code == 0, result.output
    assert read_feature_table(single).n_rows == 35
    assert "35 segments: 0 legs, 35 not legs, 0 unknown" in result.output


def test_detect_writes_one_output_per_recording_in_the_format_asked(
    scheduler: str, bags: list[Path], tmp_path: Path
) -> None:
    good = [str(bags[0]), str(bags[2])]
    out = tmp_path / "people"
    args = ["detect", *good, "--out-dir", str(out), "--scheduler", scheduler]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    lines = (out / "second.jsonl").read_text(encoding="utf-8").splitlines()
    assert len(lines) == 4
    assert [json.loads(line)["scan_index"] for line in lines] == [0, 1, 2, 3]
    assert len((out / "first.jsonl").read_text(encoding="utf-8").splitlines()) == 3
    result = runner.invoke(app, [*args[:-2], "--format", "csv", "--scheduler", scheduler])
    assert result.exit_code == 0, result.output
    assert (out / "first.csv").is_file()
    result = runner.invoke(app, ["detect", *good, "--out-dir", str(out), "--format", "png"])
    assert result.exit_code != 0
    assert "--format 'png': expected one of jsonl, csv, bag, mcap, ros2" in str(result.exception)


def test_autolabel_labels_each_recording_with_overlays_of_its_own(
    scheduler: str, tmp_path: Path
) -> None:
    folder = tmp_path / "sim"
    folder.mkdir()
    rec = simulate(make_scenario("random", 0, 12), SimConfig())
    first = folder / "a.bag"
    write_recording_bag(rec, first, "ros1", camera=sim_calibration(), seed=5)
    second = shutil.copy(first, folder / "b.bag")
    calib = write_calibration(sim_calibration(), folder / "camera.json")
    out, overlays = tmp_path / "labelled", tmp_path / "overlays"
    args = ["autolabel", str(first), str(second), "--calib", str(calib), "--out-dir", str(out)]
    args += ["--overlays", str(overlays), "--keypoints", "synthetic", "--scheduler", scheduler]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    tables = [read_feature_table(out / f"{n}.parquet") for n in ("a", "b")]
    assert tables[0].n_rows == tables[1].n_rows > 0
    assert (tables[0].label == 1).any()
    assert sorted(p.name for p in overlays.iterdir()) == ["a", "b"]
    assert any((overlays / "a").glob("*.png"))


def test_the_default_is_a_local_cluster_of_processes(bags: list[Path], tmp_path: Path) -> None:
    out = tmp_path / "features"
    args = ["extract", str(bags[0]), str(bags[2]), "--out-dir", str(out), "--workers", "1"]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert [read_feature_table(out / f"{n}.parquet").n_rows for n in ("first", "second")] == [
        15,
        20,
    ]


def test_one_recording_never_loads_dask(bags: list[Path], tmp_path: Path) -> None:
    script = textwrap.dedent(
        f"""
        import sys
        from legdet.cli.main import app
        for args in (["--out", {str(tmp_path / "one.parquet")!r}],
                     ["--out-dir", {str(tmp_path / "dir")!r}]):
            try:
                app(["extract", {str(bags[0])!r}, *args], standalone_mode=False)
            except SystemExit as exit:
                assert not exit.code, exit.code
        names = ("dask", "distributed")
        print("loaded:", sorted(m for m in sys.modules if m.split(".")[0] in names))
        """
    )
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=300, check=False
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert "loaded: []" in done.stdout
    assert read_feature_table(tmp_path / "dir" / "first.parquet").n_rows == 15


def _two_laser_bag(path: Path) -> Path:
    """A bag of two lasers, /front and /rear (frames front and rear), 3 scans each."""
    import dataclasses
    from functools import partial

    from legdet.io.bags import BagTopic, laserscan_message, scan_stamp_ns, write_bag

    topics = []
    for name in ("front", "rear"):
        scans = [dataclasses.replace(s, frame_id=name) for s in _scans(3)]
        stamps = [scan_stamp_ns(s, path, k) for k, s in enumerate(scans)]
        messages = (
            (t, partial(laserscan_message, scan=s, stamp_ns=t))
            for s, t in zip(scans, stamps, strict=True)
        )
        topics.append(BagTopic(f"/{name}", "sensor_msgs/msg/LaserScan", messages))
    write_bag(path, topics, "ros1")
    return path


def test_detect_out_dir_reads_each_recording_with_the_frame_given(
    scheduler: str, robot_bag: Path, bags: list[Path], tmp_path: Path
) -> None:
    copies = [shutil.copy(robot_bag, tmp_path / f"{name}.bag") for name in ("a", "b")]
    options = ["--model", str(simulator_model_path()), "--frame", "odom"]
    single = tmp_path / "single.jsonl"
    result = runner.invoke(app, ["detect", str(robot_bag), *options, "--out", str(single)])
    assert result.exit_code == 0, result.output
    out = tmp_path / "people"
    args = ["detect", *map(str, [*copies, bags[0]]), *options, "--out-dir", str(out)]
    result = runner.invoke(app, [*args, "--scheduler", scheduler])
    assert result.exit_code == 1, result.output  # first.bag has no odometry: its own failure
    expected = single.read_text(encoding="utf-8")
    assert '"frame_id": "odom"' in expected
    assert (out / "a.jsonl").read_text(encoding="utf-8") == expected
    assert (out / "b.jsonl").read_text(encoding="utf-8") == expected
    assert not (out / "first.jsonl").exists()
    assert "no transforms to put outputs in frame 'odom'" in result.stderr
    assert "3 recordings: 2 written, 1 failed" in result.stdout


def test_detect_out_dir_checks_the_stream_options_before_any_work(
    bags: list[Path], tmp_path: Path
) -> None:
    out = tmp_path / "people"
    good = [str(bags[0]), str(bags[2])]
    for options, message in (
        (["--topic", "/scan", "--topic", "/rear"], "are joined in one frame: name it"),
        (["--topic", "/scan", "--topic", "/scan", "--frame", "base"], "a topic is given twice"),
        (["--static-poses", str(bags[0])], "--static-poses gives transforms into a --frame"),
        (["--fov", "45,-45"], "expected LOW,HIGH in degrees"),
    ):
        result = runner.invoke(app, ["detect", *good, *options, "--out-dir", str(out)])
        assert result.exit_code == 2, result.output
        assert message in " ".join(result.output.replace("│", " ").split())
        assert not out.exists()


def test_detect_out_dir_with_every_topic_reads_each_recording_s_own(
    scheduler: str, bags: list[Path], tmp_path: Path
) -> None:
    two = _two_laser_bag(tmp_path / "in" / "two.bag")
    out = tmp_path / "people"
    args = ["detect", str(bags[0]), str(two), "--topic", "all", "--out-dir", str(out)]
    result = runner.invoke(app, [*args, "--scheduler", scheduler])
    assert result.exit_code == 1, result.output
    assert len((out / "first.jsonl").read_text(encoding="utf-8").splitlines()) == 3
    assert not (out / "two.jsonl").exists()
    error = " ".join(result.stderr.split())
    assert f"error: {two}: --frame: 2 lasers (/front, /rear) are joined in one frame" in error
    poses = tmp_path / "lasers.toml"
    poses.write_text(
        '[front]\nparent = "base"\n[rear]\nparent = "base"\nyaw_deg = 180\n'
        '[laser]\nparent = "base"\n',  # first.bag's one laser
        encoding="utf-8",
    )
    frame = ["--frame", "base", "--static-poses", str(poses)]
    result = runner.invoke(app, [*args, *frame, "--scheduler", scheduler])
    assert result.exit_code == 0, result.output
    assert "lasers joined in 'base'" in " ".join(result.stdout.split())
    assert len((out / "two.jsonl").read_text(encoding="utf-8").splitlines()) == 3
