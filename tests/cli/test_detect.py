"""``legdet detect`` and ``legdet plot detections`` in-process, as a user runs them."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from rosbags.highlevel import AnyReader
from typer.testing import CliRunner

from legdet.cli.main import app
from legdet.config import SimConfig
from legdet.detect.markers import ADD, DELETEALL
from legdet.detect.output import MARKERS_TOPIC, PEOPLE_TOPIC
from legdet.errors import DataFileError
from legdet.io import read_messages, write_scan_file, write_scans
from legdet.io.outputs import claim_output
from legdet.sim import make_scenario, simulate

runner = CliRunner()


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("detect") / "group.bag"
    write_scans(path, simulate(make_scenario("group", 3, n_scans=6), SimConfig()).scans(), "/front")
    return path


def test_detect_writes_json_lines_and_a_summary(bag: Path, tmp_path: Path) -> None:
    out = tmp_path / "d.jsonl"
    result = runner.invoke(app, ["detect", str(bag), "--topic", "/front", "--out", str(out)])
    assert result.exit_code == 0, result.output
    lines = [json.loads(line) for line in out.read_text(encoding="utf-8").splitlines()]
    assert len(lines) == 6
    legs = sum(len(line["legs"]) for line in lines)
    people = sum(len(line["people"]) for line in lines)
    assert people > 0
    assert f"6 scans: {legs} legs, {people} people" in " ".join(result.output.split())


def test_detect_writes_a_bag_with_the_input_topic(bag: Path, tmp_path: Path) -> None:
    out = tmp_path / "d.mcap"
    result = runner.invoke(app, ["detect", str(bag), "--out", str(out), "--threshold", "0.9"])
    assert result.exit_code == 0, result.output
    assert "threshold 0.9" in result.output
    assert out.is_file()  # one MCAP file, not a bag folder
    assert len(list(read_messages(out, "/front"))) == 6
    assert len(list(read_messages(out, PEOPLE_TOPIC))) == 6


def test_detect_reads_scan_files_and_a_config(bag: Path, tmp_path: Path) -> None:
    from legdet.io import read_scans

    scans = tmp_path / "scans.npz"
    write_scan_file(scans, list(read_scans(bag)))
    config = tmp_path / "c.toml"
    config.write_text("[detect]\nsingle_leg_min_probability = 1.0\n")
    out = tmp_path / "d.csv"
    result = runner.invoke(app, ["detect", str(scans), "--out", str(out), "--config", str(config)])
    assert result.exit_code == 0, result.output
    assert out.read_text(encoding="utf-8").startswith("scan_index,stamp,frame_id,kind,id,")


def test_detect_errors_are_clear(bag: Path, tmp_path: Path) -> None:
    result = runner.invoke(
        app, ["detect", str(bag), "--topic", "/scna", "--out", str(tmp_path / "x.csv")]
    )
    assert "no topic '/scna'" in str(result.exception)
    bad = tmp_path / "bad.legdet.onnx"
    bad.write_bytes(b"not a model")
    result = runner.invoke(
        app, ["detect", str(bag), "--model", str(bad), "--out", str(tmp_path / "x.csv")]
    )
    assert str(bad) in str(result.exception)
    result = runner.invoke(app, ["detect", str(bag), "--threshold", "1.5", "--out", "x.csv"])
    assert result.exit_code == 2


def test_plot_detections_png_and_gif(bag: Path, tmp_path: Path) -> None:
    png = tmp_path / "one.png"
    result = runner.invoke(app, ["plot", "detections", str(bag), "--out", str(png), "--scan", "2"])
    assert result.exit_code == 0, result.output
    assert png.read_bytes().startswith(b"\x89PNG")
    assert "scan 2:" in result.output
    gif = tmp_path / "range.gif"
    result = runner.invoke(
        app, ["plot", "detections", str(bag), "--out", str(gif), "--scans", "1:4"]
    )
    assert result.exit_code == 0, result.output
    assert gif.read_bytes().startswith(b"GIF8")
    assert "3 scans (1..3)" in result.output


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--out", "x.png", "--scans", "0:3"], "a PNG shows one scan"),
        (["--out", "x.gif", "--scan", "3"], "an animation shows a range"),
        (["--out", "x.gif", "--scans", "3:1"], "0 <= A < B"),
        (["--out", "x.gif", "--scans", "a:b"], "0 <= A < B"),
    ],
)
def test_plot_detections_option_errors(bag: Path, args: list[str], message: str) -> None:
    result = runner.invoke(app, ["plot", "detections", str(bag), *args])
    assert result.exit_code == 2
    assert message in " ".join(result.output.split())


def test_plot_detections_past_the_end_and_bad_suffix(bag: Path, tmp_path: Path) -> None:
    result = runner.invoke(
        app, ["plot", "detections", str(bag), "--out", str(tmp_path / "x.png"), "--scan", "60"]
    )
    assert "no scan 60" in str(result.exception)
    result = runner.invoke(app, ["plot", "detections", str(bag), "--out", str(tmp_path / "x.jpg")])
    assert "unknown picture suffix '.jpg'" in str(result.exception)


_DELETE = 2  # visualization_msgs/Marker DELETE
Shown = dict[tuple[str, int], Any]


def _replay_ros1(shown: Shown, marker: Any) -> None:
    """ROS 1 RViz: a DELETEALL clears every marker, whatever its namespace."""
    if marker.action == DELETEALL:
        shown.clear()


def _replay_ros2(shown: Shown, marker: Any) -> None:
    """RViz 2 (ros2/rviz#685) and Foxglove: a DELETEALL clears its own namespace; '' clears all."""
    if marker.action == DELETEALL:
        for key in [k for k in shown if marker.ns in ("", k[0])]:
            del shown[key]


def _stale_markers(arrays: list[Any], delete_all: Callable[[Shown, Any], None]) -> list[str]:
    """Apply MarkerArrays in order; name every marker still shown that its scan did not add."""
    shown: Shown = {}
    stale = []
    for k, array in enumerate(arrays):
        for marker in array.markers:
            key = (marker.ns, marker.id)
            if marker.action == ADD:
                shown[key] = marker
            elif marker.action == _DELETE:
                shown.pop(key, None)
            else:
                delete_all(shown, marker)
        added = {(m.ns, m.id) for m in array.markers if m.action == ADD}
        stale += [f"scan {k}: {ns} {i}" for ns, i in sorted(set(shown) - added)]
    return stale


def _marker_arrays(path: Path) -> list[Any]:
    with AnyReader([path]) as reader:
        connections = [c for c in reader.connections if c.topic == MARKERS_TOPIC]
        return [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(connections)]


def test_replayed_markers_leave_nothing_stale_in_rviz_1_rviz_2_and_foxglove(
    bag: Path, tmp_path: Path
) -> None:
    out = tmp_path / "x.bag"
    result = runner.invoke(app, ["detect", str(bag), "--out", str(out)])
    assert result.exit_code == 0, result.output
    arrays = _marker_arrays(out)
    assert len(arrays) == 6
    assert len({len(a.markers) for a in arrays}) > 1  # fewer markers in some scan than before
    assert all(a.markers[0].action == DELETEALL and a.markers[0].ns == "" for a in arrays)
    assert _stale_markers(arrays, _replay_ros1) == []
    assert _stale_markers(arrays, _replay_ros2) == []
    # The namespace that the DELETEALL had before ("legdet") leaves markers behind in RViz 2.
    for array in arrays:
        array.markers[0].ns = "legdet"
    assert _stale_markers(arrays, _replay_ros1) == []
    assert _stale_markers(arrays, _replay_ros2) != []


def test_detect_to_a_claimed_or_unwritable_output_is_refused(bag: Path, tmp_path: Path) -> None:
    out = tmp_path / "people.jsonl"
    with claim_output(out):  # another detect run writes it now
        result = runner.invoke(app, ["detect", str(bag), "--topic", "/front", "--out", str(out)])
    assert isinstance(result.exception, DataFileError)
    assert str(result.exception).startswith(f"{out}: another legdet run is writing it")
    result = runner.invoke(app, ["detect", str(bag), "--out", str(tmp_path / "p.parquet")])
    assert "cannot write suffix '.parquet'; expected .jsonl, .csv, .bag" in str(result.exception)
    assert list(tmp_path.iterdir()) == []
