"""The legdet command line, run in-process as a user would."""

from __future__ import annotations

import io
import json
import os
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from legdet.cli.main import app, main
from legdet.errors import ConfigError, DataFileError
from legdet.features.registry import features_markdown
from legdet.io import write_cloud_file, write_scan_file, write_scans
from legdet.io.outputs import claim_output
from legdet.io.tables import read_feature_table
from legdet.sensors.laser import Scan, sensor

runner = CliRunner()
REPO = Path(__file__).resolve().parents[2]
LEG_TRACKER = REPO.parent / "shared" / "data" / "leg_tracker"


def _scans(n: int = 4) -> list[Scan]:
    spec = sensor("sick_lms200")
    scans = []
    for k in range(n):
        ranges = np.full(spec.n_beams, 5.0, np.float32)
        ranges[100:112] = 2.0  # an object in front of the wall
        ranges[200 + k : 206 + k] = 3.0
        scans.append(spec.make_scan(ranges, stamp=float(k)))
    return scans


@pytest.fixture
def bag(tmp_path: Path) -> Path:
    path = tmp_path / "run.bag"
    write_scans(path, _scans(), topic="/scan")
    return path


def test_sensors_lists_the_presets() -> None:
    result = runner.invoke(app, ["sensors"])
    assert result.exit_code == 0, result.output
    for name in ("sick_lms200", "hokuyo_utm30lx", "rplidar_a2"):
        assert name in result.output
    assert "-90.0..90.0" in result.output


def test_info_describes_a_bag(bag: Path) -> None:
    result = runner.invoke(app, ["info", str(bag)])
    assert result.exit_code == 0, result.output
    assert "scan topics: /scan" in result.output
    assert "4 scans, 361 beams" in result.output


def test_segment_summarises(bag: Path) -> None:
    result = runner.invoke(app, ["segment", str(bag), "--jump-distance", "0.2"])
    assert result.exit_code == 0, result.output
    # wall, object, wall, object, wall
    assert "4 scans, 20 segments (5.0 per scan" in result.output
    assert "range limit: the scanner's range_max" in result.output


def test_segment_reports_what_its_range_limit_drops(bag: Path, tmp_path: Path) -> None:
    config = tmp_path / "near.toml"
    config.write_text("[segment]\nrange_max_m = 2.5\n")  # keeps the object at 2 m only
    args = ["segment", str(bag), "--jump-distance", "0.2", "--config", str(config)]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "4 scans, 4 segments" in result.output
    assert "range limit: segment.range_max_m = 2.5 m (the scanner's range_max: 8 m); 16 " in (
        result.output.replace("\n", " ")
    )
    wide = tmp_path / "wide.toml"
    wide.write_text("[segment]\nrange_max_m = 1000.0\n")
    result = runner.invoke(app, ["segment", str(bag), "--config", str(wide)])
    assert result.exit_code == 0, result.output
    assert "range limit: segment.range_max_m = 1000 m" in result.output


def test_extract_writes_a_feature_table(bag: Path, tmp_path: Path) -> None:
    out = tmp_path / "f.parquet"
    result = runner.invoke(app, ["extract", str(bag), "--out", str(out), "--features", "leigh"])
    assert result.exit_code == 0, result.output
    table = read_feature_table(out)
    assert table.feature_set == "leigh"
    assert len(table.columns) == 17
    assert table.n_rows == 20
    assert set(table.scan_index.tolist()) == {0, 1, 2, 3}
    assert (table.label == -1).all()


def test_wrong_topic_is_a_clear_error(bag: Path) -> None:
    result = runner.invoke(app, ["segment", str(bag), "--topic", "/scna"])
    assert isinstance(result.exception, DataFileError)
    assert "no topic '/scna'" in str(result.exception)
    assert "/scan" in str(result.exception)


