"""``legdet track`` and ``legdet evaluate-people`` on a tiny simulated bag, run in-process."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from typer.testing import CliRunner

from legdet.cli.main import app
from legdet.config import SimConfig
from legdet.detect.person_msgs import PEOPLE_TRACKED_TOPIC
from legdet.evaluate.people import precision_recall
from legdet.results.positions import TRUTH_CSV_HEADER, ScanPositions, read_predictions
from legdet.sim.export import write_recording_bag
from legdet.sim.recording import Recording
from legdet.sim.scenarios import make_scenario
from legdet.sim.simulate import simulate

runner = CliRunner()
N_SCANS = 15
TRACK = ["track", "--model", "simulator"]  # the model of simulated LMS200 scans, as these are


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
        [*TRACK, str(bag), "--topic", "/scan", "--odom-topic", "/robot_pose", "--out", str(out)],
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


def test_track_bag_has_people_tracked_with_the_jsonl_ids(
    bag: Path, tracked: Path, tmp_path: Path
) -> None:
    out = tmp_path / "tracks.mcap"
    args = [*TRACK, str(bag), "--topic", "/scan", "--odom-topic", "/robot_pose", "--out", str(out)]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    with AnyReader([out]) as reader:
        (connection,) = [c for c in reader.connections if c.topic == PEOPLE_TRACKED_TOPIC]
        messages: list[Any] = [
            reader.deserialize(raw, connection.msgtype)
            for _, _, raw in reader.messages(connections=[connection])
        ]
    lines = [json.loads(line) for line in tracked.read_text().splitlines()]
    assert [[p.id for p in m.people] for m in messages] == [
        [t["id"] for t in line["tracks"]] for line in lines
    ]
    assert any(m.people for m in messages)


def test_track_writes_csv_too(bag: Path, tmp_path: Path) -> None:
    out = tmp_path / "tracks.csv"
    result = runner.invoke(app, [*TRACK, str(bag), "--out", str(out)])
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
    assert 0 <= mot["false_tracks"] <= mot["tracks"]
    assert mot["duration_s"] > 0.0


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
    assert "false tracks" in tracks.output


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


TRUTH_XY = [(1.0, 0.0), (1.0, 0.0), (1.0, 0.0), (4.0, 0.1)]


def _write_case(tmp_path: Path) -> tuple[Path, Path]:
    """Six scans of predictions; the truth CSV has rows for scans 0-3 only (one person each).

    Scans 4 and 5 were annotated too, with nobody in them, but a CSV of the person's rows cannot
    say so: their two detections (0.95, at 2 m ahead and 3 m left) are false alarms.
    """
    people = [[(1.0, 0.0, 0.9)], [(1.0, 0.1, 0.8)], [], [(4.0, 0.0, 0.6)], [(2.0, 0.0, 0.95)]]
    people.append([(0.0, 3.0, 0.95)])
    records = [
        {
            "scan_index": k,
            "stamp": 0.1 * k,
            "people": [{"x": x, "y": y, "probability": p} for x, y, p in found],
        }
        for k, found in enumerate(people)
    ]
    predictions = tmp_path / "people.jsonl"
    predictions.write_text("".join(json.dumps(r) + "\n" for r in records))
    truth = tmp_path / "truth.csv"
    rows = [f"{k},{0.1 * k!r},0,{x},{y}" for k, (x, y) in enumerate(TRUTH_XY)]
    truth.write_text(",".join(TRUTH_CSV_HEADER) + "\n" + "\n".join(rows) + "\n")
    return predictions, truth


def test_evaluate_counts_every_scan_of_the_predictions_by_default(tmp_path: Path) -> None:
    predictions, truth = _write_case(tmp_path)
    stamps = [0.1 * k for k in range(6)]
    every = ScanPositions.from_scans(list(range(6)), stamps, [[xy] for xy in TRUTH_XY] + [[], []])
    expected = precision_recall(read_predictions(predictions), every, 0.5).ap
    result = runner.invoke(app, ["evaluate-people", str(predictions), str(truth), "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    assert (data["annotated"], data["n_scans"], data["n_unlisted_scans"]) == ("all", 6, 2)
    assert (data["n_truth"], data["n_predictions"]) == (4, 5)
    assert data["detection"][1]["ap"] == pytest.approx(expected, abs=1e-12)
    table = runner.invoke(app, ["evaluate-people", str(predictions), str(truth)])
    assert (
        "evaluated: 6 scans (2 without ground truth, taken as nobody there), 4 ground-truth "
        "people, 5 detections"
    ) in table.output
    assert "left out: nothing" in table.output


def test_evaluate_listed_leaves_scans_out_and_says_so(tmp_path: Path) -> None:
    predictions, truth = _write_case(tmp_path)
    args = ["evaluate-people", str(predictions), str(truth), "--annotated", "listed"]
    data = json.loads(runner.invoke(app, [*args, "--json"]).output)
    assert (data["annotated"], data["n_scans"], data["n_predictions"]) == ("listed", 4, 3)
    assert data["left_out"]["prediction_scans"] == 2
    assert data["left_out"]["predictions"] == 2
    default = json.loads(
        runner.invoke(app, ["evaluate-people", str(predictions), str(truth), "--json"]).output
    )
    assert data["detection"][1]["ap"] > default["detection"][1]["ap"]  # the false alarms hid
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "evaluated: 4 scans, 4 ground-truth people, 3 detections" in result.output
    assert "left out: 2 prediction scans without ground truth (2 detections" in result.output


def test_evaluate_in_a_field_of_view_and_range(tmp_path: Path) -> None:
    # --fov -80,12 drops the detection 3 m to the left (90 deg); --range 0,3 the person and the
    # detection at 4 m.
    predictions, truth = _write_case(tmp_path)
    args = ["evaluate-people", str(predictions), str(truth), "--fov", "-80,12", "--range", "0,3"]
    data = json.loads(runner.invoke(app, [*args, "--json"]).output)
    assert data["region"] == {"fov_deg": [-80.0, 12.0], "range_m": [0.0, 3.0]}
    assert (data["n_scans"], data["n_truth"], data["n_predictions"]) == (6, 3, 3)
    assert data["left_out"]["predictions_outside_region"] == 2
    assert data["left_out"]["truth_outside_region"] == 1
    result = runner.invoke(app, args)
    assert "outside bearings -80..12 deg and ranges 0..3 m: 2 detections, 1 ground-truth" in (
        result.output
    )


@pytest.mark.parametrize(
    ("option", "value", "match"),
    [
        ("--fov", "12,-80", "expected LOW,HIGH in degrees with LOW < HIGH"),
        ("--fov", "-200,12", "bearings -200..12 deg; expected -180 <= low"),
        ("--range", "near,far", "expected LOW,HIGH in metres"),
        ("--annotated", "some", "expected all or listed"),
    ],
)
def test_bad_evaluation_options(tmp_path: Path, option: str, value: str, match: str) -> None:
    predictions, truth = _write_case(tmp_path)
    result = runner.invoke(app, ["evaluate-people", str(predictions), str(truth), option, value])
    assert result.exit_code != 0
    said = " ".join((result.output + str(result.exception)).replace("│", " ").split())
    assert match in said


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


def test_track_in_the_odometry_frame(robot_bag: Path, robot_step_m: float, tmp_path: Path) -> None:
    from legdet.model.default import simulator_model_path

    model = ["--model", str(simulator_model_path())]
    plain, odom = tmp_path / "laser.jsonl", tmp_path / "odom.jsonl"
    assert runner.invoke(app, ["track", str(robot_bag), *model, "--out", str(plain)]).exit_code == 0
    args = ["track", str(robot_bag), *model, "--frame", "odom", "--out", str(odom)]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    fixed = [json.loads(line) for line in odom.read_text().splitlines()]
    laser = [json.loads(line) for line in plain.read_text().splitlines()]
    assert {r["frame_id"] for r in fixed} == {"odom"}
    # in odom the laser drives along x (the odometry): the people's velocities gain its speed
    speed = robot_step_m / 0.1
    last_fixed, last_laser = fixed[-1]["tracks"], laser[-1]["tracks"]
    assert last_fixed
    assert len(last_fixed) == len(last_laser)
    gain = np.median([t["vx"] for t in last_fixed]) - np.median([t["vx"] for t in last_laser])
    assert gain == pytest.approx(speed, abs=0.15)
