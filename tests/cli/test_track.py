"""``legdet track`` and ``legdet evaluate-people`` on a tiny simulated bag, run in-process."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from legdet.cli.main import app
from legdet.config import SimConfig
from legdet.results.positions import TRUTH_CSV_HEADER, read_predictions
from legdet.sim.export import write_recording_bag
from legdet.sim.recording import Recording
from legdet.sim.scenarios import make_scenario
from legdet.sim.simulate import simulate

runner = CliRunner()
N_SCANS = 15


@pytest.fixture(scope="module")
def recording() -> Recording:
    return simulate(make_scenario("group", 0, N_SCANS), SimConfig())


@pytest.fixture(scope="module")
def bag(recording: Recording, tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("sim") / "group_bag"
    write_recording_bag(recording, path)
    return path


@pytest.fixture(scope="module")
def tracked(bag: Path) -> Path:
    out = bag.parent / "tracks.jsonl"
    result = runner.invoke(
        app,
        ["track", str(bag), "--topic", "/scan", "--odom-topic", "/robot_pose", "--out", str(out)],
    )
    assert result.exit_code == 0, result.output
    assert f"{N_SCANS} scans:" in result.output
    return out


def test_track_writes_tracks_with_ids(tracked: Path) -> None:
    lines = [json.loads(line) for line in tracked.read_text().splitlines()]
    assert [r["scan_index"] for r in lines] == list(range(N_SCANS))
    assert all("tracks" in r for r in lines)
    tracks = read_predictions(tracked, "track")
    assert tracks.n > 0  # a group of standing and sitting people, confirmed after 3 scans
    assert tracks.counts[:2].tolist() == [0, 0]  # nothing confirmed before the third scan
    assert np.isfinite(tracks.xy).all()


def test_track_writes_csv_too(bag: Path, tmp_path: Path) -> None:
    out = tmp_path / "tracks.csv"
    result = runner.invoke(app, ["track", str(bag), "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert read_predictions(out, "track").n > 0


def test_evaluate_tracks_against_the_bag(tracked: Path, bag: Path) -> None:
    result = runner.invoke(
        app, ["evaluate-people", str(tracked), str(bag), "--kind", "track", "--json"]
    )
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    assert data["kind"] == "track"
    assert data["n_scans"] == N_SCANS
    assert [d["radius_m"] for d in data["detection"]] == [0.3, 0.5]
    for d in data["detection"]:
        assert 0.0 < d["ap"] <= 1.0
        assert 0.0 < d["peak_f1"] <= 1.0
    mot = data["tracking"]
    assert mot["threshold_m"] == 0.75
    assert mot["mota"] > 0.0
    assert mot["matches"] + mot["misses"] == data["n_truth"]


def test_evaluate_people_prints_a_table(tracked: Path, bag: Path) -> None:
    result = runner.invoke(app, ["evaluate-people", str(tracked), str(bag)])
    assert result.exit_code == 0, result.output
    assert "AP" in result.output
    assert "0.3 m" in result.output
    assert "0.5 m" in result.output
    assert "MOTA" not in result.output  # only for --kind track
    tracks = runner.invoke(app, ["evaluate-people", str(tracked), str(bag), "--kind", "track"])
    assert "MOTA" in tracks.output
    assert "ID switches" in tracks.output


def test_evaluate_against_a_truth_csv(tracked: Path, recording: Recording, tmp_path: Path) -> None:
    # every person of the recording, moved into the laser frame by hand
    rows = []
    for k in range(N_SCANS):
        x, y, yaw = recording.robot_pose[k]
        c, s = math.cos(yaw), math.sin(yaw)
        for row in np.flatnonzero(recording.person_scan == k):
            dx, dy = (recording.person_xy[row] - [x, y]).tolist()
            pid, stamp = int(recording.person_id[row]), float(recording.stamp[k])
            rows.append(f"{k},{stamp!r},{pid},{c * dx + s * dy!r},{-s * dx + c * dy!r}")
    path = tmp_path / "truth.csv"
    path.write_text(",".join(TRUTH_CSV_HEADER) + "\n" + "\n".join(rows) + "\n")
    result = runner.invoke(app, ["evaluate-people", str(tracked), str(path), "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    assert data["n_truth"] == N_SCANS * 25  # a CSV is taken as it is: everyone, seen or not
    assert data["tracking"] is None


def test_a_bad_kind_is_a_usage_error(tracked: Path, bag: Path) -> None:
    result = runner.invoke(app, ["evaluate-people", str(tracked), str(bag), "--kind", "legs"])
    assert result.exit_code == 2
    assert "expected person or track" in result.output


def test_a_missing_odometry_topic_is_an_error(bag: Path, tmp_path: Path) -> None:
    result = runner.invoke(
        app, ["track", str(bag), "--odom-topic", "/odom", "--out", str(tmp_path / "t.jsonl")]
    )
    assert result.exit_code == 1
    assert "no topic '/odom'" in str(result.exception)
    assert not (tmp_path / "t.jsonl").exists()
