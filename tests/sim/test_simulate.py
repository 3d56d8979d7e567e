"""The simulator end to end: sweeps, sensor model, scenarios, recordings, bags, labels."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from legdet.cli.main import app
from legdet.config import Config, SimConfig
from legdet.errors import DataFileError, ScanError
from legdet.io import read_messages, read_scans
from legdet.jit import packed
from legdet.sensors.laser import SENSORS, sensor
from legdet.sim.export import write_recording_bag
from legdet.sim.labels import labelled_features
from legdet.sim.people import Pose, concat, sample_sitting, sample_standing
from legdet.sim.raycast import Shapes, Sweep, cast_sweep
from legdet.sim.recording import read_recording, write_recording
from legdet.sim.scenarios import make_scenario
from legdet.sim.sensor_model import measure
from legdet.sim.simulate import RobotPath, Scenario, simulate
from legdet.sim.world import ObjectClass, World

EXACT = SimConfig(noise_scale=0.0, mixed_pixel_prob=0.0, dropout_prob=0.0, grazing_limit_deg=90.0)


def _sweep(
    ellipse0: list[float], ellipse1: list[float], n: int = 361, inc: float = math.radians(0.5)
) -> np.ndarray:
    heading = -math.pi / 2 + inc * np.arange(n, dtype=np.float64)
    sweep = Sweep(np.zeros(n), np.zeros(n), heading, np.arange(n) / (n - 1), inc, False, 8.0, 0.0)
    shapes = Shapes(np.zeros((0, 3)), np.array([ellipse0]), np.array([ellipse1]), np.zeros((0, 4)))
    dist, _, _ = cast_sweep(packed(sweep), packed(shapes))
    return np.asarray(dist)


def test_ellipse_ray_cast_matches_the_analytic_distance() -> None:
    # An ellipse with semi-axes 0.3 (along x) and 0.1 at (2, 0): the beam along x hits at 1.7.
    dist = _sweep([2.0, 0.0, 0.3, 0.1, 0.0], [2.0, 0.0, 0.3, 0.1, 0.0])
    assert dist[180] == pytest.approx(1.7)
    # Turned by 90 degrees it shows its 0.1 semi-axis: hit at 1.9.
    dist = _sweep([2.0, 0.0, 0.3, 0.1, math.pi / 2], [2.0, 0.0, 0.3, 0.1, math.pi / 2])
    assert dist[180] == pytest.approx(1.9)


def test_sweep_distortion_of_a_moving_leg_has_the_expected_size() -> None:
    # Beams turn counter-clockwise at omega = inc / dt; at distance d they sweep sideways at
    # d * omega. A leg of radius r moving sideways at v in the same direction stays in the beams
    # longer and looks 2 r / (1 - v / (d omega)) wide instead of 2 r.
    n, inc = 361, math.radians(0.5)
    sweep_s = 0.5  # a slow sweep makes the effect large
    omega = inc * (n - 1) / sweep_s
    d, r, v = 2.0, 0.15, 3.0
    still = np.isfinite(_sweep([d, 0.0, r, r, 0.0], [d, 0.0, r, r, 0.0])).sum()
    y0 = -v * sweep_s / 2.0  # centred in the middle of the sweep
    moving = np.isfinite(_sweep([d, y0, r, r, 0.0], [d, y0 + v * sweep_s, r, r, 0.0])).sum()
    expected = still / (1.0 - v / (d * omega))
    assert moving == pytest.approx(expected, abs=1.5)
    assert moving > still + 3  # the effect is real, not rounding


def test_sensor_model_noise_grazing_dropouts_and_mixed_pixels() -> None:
    spec = sensor("sick_lms200")
    rng = np.random.default_rng(0)
    exact = np.full((200, 361), 4.0)
    cos_inc = np.ones((200, 361))
    ranges, _ = measure(
        exact, cos_inc, spec, SimConfig(mixed_pixel_prob=0.0, dropout_prob=0.0), rng
    )
    assert np.std(ranges - 4.0) == pytest.approx(spec.range_noise_m, rel=0.05)
    cos_inc[:, :10] = math.cos(math.radians(75.0))
    ranges, _ = measure(
        exact, cos_inc, spec, EXACT.model_copy(update={"grazing_limit_deg": 70.0}), rng
    )
    assert np.isnan(ranges[:, :10]).all()
    assert np.isfinite(ranges[:, 10:]).all()
    ranges, _ = measure(
        exact, np.ones_like(exact), spec, EXACT.model_copy(update={"dropout_prob": 0.1}), rng
    )
    assert np.isnan(ranges).mean() == pytest.approx(0.1, abs=0.01)
    step = np.full((1, 361), 6.0)
    step[0, :180] = 2.0
    ranges, mixed = measure(
        step, np.ones_like(step), spec, EXACT.model_copy(update={"mixed_pixel_prob": 1.0}), rng
    )
    (beam,) = np.flatnonzero(mixed[0])
    assert beam in (179, 180)
    assert 2.0 < ranges[0, beam] < 6.0
    far = np.full((1, 361), np.inf)
    far[0, 0] = 9.0
    ranges, _ = measure(far, np.ones_like(far), spec, EXACT, rng)
    assert np.isposinf(ranges).all()  # nothing hit, or beyond 8 m: free space


def test_simulation_is_deterministic_under_a_seed() -> None:
    a = simulate(make_scenario("random", 3, 20), SimConfig())
    b = simulate(make_scenario("random", 3, 20), SimConfig())
    c = simulate(make_scenario("random", 4, 20), SimConfig())
    np.testing.assert_array_equal(a.ranges, b.ranges)
    np.testing.assert_array_equal(a.hit_id, b.hit_id)
    np.testing.assert_array_equal(a.keypoints, b.keypoints)
    assert not np.array_equal(a.ranges, c.ranges, equal_nan=True)


def _known_scene() -> Scenario:
    """One person standing with feet apart 2 m ahead, a chair to the side, a wall behind."""
    rng = np.random.default_rng(1)
    person = sample_standing(rng, 1, (0.0, 0.0, 0.0, 0.0), first_id=0)
    person = replace(
        person,
        position=np.array([[2.0, 0.0]]),
        path=np.array([[[2.0, 0.0], [2.0, 0.0]]]),
        yaw=np.array([0.0]),  # facing away from the sensor: feet side by side along y
        clothing=np.array([0], np.int8),
        stance_width_m=np.array([0.4]),
    )
    chair = World.merge(
        [
            World.circle(x, y, 0.015, 7, ObjectClass.FURNITURE_LEG)
            for x, y in ((2.0, 1.5), (2.4, 1.5), (2.0, 1.9), (2.4, 1.9))
        ]
    )
    wall = World.polyline([[4.0, -3.0], [4.0, 3.0]], 1, ObjectClass.WALL)
    return Scenario(
        name="known",
        seed=0,
        world=World.merge([wall, chair]),
        crowd=concat([person]),
        robot=RobotPath(np.zeros((1, 2))),
        sensor_name="sick_lms200",
        n_scans=3,
        scan_period=1.0 / 75.0,
    )


def test_labels_of_a_known_scene_are_right() -> None:
    recording = simulate(_known_scene(), EXACT)
    table = labelled_features(recording, Config())
    first = table.scan_index == 0
    labels = table.label[first]
    y = table.y[first]
    # Facing +x, the feet are 0.4 m apart along y: legs near (2, -0.2) and (2, 0.2).
    legs = np.flatnonzero(labels == 1)
    assert legs.size == 2
    np.testing.assert_allclose(np.sort(y[legs]), [-0.2, 0.2], atol=0.05)
    np.testing.assert_allclose(table.x[first][legs], 2.0, atol=0.1)
    # The chair legs and the wall are not legs.
    assert np.sum(labels == 0) >= 3
    assert np.all(labels[np.abs(y) > 1.0] == 0)
    assert np.all(table.label >= 0)  # nothing ambiguous in this scene


def test_scenarios_are_the_papers() -> None:
    group = make_scenario("group", 0, 5)
    assert group.crowd.n_people == 25
    assert np.sum(group.crowd.pose == Pose.STANDING) == 13
    assert np.sum(group.crowd.pose == Pose.SITTING) == 12
    assert np.sum(group.world.circle_class == ObjectClass.FURNITURE_LEG) == 48
    assert group.robot.speed > 0
    path = group.robot.pose_at(np.linspace(0, 120, 400))[:, :2]
    gap = np.hypot(*(path[:, None, :] - group.crowd.position[None]).transpose(2, 0, 1)).min()
    assert gap > 0.5  # the robot drives among the people, not through them
    single = make_scenario("single", 0, 5)
    assert single.crowd.n_people == 1
    assert single.crowd.speed[0] > 0
    assert single.robot.speed == 0
    assert single.world.circles.size == single.world.lines.size == 0
    objects = make_scenario("objects", 0, 5)
    assert objects.crowd.n_people == 0
    radii = objects.world.circles[:, 2]
    assert radii.min() < 0.05
    assert radii.max() > 0.2
    with pytest.raises(ScanError, match="no scenario 'crowd'; scenarios: single, group"):
        make_scenario("crowd", 0, 5)


def test_group_scans_show_people_and_chairs() -> None:
    recording = simulate(make_scenario("group", 0, 30), SimConfig())
    classes = set(np.unique(recording.hit_class).tolist())
    assert {ObjectClass.LEG, ObjectClass.FURNITURE_LEG, ObjectClass.WALL} <= classes
    table = labelled_features(recording, Config())
    assert np.sum(table.label == 1) > 30 * 5
    assert np.sum(table.label == 0) >= 20  # walls and chair legs


def test_recording_round_trip_and_bag(tmp_path: Path) -> None:
    recording = simulate(make_scenario("group", 0, 6), SimConfig())
    write_recording(recording, tmp_path / "rec")
    back = read_recording(tmp_path / "rec")
    np.testing.assert_array_equal(back.ranges, recording.ranges)
    np.testing.assert_array_equal(back.hit_id, recording.hit_id)
    np.testing.assert_array_equal(back.keypoints, recording.keypoints)
    np.testing.assert_array_equal(back.world.circles, recording.world.circles)
    np.testing.assert_array_equal(back.beam_person(), recording.beam_person())
    write_recording_bag(recording, tmp_path / "bag")
    scans = list(read_scans(tmp_path / "bag", "/scan"))
    assert len(scans) == 6
    np.testing.assert_array_equal(scans[2].ranges, recording.ranges[2])
    people = list(read_messages(tmp_path / "bag", "/people"))
    assert len(people) == 6
    assert len(people[0][1].poses) == 25
    with pytest.raises(DataFileError, match=r"scans\.parquet is missing"):
        read_recording(tmp_path)


def test_other_sensors_simulate() -> None:
    for name in ("hokuyo_utm30lx", "rplidar_a2"):
        recording = simulate(make_scenario("random", 1, 3, name), SimConfig())
        assert recording.ranges.shape == (3, SENSORS[name].n_beams)
        assert np.isfinite(recording.ranges).any()


def test_cli_simulate_writes_recordings_and_bags(tmp_path: Path) -> None:
    result = CliRunner().invoke(
        app, ["simulate", "--scenario", "group", "--scans", "4", "--out", str(tmp_path), "--bag"]
    )
    assert result.exit_code == 0, result.output
    assert "group" in result.output
    assert read_recording(tmp_path / "group").n_scans == 4
    assert len(list(read_scans(tmp_path / "group_bag", "/scan"))) == 4


def test_sitting_people_sit_in_front_of_their_chairs() -> None:
    chairs = np.array([[0.0, 0.0, 0.0], [3.0, 0.0, math.pi]])
    crowd = sample_sitting(np.random.default_rng(0), 2, chairs, first_id=0)
    legs = crowd.legs_at(0.0)
    forward = (legs.centre - chairs[:, None, :2]) @ np.array([1.0, 0.0])
    assert np.all(forward[0] > 0.0)  # facing +x: shins in front of the chair centre
    assert np.all(forward[1] < 0.0)  # facing -x
