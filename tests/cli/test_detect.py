"""``legdet detect`` and ``legdet plot detections`` in-process, as a user runs them."""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Callable
from functools import partial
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
from legdet.model.default import simulator_model_path
from legdet.sim import make_scenario, simulate

runner = CliRunner()


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("detect") / "group.bag"
    write_scans(path, simulate(make_scenario("group", 1, n_scans=6), SimConfig()).scans(), "/front")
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
    # the simulator's model on simulated scans: its people come and go from scan to scan
    result = runner.invoke(app, ["detect", str(bag), "--out", str(out), "--model", "simulator"])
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


def _lines(path: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for line in path.read_text(encoding="utf-8").splitlines()]


def test_detect_in_the_odometry_frame(robot_bag: Path, robot_step_m: float, tmp_path: Path) -> None:
    model = ["--model", str(simulator_model_path())]
    plain, odom = tmp_path / "laser.jsonl", tmp_path / "odom.jsonl"
    result = runner.invoke(app, ["detect", str(robot_bag), *model, "--out", str(plain)])
    assert result.exit_code == 0, result.output
    args = ["detect", str(robot_bag), *model, "--frame", "odom", "--out", str(odom)]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    laser, fixed = _lines(plain), _lines(odom)
    assert sum(len(r["people"]) for r in laser) > 0
    for k, (a, b) in enumerate(zip(laser, fixed, strict=True)):
        assert (a["frame_id"], b["frame_id"]) == ("laser", "odom")
        for p, q in zip(a["people"], b["people"], strict=True):
            assert q["x"] == pytest.approx(p["x"] + 0.5 + robot_step_m * k, abs=1e-5)
            assert q["y"] == pytest.approx(p["y"], abs=1e-5)
    bag_out = tmp_path / "odom.bag"
    result = runner.invoke(app, [*args[:-1], str(bag_out)])
    assert result.exit_code == 0, result.output
    frames = {m.header.frame_id for _, m in read_messages(bag_out, PEOPLE_TOPIC)}
    assert frames == {"odom"}
    assert {m.header.frame_id for _, m in read_messages(bag_out, "/front")} == {"laser"}


def test_detect_in_a_frame_the_bag_lacks_is_a_clear_error(bag: Path, tmp_path: Path) -> None:
    out = tmp_path / "x.jsonl"
    result = runner.invoke(app, ["detect", str(bag), "--frame", "odom", "--out", str(out)])
    assert result.exit_code == 1
    said = str(result.exception)
    assert "no transforms to put outputs in frame 'odom'" in said
    assert "topics: /front (sensor_msgs/msg/LaserScan)" in said
    assert not out.exists()


def test_detect_several_lasers_joined_in_a_frame(tmp_path: Path) -> None:
    from legdet.io import read_scans

    scans = list(simulate(make_scenario("group", 3, n_scans=4), SimConfig()).scans())
    path = tmp_path / "three.bag"
    from legdet.io.bags import BagTopic, laserscan_message, scan_stamp_ns, write_bag

    topics = []
    for name in ("left", "rear", "right"):
        framed = [dataclasses.replace(s, frame_id=f"{name}_laser") for s in scans]
        topics.append(
            BagTopic(
                f"/{name}_scan",
                "sensor_msgs/msg/LaserScan",
                iter(
                    (
                        scan_stamp_ns(s, path, k),
                        partial(laserscan_message, scan=s, stamp_ns=scan_stamp_ns(s, path, k)),
                    )
                    for k, s in enumerate(framed)
                ),
            )
        )
    write_bag(path, topics, "ros1")
    poses = tmp_path / "lasers.toml"
    poses.write_text(
        '[left_laser]\nparent = "base_link"\n'
        '[right_laser]\nparent = "base_link"\n'
        '[rear_laser]\nparent = "base_link"\nx = -40.0\nyaw_deg = 180\n',
        encoding="utf-8",
    )
    model = ["--model", str(simulator_model_path())]
    one = tmp_path / "one.jsonl"
    assert (
        runner.invoke(
            app, ["detect", str(path), "--topic", "/left_scan", *model, "--out", str(one)]
        ).exit_code
        == 0
    )
    out = tmp_path / "all.jsonl"
    args = [
        "detect",
        str(path),
        "--topic",
        "all",
        "--frame",
        "base_link",
        "--static-poses",
        str(poses),
    ]
    result = runner.invoke(app, [*args, *model, "--out", str(out)])
    assert result.exit_code == 0, result.output
    single, joined = _lines(one), _lines(out)
    assert len(joined) == len(scans) == len(list(read_scans(path, "/left_scan")))
    assert {r["frame_id"] for r in joined} == {"base_link"}
    # left and right see the same people at the same place: once; rear sees them elsewhere
    assert [len(r["people"]) for r in joined] == [2 * len(r["people"]) for r in single]
    assert [len(r["legs"]) for r in joined] == [3 * len(r["legs"]) for r in single]
    assert "people seen by two lasers reported once" in " ".join(result.output.split())
    result = runner.invoke(
        app,
        [
            "detect",
            str(path),
            "--topic",
            "/left_scan",
            "--topic",
            "/rear_scan",
            "--out",
            str(tmp_path / "x.jsonl"),
        ],
    )
    assert result.exit_code == 2
    assert "are joined in one frame: name it, e.g. --frame base_link" in " ".join(
        result.output.replace("│", " ").split()
    )


def test_detect_in_a_field_of_view_and_range(bag: Path, tmp_path: Path) -> None:
    model = ["--model", str(simulator_model_path())]
    out = tmp_path / "near.jsonl"
    args = ["detect", str(bag), *model, "--fov", "-45,45", "--range", "0,3", "--out", str(out)]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    legs = [(leg["x"], leg["y"]) for r in _lines(out) for leg in r["legs"]]
    assert legs
    for x, y in legs:
        assert math.hypot(x, y) <= 3.0
        assert abs(math.degrees(math.atan2(y, x))) <= 46.0
    result = runner.invoke(app, ["detect", str(bag), "--fov", "45,-45", "--out", str(out)])
    assert result.exit_code == 2
    assert "expected LOW,HIGH in degrees" in " ".join(result.output.replace("│", " ").split())
