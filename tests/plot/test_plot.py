"""Pictures of simulated scans and maps: valid PNG files of the stated size, errors, the CLI."""

from __future__ import annotations

from pathlib import Path

import pytest
from matplotlib.image import imread
from typer.testing import CliRunner

from legdet.cli.plot import plot_app
from legdet.config import Config, SimConfig
from legdet.errors import DataFileError, ScanError
from legdet.plot import draw_map, draw_scan
from legdet.plot.map import DPI, MAP_SIZE_IN
from legdet.plot.scan import SCAN_SIZE_IN
from legdet.sim.recording import Recording, read_recording, write_recording
from legdet.sim.scenarios import make_scenario
from legdet.sim.simulate import simulate

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
N_SCANS = 5
runner = CliRunner()


@pytest.fixture(scope="module")
def folders(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Recordings of tiny group and single scenarios, written to disk."""
    root = tmp_path_factory.mktemp("recordings")
    out = {}
    for name in ("group", "single"):
        recording = simulate(make_scenario(name, 0, N_SCANS), SimConfig())
        write_recording(recording, root / name)
        out[name] = root / name
    return out


@pytest.fixture(scope="module", params=["group", "single"])
def recording(request: pytest.FixtureRequest, folders: dict[str, Path]) -> Recording:
    return read_recording(folders[request.param])


def _check_png(path: Path, size_in: tuple[float, float]) -> None:
    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE
    assert len(data) > 10_000
    height, width = imread(path).shape[:2]
    assert (width, height) == (round(size_in[0] * DPI), round(size_in[1] * DPI))
    assert [p.name for p in path.parent.iterdir()] == [path.name]  # no temporary left behind


@pytest.mark.parametrize("world_frame", [False, True])
def test_draw_scan_writes_png(recording: Recording, tmp_path: Path, *, world_frame: bool) -> None:
    out = tmp_path / "new" / "scan.png"
    written = draw_scan(recording, N_SCANS - 1, Config(), out, world_frame=world_frame)
    assert written == out
    _check_png(out, SCAN_SIZE_IN)


def test_draw_scan_replaces_a_file(recording: Recording, tmp_path: Path) -> None:
    out = tmp_path / "scan.png"
    out.write_bytes(b"old")
    draw_scan(recording, 0, Config(), out, show_unknown=False)
    _check_png(out, SCAN_SIZE_IN)


def test_draw_map_writes_png(recording: Recording, tmp_path: Path) -> None:
    out = tmp_path / "map.png"
    assert draw_map(recording, out) == out
    _check_png(out, MAP_SIZE_IN)


@pytest.mark.parametrize("index", [-1, N_SCANS, 10**6])
def test_draw_scan_index_out_of_range(recording: Recording, tmp_path: Path, index: int) -> None:
    out = tmp_path / "scan.png"
    with pytest.raises(ScanError, match=rf"no scan {index}; valid indices are 0\.\.{N_SCANS - 1}"):
        draw_scan(recording, index, Config(), out)
    assert not out.exists()


def test_cli_scan_and_map(folders: dict[str, Path], tmp_path: Path) -> None:
    scan_png = tmp_path / "scan.png"
    result = runner.invoke(
        plot_app, ["scan", str(folders["group"]), "--index", "2", "--out", str(scan_png)]
    )
    assert result.exit_code == 0, result.output
    assert "scan.png" in result.output
    _check_png(scan_png, SCAN_SIZE_IN)
    map_png = tmp_path / "maps" / "map.png"
    result = runner.invoke(plot_app, ["map", str(folders["single"]), "--out", str(map_png)])
    assert result.exit_code == 0, result.output
    assert "map.png" in result.output
    assert map_png.read_bytes()[:8] == PNG_SIGNATURE


def test_cli_scan_with_config_and_world_frame(folders: dict[str, Path], tmp_path: Path) -> None:
    config = tmp_path / "legdet.toml"
    config.write_text("[segment]\njump_distance_m = 0.2\nmin_points = 2\n", encoding="utf-8")
    out = tmp_path / "scan.png"
    args = ["scan", str(folders["group"]), "--index", "0", "--out", str(out)]
    result = runner.invoke(plot_app, [*args, "--config", str(config), "--world"])
    assert result.exit_code == 0, result.output
    assert out.read_bytes()[:8] == PNG_SIGNATURE


def test_cli_simulates_a_missing_recording(tmp_path: Path) -> None:
    out = tmp_path / "map.png"
    args = ["map", str(tmp_path / "absent"), "--out", str(out)]
    result = runner.invoke(plot_app, [*args, "--scenario", "objects", "--scans", "3"])
    assert result.exit_code == 0, result.output
    assert "objects (3 scans)" in result.output
    assert out.read_bytes()[:8] == PNG_SIGNATURE


def test_cli_errors(folders: dict[str, Path], tmp_path: Path) -> None:
    out = tmp_path / "scan.png"
    result = runner.invoke(
        plot_app, ["scan", str(folders["single"]), "--index", "7", "--out", str(out)]
    )
    assert isinstance(result.exception, ScanError)
    assert "valid indices are 0..4" in str(result.exception)
    result = runner.invoke(plot_app, ["map", str(tmp_path / "absent"), "--out", str(out)])
    assert isinstance(result.exception, DataFileError)
    assert "no such folder" in str(result.exception)
    assert not out.exists()
