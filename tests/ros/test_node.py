"""The ROS 1 node for real: a loopback rosmaster, the node, and a driver that plays scans.

The main test starts the node with the shipped launch file (roslaunch, with ROS_PACKAGE_PATH on
legdet/ros) against ``rosmaster --core`` on a free loopback port, plays simulated scans, odometry
and bad input through tests/ros/ros_driver.py, and checks what the node published and logged.

rospy comes from Debian (python3-rospy and the message packages, for /usr/bin/python3 3.11);
the node and the driver run as subprocesses of this interpreter, in which ``load_rospy`` appends
/usr/lib/python3/dist-packages at the END of sys.path, so the venv's numpy and legdet's other
dependencies come first. The pytest process itself never imports rospy.

Skipped where rosmaster, roslaunch or rospy is missing; where ``LEGDET_REQUIRE_ROS=1`` (set by
.ci/run) or ``CI=true``, that is a failure instead, so a broken CI setup is noticed.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import legdet.ros
from legdet.config import SimConfig
from legdet.sim import Recording, make_scenario, simulate

DRIVER = Path(__file__).with_name("ros_driver.py")
NODE = "/legdet_node"
N_GOOD_BEFORE = 20  # good scans before the bad input
N_GOOD_AFTER = 10  # and after it
MATCH_RADIUS_M = 0.5


def _ros_missing() -> str | None:
    """Why the ROS 1 test cannot run here, or None when it can."""
    if shutil.which("rosmaster") is None:
        return "rosmaster not found (apt-get install python3-rosmaster)"
    probe = (
        "from legdet.ros.node import load_rospy; load_rospy(); "
        "import sensor_msgs.msg, geometry_msgs.msg, visualization_msgs.msg, nav_msgs.msg"
    )
    done = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, timeout=60, check=False
    )
    if done.returncode != 0:
        last = done.stderr.strip().splitlines()[-1:] or ["?"]
        return (
            f"rospy or a message package is not importable ({last[0]}); apt-get install "
            "python3-rospy python3-sensor-msgs python3-geometry-msgs python3-visualization-msgs "
            "python3-nav-msgs"
        )
    return None


def _skip_or_fail(reason: str) -> None:
    if os.environ.get("LEGDET_REQUIRE_ROS") == "1" or os.environ.get("CI") == "true":
        pytest.fail(f"ROS 1 is required here (LEGDET_REQUIRE_ROS=1 or CI=true): {reason}")
    pytest.skip(reason)


@pytest.fixture(scope="module")
def ros_ready() -> None:
    reason = _ros_missing()
    if reason is not None:
        _skip_or_fail(reason)


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _stop(process: subprocess.Popen[bytes]) -> None:
    """End a process we started and its children (its own session): SIGINT, then SIGKILL.

    rospy and roslaunch shut down cleanly on SIGINT; whatever is left after a few seconds (a
    node whose roslaunch died first) is killed by the process group id.
    """
    group = process.pid  # start_new_session: the group id is the leader's pid
    with contextlib.suppress(ProcessLookupError):
        os.killpg(group, signal.SIGINT)
    with contextlib.suppress(subprocess.TimeoutExpired):
        process.wait(timeout=10)
    with contextlib.suppress(ProcessLookupError):
        os.killpg(group, signal.SIGKILL)
    process.wait(timeout=10)


@pytest.fixture
def ros_env(ros_ready: None, tmp_path: Path) -> Iterator[dict[str, str]]:
    """A rosmaster on a free loopback port; yields the environment that points at it."""
    port = _free_port()
    env = {k: v for k, v in os.environ.items() if not k.startswith("ROS_")}
    env |= {
        "ROS_MASTER_URI": f"http://127.0.0.1:{port}",
        "ROS_IP": "127.0.0.1",
        "ROS_HOME": str(tmp_path / "ros_home"),
        "ROS_LOG_DIR": str(tmp_path / "ros_log"),
    }
    with (tmp_path / "rosmaster.log").open("wb") as log:
        master = subprocess.Popen(
            ["rosmaster", "--core", "-p", str(port)],
            env=env,
            stdout=log,
            stderr=log,
            start_new_session=True,
        )
    try:
        end = time.monotonic() + 20
        while True:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=0.5).close()
                break
            except OSError:
                if master.poll() is not None or time.monotonic() > end:
                    pytest.fail(
                        f"rosmaster did not start: {(tmp_path / 'rosmaster.log').read_text()}"
                    )
                time.sleep(0.05)
        yield env
    finally:
        _stop(master)


def _start(command: list[str], env: dict[str, str], log: Path) -> subprocess.Popen[bytes]:
    with log.open("wb") as out:
        return subprocess.Popen(
            command, env=env, stdout=out, stderr=subprocess.STDOUT, start_new_session=True
        )


def _recording() -> Recording:
    """A seeded group scene: standing and sitting people, the robot driving among them."""
    return simulate(
        make_scenario("group", seed=3, n_scans=N_GOOD_BEFORE + N_GOOD_AFTER), SimConfig()
    )


def _scan_step(rec: Recording, k: int, stamp: float, **overrides: Any) -> dict[str, Any]:
    spec = rec.sensor
    step: dict[str, Any] = {
        "topic": "scan",
        "stamp": stamp,
        "angle_min": spec.angle_min,
        "angle_max": spec.angle_min + (spec.n_beams - 1) * spec.angle_increment,
        "angle_increment": spec.angle_increment,
        "time_increment": spec.time_increment,
        "range_min": spec.range_min,
        "range_max": spec.range_max,
        "ranges": rec.ranges[k].astype(float).tolist(),
        "expect_output": True,
    }
    step.update(overrides)
    return step


def _odom_step(rec: Recording, k: int, stamp: float, **overrides: Any) -> dict[str, Any]:
    x, y, yaw = rec.robot_pose[k].tolist()
    return {
        "topic": "odom",
        "stamp": stamp,
        "frame": "odom",
        "x": x,
        "y": y,
        "yaw": yaw,
    } | overrides


T0 = 1000.0  # ROS time of the first scan (s)


def _plan(rec: Recording) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """The steps, and the stamps of the special scans by name."""
    spec = rec.sensor
    steps: list[dict[str, Any]] = []
    period = float(rec.stamp[1] - rec.stamp[0])
    # Odometry runs one scan ahead, so each scan's pose has surely arrived before the scan.
    steps.append(_odom_step(rec, 0, T0 + float(rec.stamp[0])))
    for k in range(N_GOOD_BEFORE):
        t = T0 + float(rec.stamp[k])
        steps += [_odom_step(rec, k + 1, T0 + float(rec.stamp[k + 1])), _scan_step(rec, k, t)]
    k = N_GOOD_BEFORE - 1
    t = T0 + float(rec.stamp[k])
    special: dict[str, Any] = {}
    # 1. every beam without a return: processed (nothing detected), a warning
    t += period / 4
    special["dark"] = t
    steps.append(_scan_step(rec, k, t, ranges=[math.nan] * spec.n_beams))
    # 2. NaN in odometry, and odometry in another frame: ignored, warnings
    steps.append(_odom_step(rec, k, t + 0.01, x=math.nan))
    steps.append(_odom_step(rec, k, t + 0.01, frame="map"))
    # 3. angle fields that contradict the ranges: dropped, a warning
    t += period / 4
    special["malformed"] = t
    steps.append(_scan_step(rec, k, t, angle_increment=-spec.angle_increment, expect_output=False))
    # 4. the beam count changes (the first 300 beams only): processed, a warning
    t += period / 4
    special["short"] = t
    short_max = spec.angle_min + 299 * spec.angle_increment
    steps.append(
        _scan_step(
            rec, k, t, ranges=rec.ranges[k][:300].astype(float).tolist(), angle_max=short_max
        )
    )
    for k in range(N_GOOD_BEFORE, rec.n_scans):
        t = T0 + float(rec.stamp[k])
        if k + 1 < rec.n_scans:
            steps.append(_odom_step(rec, k + 1, T0 + float(rec.stamp[k + 1])))
        steps.append(_scan_step(rec, k, t))
    return steps, special


def _laser(rec: Recording, k: int, xy: np.ndarray[Any, Any]) -> np.ndarray[Any, Any]:
    x, y, yaw = rec.robot_pose[k]
    d = np.asarray(xy, np.float64).reshape(-1, 2) - [x, y]
    c, s = math.cos(yaw), math.sin(yaw)
    return np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]])


def _truth_in_laser(
    rec: Recording, k: int, beam_person: np.ndarray[Any, Any]
) -> np.ndarray[Any, np.dtype[np.float64]]:
    """Positions (laser frame) of the people that at least 5 beams of scan k hit."""
    hits = beam_person[k]
    seen = [p for p in np.unique(hits[hits >= 0]) if np.count_nonzero(hits == p) >= 5]
    rows = np.flatnonzero((rec.person_scan == k) & np.isin(rec.person_id, seen))
    return _laser(rec, k, rec.person_xy[rows])


def _nearest(points: np.ndarray[Any, Any], xy: np.ndarray[Any, Any]) -> np.ndarray[Any, Any]:
    """Distance from each of ``points`` to the nearest of ``xy`` (inf when there is none)."""
    if len(xy) == 0:
        return np.full(len(points), np.inf)
    d = points[:, None, :] - xy[None, :, :]
    return np.asarray(np.hypot(d[..., 0], d[..., 1]).min(axis=1))


def test_launched_node_publishes_people_tracks_markers_and_survives_bad_input(
    ros_env: dict[str, str], tmp_path: Path
) -> None:
    if shutil.which("roslaunch") is None:
        _skip_or_fail("roslaunch not found (apt-get install python3-roslaunch)")
    # roslaunch finds the node through the package.xml shipped in legdet/ros.
    env = ros_env | {"ROS_PACKAGE_PATH": str(Path(legdet.ros.__file__).parent)}
    node_log = tmp_path / "roslaunch.log"
    node = _start(
        [
            "roslaunch",
            "legdet",
            "legdet.launch",
            f"python:={sys.executable}",
            "scan_topic:=/scan",
            "odom_topic:=/odom",
            "fixed_frame:=odom",
            "warning_period:=0",
            "model:=simulator",  # simulated scans: the shipped simulator model and its settings
            "single_leg_min_probability:=0",
            "max_leg_pair_distance:=0.75",
            "max_misses:=12",
        ],
        env,
        node_log,
    )
    try:
        # Simulate while the node starts.
        rec = _recording()
        steps, special = _plan(rec)
        plan = tmp_path / "plan.json"
        plan.write_text(
            json.dumps(
                {"node": NODE, "scan_topic": "/scan", "odom_topic": "/odom", "steps": steps}
            ),
            encoding="utf-8",
        )
        result_path = tmp_path / "result.json"
        driver = subprocess.run(
            [sys.executable, str(DRIVER), str(plan), str(result_path)],
            env=ros_env,
            capture_output=True,
            text=True,
            timeout=120,
            check=False,
        )
        log = node_log.read_text(encoding="utf-8", errors="replace")
        assert driver.returncode == 0, driver.stderr + log
        result = json.loads(result_path.read_text(encoding="utf-8"))
        assert result["connected"], f"driver never connected to the node; node log:\n{log}"
        assert node.poll() is None, f"roslaunch ended early:\n{log}"
        assert "legdet_node-1] process has died" not in log, log
    finally:
        _stop(node)
    outputs: dict[str, dict[str, Any]] = result["outputs"]
    key_of = {s["stamp"]: s["key"] for s in result["scans"]}
    complete = {s["stamp"]: s["complete"] for s in result["scans"]}

    def _key(stamp: float) -> str:
        return str(key_of[stamp])

    # Every good scan got all four outputs, in the scan's frame and with its stamp.
    good = [s for s in steps if s["topic"] == "scan" and s["expect_output"]]
    assert all(complete[s["stamp"]] for s in good), log
    for s in good:
        out = outputs[_key(s["stamp"])]
        assert {out[n]["frame"] for n in ("legs", "people", "tracks")} == {"laser"}
        assert out["markers"][0]["action"] == 3  # DELETEALL first
        assert {m["frame"] for m in out["markers"]} == {"laser"}

    # People near the true positions (laser frame), over the good scans.
    beam_person = rec.beam_person()
    detected: list[bool] = []
    recalled: list[bool] = []
    for k in range(rec.n_scans):
        out = outputs[_key(T0 + float(rec.stamp[k]))]
        people = np.array(out["people"]["poses"], dtype=np.float64).reshape(-1, 4)[:, :2]
        truth = _truth_in_laser(rec, k, beam_person)
        detected.extend(_nearest(people, truth) <= MATCH_RADIUS_M)
        recalled.extend(_nearest(truth, people) <= MATCH_RADIUS_M)
        people_markers = [m for m in out["markers"] if m["ns"] == "legdet/people"]
        assert len(people_markers) == len(people)
    assert len(recalled) > 3 * rec.n_scans
    assert np.mean(detected) >= 0.6, f"precision {np.mean(detected):.2f}"  # 0.78 when written
    assert np.mean(recalled) >= 0.7, f"recall {np.mean(recalled):.2f}"  # 0.85 when written

    # Tracks with stable ids. A person matched to track a, later to track b while a still
    # exists, is an id switch (a track lost and started anew is not). The tracks also keep
    # their ids across the bad input between the two halves of the run.
    last_id: dict[int, int] = {}
    switches: list[tuple[int, int, int, int]] = []
    ids_at: list[dict[int, int]] = []
    for k in range(rec.n_scans):
        out = outputs[_key(T0 + float(rec.stamp[k]))]
        texts = [m for m in out["markers"] if m["ns"] == "legdet/track_ids"]
        tracks = np.array(out["tracks"]["poses"], dtype=np.float64).reshape(-1, 4)
        assert [m["type"] for m in texts] == [9] * len(tracks)  # TEXT_VIEW_FACING per track
        alive = {int(m["id"]) for m in texts}
        rows = np.flatnonzero(rec.person_scan == k)
        matched: dict[int, int] = {}
        for person, xy in zip(
            rec.person_id[rows], _laser(rec, k, rec.person_xy[rows]), strict=True
        ):
            d = np.hypot(tracks[:, 0] - xy[0], tracks[:, 1] - xy[1]) if len(tracks) else [np.inf]
            if np.min(d) <= MATCH_RADIUS_M:
                matched[int(person)] = int(texts[int(np.argmin(d))]["id"])
        for person, track in matched.items():
            before = last_id.get(person)
            if before is not None and before != track and before in alive:
                switches.append((k, person, before, track))
            last_id[person] = track
        ids_at.append(matched)
    assert not switches, f"id switches (scan, person, old id, new id): {switches}"
    ids_before, ids_after = ids_at[N_GOOD_BEFORE - 1], ids_at[N_GOOD_BEFORE]
    kept = [p for p in ids_before if ids_after.get(p) == ids_before[p]]
    assert len(kept) >= 5, f"tracks kept across the bad input: {kept} of {ids_before}"

    # The kernels were loaded before the node subscribed, so the first scan did not wait.
    assert "kernels ready in" in log
    # The launch arguments reached the config.
    assert "detect.max_leg_pair_distance_m=0.75" in log
    assert "detect.single_leg_min_probability=0.0" in log
    assert "track.max_misses=12" in log

    # The bad input: processed or dropped as documented, each with its warning.
    dark = outputs[_key(special["dark"])]
    assert dark["people"]["poses"] == []
    assert dark["legs"]["poses"] == []
    assert _key(special["malformed"]) not in outputs
    assert complete[special["short"]]
    assert "none of its 361 beams has a return" in log
    assert "wrong sign" in log
    assert "scan dropped" in log
    assert "beam count changed from 361 to 300" in log
    assert "beam count changed from 300 to 361" in log
    assert "/odom: odometry: position [nan" in log
    assert "odometry in frame 'map', expected ~fixed_frame 'odom'" in log
    # legdet's own log records reach rosout too (the detector's one-time sensor warning)
    assert "legdet.detect.detector: " in log


def test_node_publishes_in_the_fixed_frame_only_what_its_region_holds(
    ros_env: dict[str, str], tmp_path: Path
) -> None:
    # ~frame odom: legs, people and tracks in the odometry frame; ~fov and ~range: only the
    # people within 45 degrees of ahead and 6 m of the laser.
    node_log = tmp_path / "node.log"
    node = _start(
        [
            sys.executable,
            "-m",
            "legdet.ros.node",
            "_scan_topic:=/scan",
            "_odom_topic:=/odom",
            "_fixed_frame:=odom",
            "_frame:=odom",
            "_fov:=-45,45",
            "_range:=0,6",
            "_model:=simulator",
            "_single_leg_min_probability:=0",
        ],
        ros_env,
        node_log,
    )
    try:
        rec = _recording()
        steps = [_odom_step(rec, 0, T0 + float(rec.stamp[0]))]
        for k in range(rec.n_scans):
            if k + 1 < rec.n_scans:
                steps.append(_odom_step(rec, k + 1, T0 + float(rec.stamp[k + 1])))
            steps.append(_scan_step(rec, k, T0 + float(rec.stamp[k])))
        plan = tmp_path / "plan.json"
        plan.write_text(
            json.dumps(
                {"node": NODE, "scan_topic": "/scan", "odom_topic": "/odom", "steps": steps}
            ),
            encoding="utf-8",
        )
        result_path = tmp_path / "result.json"
        driver = subprocess.run(
            [sys.executable, str(DRIVER), str(plan), str(result_path)],
            env=ros_env,
            capture_output=True,
            text=True,
            timeout=400,
            check=False,
        )
        log = node_log.read_text(encoding="utf-8", errors="replace")
        assert driver.returncode == 0, driver.stderr + log
        result = json.loads(result_path.read_text(encoding="utf-8"))
        assert result["connected"], f"driver never connected to the node; node log:\n{log}"
    finally:
        _stop(node)
    key_of = {s["stamp"]: s["key"] for s in result["scans"]}
    beam_person = rec.beam_person()
    # A scan whose odometry has not reached the node yet is skipped (a warning), as documented.
    published = [
        k for k in range(rec.n_scans) if key_of[T0 + float(rec.stamp[k])] in result["outputs"]
    ]
    assert len(published) >= rec.n_scans - 2, log
    n_people = recalled = 0
    n_truth = 0
    for k in published:
        out = result["outputs"][str(key_of[T0 + float(rec.stamp[k])])]
        assert {out[n]["frame"] for n in ("legs", "people", "tracks")} == {"odom"}
        for name in ("legs", "people"):
            xy = np.array(out[name]["poses"], dtype=np.float64).reshape(-1, 4)[:, :2]
            laser = _laser(rec, k, xy)  # back into the laser frame with the scan's pose
            bearing = np.degrees(np.arctan2(laser[:, 1], laser[:, 0]))
            distance = np.hypot(laser[:, 0], laser[:, 1])
            assert np.all(np.abs(bearing) <= 45 + 5), (k, name, bearing)  # a leg's half width
            assert np.all(distance <= 6 + 0.3), (k, name, distance)
        people = np.array(out["people"]["poses"], dtype=np.float64).reshape(-1, 4)[:, :2]
        n_people += len(people)
        truth = _truth_in_laser(rec, k, beam_person)
        inside = (np.abs(np.degrees(np.arctan2(truth[:, 1], truth[:, 0]))) < 40) & (
            np.hypot(truth[:, 0], truth[:, 1]) < 5.5
        )
        n_truth += int(inside.sum())
        recalled += int(np.sum(_nearest(truth[inside], _laser(rec, k, people)) <= MATCH_RADIUS_M))
    assert n_truth >= len(published)  # the region holds people to find
    assert recalled >= 0.6 * n_truth, f"recalled {recalled} of {n_truth} inside the region"


def test_node_refuses_to_start_on_a_bad_parameter(ros_env: dict[str, str], tmp_path: Path) -> None:
    done = subprocess.run(
        [sys.executable, "-m", "legdet.ros.node", "_leg_treshold:=0.5"],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert done.returncode == 1
    assert "cannot start: ROS parameter ~leg_treshold: unknown" in done.stdout + done.stderr


def test_node_without_rospy_says_how_to_get_it(tmp_path: Path) -> None:
    plain = subprocess.run([sys.executable, "-c", "import rospy"], capture_output=True, check=False)
    if plain.returncode == 0:
        pytest.skip("rospy is importable in this interpreter without legdet's path")
    env = os.environ | {"LEGDET_ROS1_PATH": str(tmp_path / "no_ros_here")}
    done = subprocess.run(
        [sys.executable, "-m", "legdet.ros.node"],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert done.returncode == 1
    assert "cannot import rospy in " in done.stderr
    assert "install Debian's python3-rospy" in done.stderr
    assert "LEGDET_ROS1_PATH" in done.stderr
