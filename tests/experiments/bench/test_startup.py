"""``legdet bench startup``: the short bag is the long one's head, and the figures are reported."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag1 import Reader
from typer.testing import CliRunner

from legdet.cli.main import app
from legdet.errors import DataFileError
from legdet.experiments.bench import startup
from legdet.io.bags import write_scans
from legdet.sensors.laser import Scan


def _bag(path: Path, n: int) -> Path:
    scans = [
        Scan(np.full(9, 1.0 + k, np.float32), -0.4, 0.1, 0.0, 20.0, stamp=1.0 + k) for k in range(n)
    ]
    write_scans(path, scans, topic="/scan", fmt="ros1")
    return path


def test_the_short_bag_copies_the_first_messages_byte_for_byte(tmp_path: Path) -> None:
    bag = _bag(tmp_path / "long.bag", 15)
    startup._short_bag(bag, "/scan", tmp_path / "short.bag", 4)
    with Reader(bag) as long, Reader(tmp_path / "short.bag") as short:
        want = [(t, raw) for _, t, raw in long.messages()][:4]
        got = [(t, raw) for _, t, raw in short.messages()]
        assert got == want
        assert short.connections[0].digest == long.connections[0].digest


def test_a_missing_bag_is_refused(tmp_path: Path) -> None:
    with pytest.raises(DataFileError, match=r"no\.bag: no such bag"):
        startup.bench_startup(tmp_path / "no.bag")


def test_the_command_prints_every_figure(monkeypatch: pytest.MonkeyPatch) -> None:
    figure = startup.Figure(wall=2.0, cpu=0.25)
    result = startup.StartupBenchmark(
        bag="b.bag",
        scans=100,
        repeats=1,
        help_s=figure,
        info_s=figure,
        detect_s=figure,
        detect_short_s=figure,
        scans_per_s_after_startup=None,
        read_us_per_scan=startup.Figure(500.0, 30.0),
        detect_loop_us_per_scan=figure,
        goals=dict(startup.GOALS),
        goals_met_wall=dict.fromkeys(startup.GOALS, False),
        goals_met_cpu={**dict.fromkeys(startup.GOALS, False), "help_s": True},
        load_average=(1.0, 1.0, 1.0),
        machine={"cpu": "cpu", "cores": "2"},
    )
    monkeypatch.setattr(startup, "bench_startup", lambda bag, repeats: result)
    done = CliRunner().invoke(app, ["bench", "startup", "--bag", "b.bag"])
    assert done.exit_code == 0, done.output
    assert "legdet --help (s)" in done.output
    assert "500" in done.output
    assert "30" in done.output
    assert "scans/s after start-up" in done.output
    done = CliRunner().invoke(app, ["bench", "startup", "--json"])
    assert '"scans_per_s_after_startup": null' in done.output