def test_main_prints_one_line_and_exits_1(
    bag: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr(sys, "argv", ["legdet", "segment", str(bag), "--topic", "/scna"])
    with pytest.raises(SystemExit) as done:
        main()
    assert done.value.code == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ")
    assert "no topic '/scna'" in err
    assert "Traceback" not in err


def test_bad_config_value_is_a_clear_error(bag: Path, tmp_path: Path) -> None:
    config = tmp_path / "bad.toml"
    config.write_text("[segment]\njump_distance_m = -1\n")
    result = runner.invoke(app, ["segment", str(bag), "--config", str(config)])
    assert result.exception is not None
    assert "jump_distance_m" in str(result.exception)
    assert str(config) in str(result.exception)


def test_feature_sets_lists_definitions() -> None:
    result = runner.invoke(app, ["feature-sets", "paper"])
    assert result.exit_code == 0, result.output
    for column in ("depth", "radius", "angles", "n_points"):
        assert column in result.output


def test_docs_page_matches_the_registry() -> None:
    page = (REPO / "docs" / "features.md").read_text(encoding="utf-8")
    assert page == features_markdown(), "run: legdet feature-sets --markdown > docs/features.md"


def test_bench_core_json_runs_both_implementations() -> None:
    result = runner.invoke(app, ["bench", "core", "--scans", "5", "--repeats", "1", "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    assert data["beams"] == 361
    assert data["segments_per_scan"] > 5
    assert data["legdet"]["median_us"] > 0
    assert data["reference"]["median_us"] > 0
    assert data["machine"]["cores"]


def test_reproduce_writes_report_and_tables(tmp_path: Path) -> None:
    out = tmp_path / "rep"
    result = runner.invoke(app, ["reproduce", "--out", str(out), "--scale", "0.01", "--quick"])
    assert result.exit_code == 0, result.output
    report = (out / "report.md").read_text(encoding="utf-8")
    assert "| scans | segments |" in report
    assert "mean inscribed angle" in report
    paper = read_feature_table(out / "features_paper.parquet")
    leigh = read_feature_table(out / "features_leigh.parquet")
    assert paper.n_rows == leigh.n_rows > 100
    assert (paper.label == 1).sum() > 10
    assert (paper.label == 0).sum() > 10
    assert np.array_equal(paper.label, leigh.label)


@pytest.mark.skipif(not LEG_TRACKER.is_dir(), reason="needs ../shared/data/leg_tracker")
def test_extract_real_bag(tmp_path: Path) -> None:
    out = tmp_path / "p2.parquet"
    bag = LEG_TRACKER / "positive_2_extracted.bag"
    result = runner.invoke(
        app, ["extract", str(bag), "--topic", "/training_scan", "--out", str(out)]
    )
    assert result.exit_code == 0, result.output
    table = read_feature_table(out)
    assert table.scan_index.max() == 82  # 83 scans
    assert table.n_rows > 83
    assert np.isfinite(table.values).all()


@pytest.mark.skipif(not LEG_TRACKER.is_dir(), reason="needs ../shared/data/leg_tracker")
def test_label_real_bags_and_evaluate_the_default_model(tmp_path: Path) -> None:
    legs = tmp_path / "legs.parquet"
    result = runner.invoke(
        app,
        [
            "label",
            str(LEG_TRACKER / "positive_2_extracted.bag"),
            "--topic",
            "/training_scan",
            "--positions",
            "/leg_cluster_positions",
            "--features",
            "surround",  # the default model's set
            "--out",
            str(legs),
        ],
    )
    assert result.exit_code == 0, result.output
    table = read_feature_table(legs)
    assert 100 < int((table.label == 1).sum()) < 400
    assert not (table.label == 0).any()  # unmatched segments are unknown, not negatives
    negatives = tmp_path / "neg.parquet"
    result = runner.invoke(
        app,
        [
            "label",
            str(LEG_TRACKER / "negative_2.bag"),
            "--topic",
            "/left_scan",
            "--negative",
            "--features",
            "surround",
            "--out",
            str(negatives),
        ],
    )
    assert result.exit_code == 0, result.output
    assert (read_feature_table(negatives).label == 0).all()
    result = runner.invoke(app, ["evaluate", "default", str(legs), str(negatives)])
    assert result.exit_code == 0, result.output
    assert "natural" in result.output
    assert "balanced" in result.output


def test_label_needs_positions_or_negative(bag: Path, tmp_path: Path) -> None:
    result = runner.invoke(app, ["label", str(bag), "--out", str(tmp_path / "x.parquet")])
    assert result.exception is not None
    assert "--positions TOPIC" in str(result.exception)


def test_label_background_writes_the_table(tmp_path: Path) -> None:
    from legdet.config import Config
    from legdet.sim.people import sample_walking
    from legdet.sim.simulate import RobotPath, Scenario, simulate
    from legdet.sim.world import ObjectClass, World

    def recording(robot: RobotPath, n_scans: int) -> list[Scan]:
        room = World.polygon([[-4, -3], [4, -3], [4, 3], [-4, 3]], 1, ObjectClass.WALL)
        loop = np.array([[-1.5, -1.5], [2.0, -1.5], [2.0, 1.5], [-1.5, 1.5]])
        crowd = sample_walking(np.random.default_rng(3), [loop], 1.1, first_id=0)
        spec = Scenario("static", 3, room, crowd, robot, "sick_lms200", n_scans, 0.1)
        return simulate(spec, Config().sim).scans()

    bag = tmp_path / "standing.bag"
    write_scans(bag, recording(RobotPath(np.array([[-3.5, 0.0]])), 150), topic="/scan")
    out = tmp_path / "labels.parquet"
    result = runner.invoke(app, ["label", str(bag), "--background", "--out", str(out)])
    assert result.exit_code == 0, result.output
    table = read_feature_table(out)
    assert (table.label == 1).sum() > 0
    assert (table.label == 0).sum() > 0
    assert "background" in table.metadata["labels"]
    assert "legs" in result.output
    moving = tmp_path / "moving.bag"
    robot = RobotPath(np.array([[-3.0, -2.0], [2.0, 1.5]]), speed=0.6, loop=False)
    write_scans(moving, recording(robot, 40), topic="/scan")
    result = runner.invoke(app, ["label", str(moving), "--background", "--out", str(out)])
    assert result.exception is not None
    assert f"{moving}:/scan: the scanner moves" in str(result.exception)


def test_label_modes_exclude_each_other(bag: Path, tmp_path: Path) -> None:
    out = str(tmp_path / "x.parquet")
    result = runner.invoke(app, ["label", str(bag), "--negative", "--background", "--out", out])
    assert result.exception is not None
    assert "exactly one of --positions TOPIC" in str(result.exception)
    assert "got --negative and --background" in str(result.exception)


def _listing(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


@pytest.mark.parametrize(
    "command",
    [
        ["extract", "{bag}", "--out", "{bag}"],
        ["extract", "{csv}", "--out", "{csv}"],
        ["label", "{bag}", "--negative", "--out", "{bag}"],
        ["detect", "{bag}", "--out", "{bag}"],
        ["detect", "{csv}", "--out", "{csv}"],
        ["track", "{bag}", "--out", "{folder}/./run.bag"],
        ["train", "{bag}", "--out", "{folder}"],
        ["simulate", "--scans", "2", "--config", "{config}", "--out", "{folder}"],
        ["plot", "map", "--scenario", "single", "--config", "{config}", "--out", "{config}.png"],
    ],
)
def test_an_output_never_replaces_an_input(command: list[str], bag: Path, tmp_path: Path) -> None:
    csv = tmp_path / "scans.csv"
    write_scan_file(csv, _scans(2))
    config = tmp_path / "c.toml"
    config.write_text("")
    (tmp_path / "c.toml.png").symlink_to(config)  # a link to the input is the input
    before = _listing(tmp_path)
    names = {"bag": bag, "csv": csv, "folder": tmp_path, "config": config}
    argv = [part.format(**names) for part in command]
    result = runner.invoke(app, argv)
    assert isinstance(result.exception, DataFileError), result.output
    assert "input" in str(result.exception) or "suffix" in str(result.exception)
    assert _listing(tmp_path) == before  # inputs untouched, nothing left behind


def test_main_refuses_an_output_over_its_input_in_one_line(
    bag: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr(sys, "argv", ["legdet", "label", str(bag), "--negative", "--out", str(bag)])
    data = bag.read_bytes()
    with pytest.raises(SystemExit) as done:
        main()
    assert done.value.code == 1
    err = capsys.readouterr().err.strip()
    assert err == f"error: {bag}: cannot write suffix '.bag'; expected .parquet"
    assert bag.read_bytes() == data


def test_a_second_writer_of_the_same_output_is_refused(bag: Path, tmp_path: Path) -> None:
    out = tmp_path / "f.parquet"
    with claim_output(out):  # another run writes it now
        result = runner.invoke(app, ["extract", str(bag), "--out", str(out)])
    assert isinstance(result.exception, DataFileError)
    assert str(result.exception).startswith(f"{out}: another legdet run is writing it")
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.bag"]


def test_segment_without_segments_is_one_line(tmp_path: Path) -> None:
    scans = tmp_path / "nan.csv"
    spec = sensor("sick_lms200")
    write_scan_file(scans, [spec.make_scan(np.full(spec.n_beams, np.nan, np.float32))] * 2)
    result = runner.invoke(app, ["segment", str(scans)])
    assert isinstance(result.exception, DataFileError)
    assert str(result.exception).startswith(f"{scans}: 2 scans but no segments")


@pytest.mark.parametrize(
    ("option", "value", "expected"),
    [
        ("--scans", "0", "scans 0; expected 1 to 100,000 scans"),
        ("--scans", "-5", "scans -5; expected 1 to 100,000 scans"),
        ("--scans", "1000000000000", "expected 1 to 100,000 scans"),
        ("--seed", "-1", "seed -1; expected 0 to"),
    ],
)
def test_simulate_refuses_bad_counts_and_seeds(
    option: str, value: str, expected: str, tmp_path: Path
) -> None:
    out = tmp_path / "sim"
    result = runner.invoke(app, ["simulate", option, value, "--out", str(out)])
    assert isinstance(result.exception, ConfigError), result.output
    assert expected in str(result.exception)
    assert list(tmp_path.iterdir()) == []  # nothing written, no lock left


def test_an_output_that_cannot_be_written_is_refused_before_the_work(
    bag: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    a_file = tmp_path / "some_file"
    a_file.write_text("x")
    result = runner.invoke(app, ["train", str(bag), "--out", str(a_file)])
    assert isinstance(result.exception, DataFileError)
    assert str(result.exception) == f"{a_file}: is a file; expected a folder to write into"
    result = runner.invoke(app, ["detect", str(bag), "--out", str(a_file / "people.jsonl")])
    assert str(result.exception).endswith(f"{a_file} is a file, not a folder")
    locked = tmp_path / "locked"
    locked.mkdir()
    real_access = os.access
    monkeypatch.setattr(os, "access", lambda p, mode: Path(p) != locked and real_access(p, mode))
    for command in (["detect", str(bag)], ["extract", str(bag)]):
        out = locked / ("people.jsonl" if command[0] == "detect" else "f.parquet")
        result = runner.invoke(app, [*command, "--out", str(out)])
        assert isinstance(result.exception, DataFileError)
        assert str(result.exception) == f"{out}: cannot be written: folder {locked} is not writable"
    assert list(locked.iterdir()) == []
    assert a_file.read_text() == "x"


def test_info_and_segment_read_a_folder_of_point_clouds(tmp_path: Path) -> None:
    folder = tmp_path / "clouds"
    folder.mkdir()
    for k, scan in enumerate(_scans(3)):
        write_cloud_file(folder / f"frame_{k}.pcd", scan, fmt="ascii")
    config = tmp_path / "grid.toml"
    config.write_text(
        "[pointcloud]\nangle_min_deg = -90.0\nangle_max_deg = 90.0\nangle_increment_deg = 0.5\n"
        "range_max_m = 8.0\n"
    )
    result = runner.invoke(app, ["info", str(folder), "--config", str(config)])
    assert result.exit_code == 0, result.output
    assert "3 scans, 361 beams, fov 180.5 deg, step 0.5000 deg, range 0-8 m" in result.output
    result = runner.invoke(app, ["segment", str(folder), "--jump-distance", "0.2"])
    assert result.exit_code == 0, result.output
    assert "3 scans, 15 segments" in result.output


def test_version_is_the_installed_packages() -> None:
    from importlib.metadata import version

    import legdet

    result = runner.invoke(app, ["--version"])
    assert result.exit_code == 0
    assert result.output.strip() == f"legdet {version('legdet')}"
    assert legdet.__version__ == version("legdet")


def test_python_m_legdet_is_the_command() -> None:
    import subprocess

    done = subprocess.run(
        [sys.executable, "-m", "legdet", "--version"],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip() == runner.invoke(app, ["--version"]).output.strip()


@pytest.fixture
def screen(monkeypatch: pytest.MonkeyPatch) -> io.StringIO:
    """What the commands print, on a terminal (rich draws progress bars only there)."""
    from rich.console import Console

    from legdet.cli import options

    text = io.StringIO()
    terminal = Console(file=text, force_terminal=True, width=120)
    monkeypatch.setattr(options, "console", lambda: terminal)
    monkeypatch.setattr("legdet.cli.detect.console", lambda: terminal)
    return text


def test_detect_shows_progress_against_the_scan_count(
    bag: Path, tmp_path: Path, screen: io.StringIO
) -> None:
    result = runner.invoke(app, ["detect", str(bag), "--out", str(tmp_path / "d.jsonl")])
    assert result.exit_code == 0, result.output
    n = len((tmp_path / "d.jsonl").read_text(encoding="utf-8").splitlines())
    assert n > 1
    assert f"{n}/{n}" in screen.getvalue()  # "n/?" had the total not been counted first


def test_label_shows_progress_against_the_recordings(
    bag: Path, tmp_path: Path, screen: io.StringIO
) -> None:
    other = tmp_path / "other.bag"
    shutil.copy(bag, other)
    out = tmp_path / "negatives.parquet"
    result = runner.invoke(app, ["label", str(bag), str(other), "--negative", "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert read_feature_table(out).n_rows > 0
    assert "2/2" in screen.getvalue()
