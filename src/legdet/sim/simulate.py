"""Running a scenario: a sweep per scan, with the robot and the people moving during each sweep."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from legdet.config import SimConfig
from legdet.jit import packed
from legdet.sensors.laser import Scan, SensorSpec, sensor
from legdet.sim.people import Clothing, Crowd, Legs
from legdet.sim.raycast import Shapes, Sweep, cast_sweep
from legdet.sim.recording import Recording
from legdet.sim.sensor_model import measure
from legdet.sim.world import ObjectClass, World
from legdet.version import legdet_version

__all__ = [
    "LEG_ID_BASE",
    "RobotPath",
    "Scenario",
    "leg_object_ids",
    "simulate",
    "snapshot",
]

LEG_ID_BASE = 100_000
"""Object ids of legs: person p has left leg ``LEG_ID_BASE + 2 p`` and right leg one more."""


@dataclass(frozen=True)
class RobotPath:
    """Where the laser is over time: a polyline driven at constant speed, or a fixed pose.

    Attributes:
        waypoints: Path vertices in the world (m), shape (k, 2); one vertex means standing still.
        speed: Driving speed (m/s).
        yaw: Heading when standing still (rad); when driving, the heading follows the path.
        loop: Whether the path closes back to its first vertex and repeats.
    """

    waypoints: NDArray[np.float64]
    speed: float = 0.0
    yaw: float = 0.0
    loop: bool = True

    def pose_at(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        """Laser pose (x, y, yaw) at the given times (s), shape (len(t), 3)."""
        t = np.atleast_1d(np.asarray(t, np.float64))
        pts = np.asarray(self.waypoints, np.float64).reshape(-1, 2)
        if pts.shape[0] == 1 or self.speed == 0.0:
            return np.column_stack(
                [np.full(t.size, pts[0, 0]), np.full(t.size, pts[0, 1]), np.full(t.size, self.yaw)]
            )
        if self.loop:
            pts = np.vstack([pts, pts[:1]])
        steps = np.diff(pts, axis=0)
        lengths = np.hypot(steps[:, 0], steps[:, 1])
        cum = np.concatenate([[0.0], np.cumsum(lengths)])
        s = self.speed * t
        s = s % cum[-1] if self.loop else np.clip(s, 0.0, cum[-1])
        seg = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(lengths) - 1)
        u = (s - cum[seg]) / np.maximum(lengths[seg], 1e-12)
        xy = pts[seg] + u[:, None] * steps[seg]
        yaw = np.arctan2(steps[seg, 1], steps[seg, 0])
        return np.column_stack([xy, yaw])


@dataclass(frozen=True)
class Scenario:
    """Everything a simulated recording is made from.

    Attributes:
        name: Scenario name.
        seed: Seed it was made from (also seeds the sensor noise).
        world: Static primitives (walls, furniture, objects).
        crowd: The people.
        robot: The laser's path.
        sensor_name: Sensor preset.
        n_scans: Number of scans.
        scan_period: Time between scans (s).
    """

    name: str
    seed: int
    world: World
    crowd: Crowd
    robot: RobotPath
    sensor_name: str
    n_scans: int
    scan_period: float


def leg_object_ids(crowd: Crowd) -> NDArray[np.int32]:
    """Object ids of each person's left and right leg, shape (n_people, 2)."""
    pid = crowd.person_id.astype(np.int64)
    return np.stack([LEG_ID_BASE + 2 * pid, LEG_ID_BASE + 2 * pid + 1], axis=1).astype(np.int32)


def _ellipses(legs: Legs) -> NDArray[np.float64]:
    """Visible leg ellipses of every time as rows (cx, cy, a, b, yaw): shape (T, n_visible, 5).

    Visibility does not change over time (it is the clothing), so the rows line up across times.
    """
    mask = legs.visible[0].reshape(-1)
    n_t = legs.centre.shape[0]
    return np.concatenate(
        [
            legs.centre.reshape(n_t, -1, 2)[:, mask],
            legs.axes.reshape(n_t, -1, 2)[:, mask],
            legs.yaw.reshape(n_t, -1)[:, mask, None],
        ],
        axis=2,
    )


def _repeat(legs: Legs, n: int) -> Legs:
    """The legs of one time, repeated for ``n`` times (people standing still)."""
    return Legs(
        centre=np.repeat(legs.centre, n, axis=0),
        axes=np.repeat(legs.axes, n, axis=0),
        yaw=np.repeat(legs.yaw, n, axis=0),
        visible=np.repeat(legs.visible, n, axis=0),
    )


def _object_table(
    scenario: Scenario,
) -> tuple[NDArray[np.int32], NDArray[np.int8], NDArray[np.int32]]:
    w = scenario.world
    ids = np.concatenate([w.circle_id, w.line_id])
    classes = np.concatenate([w.circle_class, w.line_class])
    ids, first = np.unique(ids, return_index=True)
    classes = classes[first]
    legs = leg_object_ids(scenario.crowd)
    skirt = scenario.crowd.clothing == Clothing.SKIRT
    leg_classes = np.full(legs.shape, ObjectClass.LEG, np.int8)
    leg_classes[skirt, 0] = ObjectClass.LEGS_MERGED
    person = np.repeat(scenario.crowd.person_id[:, None], 2, axis=1)
    return (
        np.concatenate([ids, legs.reshape(-1)]).astype(np.int32),
        np.concatenate([classes, leg_classes.reshape(-1)]).astype(np.int8),
        np.concatenate([np.full(ids.size, -1), person.reshape(-1)]).astype(np.int32),
    )


def simulate(
    scenario: Scenario,
    config: SimConfig,
    progress: Callable[[int], None] | None = None,
) -> Recording:
    """Simulate every scan of a scenario.

    Each beam fires at its own time (``time_increment`` apart): the laser's pose and the legs are
    interpolated between the start and the end of the sweep, so moving legs appear as distorted
    as a real sweep makes them.

    Args:
        scenario: The scenario.
        config: Sensor model settings.
        progress: Called with the number of scans done, every 100 scans.

    Returns:
        The recording with its ground truth.
    """
    spec: SensorSpec = sensor(scenario.sensor_name)
    rng = np.random.default_rng([scenario.seed, 1])
    n = spec.n_beams
    n_scans = scenario.n_scans
    beam = np.arange(n, dtype=np.float64)
    frac = beam / max(n - 1, 1)
    sweep = spec.time_increment * (n - 1)
    full_circle = abs(spec.angle_increment) * n >= 2.0 * math.pi - 0.5 * abs(spec.angle_increment)
    crowd = scenario.crowd
    world = scenario.world
    obj_ids, obj_classes, obj_person = _object_table(scenario)

    # Everything but the ray casting is computed for all scans at once.
    stamps = np.arange(n_scans, dtype=np.float64) * scenario.scan_period
    start_pose = scenario.robot.pose_at(stamps)
    end_pose = scenario.robot.pose_at(stamps + sweep)
    dyaw = np.remainder(end_pose[:, 2] - start_pose[:, 2] + math.pi, 2.0 * math.pi) - math.pi
    ox = start_pose[:, :1] + frac * (end_pose[:, :1] - start_pose[:, :1])
    oy = start_pose[:, 1:2] + frac * (end_pose[:, 1:2] - start_pose[:, 1:2])
    heading = (
        start_pose[:, 2:] + frac * dyaw[:, None] + spec.angle_min + spec.angle_increment * beam
    )
    moved = np.hypot(end_pose[:, 0] - start_pose[:, 0], end_pose[:, 1] - start_pose[:, 1])
    if np.any(crowd.speed > 0.0):
        legs0 = crowd.legs_at(stamps)
        ell0 = _ellipses(legs0)
        ell1 = _ellipses(crowd.legs_at(stamps + sweep))
        centre = crowd.centre_at(stamps)
        keypoints = crowd.keypoints_at(stamps)
    else:  # nobody moves: one evaluation serves every scan
        legs0 = _repeat(crowd.legs_at(np.zeros(1)), n_scans)
        ell0 = ell1 = _ellipses(legs0)
        centre = np.repeat(crowd.centre_at(np.zeros(1)), n_scans, axis=0)
        keypoints = np.repeat(crowd.keypoints_at(np.zeros(1)), n_scans, axis=0)
    visible_ids = leg_object_ids(crowd).reshape(-1)[legs0.visible[0].reshape(-1)] if n_scans else []
    ids = np.concatenate([world.circle_id, visible_ids, world.line_id, [-1]]).astype(np.int32)

    distance = np.empty((n_scans, n))
    hit = np.empty((n_scans, n), np.int64)
    cos_inc = np.empty((n_scans, n))
    for k in range(n_scans):
        beams = Sweep(
            ox[k],
            oy[k],
            heading[k],
            frac,
            spec.angle_increment,
            full_circle,
            spec.range_max,
            float(moved[k]),
        )
        shapes = Shapes(world.circles, ell0[k], ell1[k], world.lines)
        distance[k], hit[k], cos_inc[k] = cast_sweep(packed(beams), packed(shapes))
        if progress is not None and (k + 1) % 500 == 0:
            progress(k + 1)
    ranges, mixed = measure(distance, cos_inc, spec, config, rng)
    hit_id = ids[hit]
    class_table = np.zeros(ids.size, np.int8)
    order = np.argsort(obj_ids)
    found = np.searchsorted(obj_ids[order], ids[:-1])
    class_table[:-1] = obj_classes[order][np.minimum(found, obj_ids.size - 1)]
    hit_class = class_table[hit]

    n_people = crowd.n_people
    return Recording(
        scenario=scenario.name,
        seed=scenario.seed,
        sensor_name=spec.name,
        stamp=stamps,
        ranges=ranges,
        hit_id=hit_id,
        hit_class=hit_class,
        mixed=mixed,
        robot_pose=start_pose,
        person_scan=np.repeat(np.arange(n_scans), n_people),
        person_id=np.tile(crowd.person_id, n_scans),
        person_pose=np.tile(crowd.pose, n_scans),
        person_xy=centre.reshape(-1, 2),
        leg_xy=legs0.centre.reshape(-1, 2, 2),
        leg_visible=legs0.visible.reshape(-1, 2),
        keypoints=keypoints.reshape(-1, 5, 3),
        object_id=obj_ids,
        object_class=obj_classes,
        object_person=obj_person,
        world=world,
        metadata={
            "legdet_version": legdet_version(),
            "sim_config": config.model_dump_json(),
            "scan_period": str(scenario.scan_period),
        },
    )


def snapshot(
    world: World,
    spec: SensorSpec,
    config: SimConfig,
    rng: np.random.Generator,
    pose: tuple[float, float, float] = (0.0, 0.0, 0.0),
    stamp: float = 0.0,
) -> tuple[Scan, NDArray[np.int32], NDArray[np.int8]]:
    """Scan a static world once from a fixed pose, with the full sensor model.

    Args:
        world: The world.
        spec: The sensor.
        config: Sensor model settings.
        rng: Source of the noise.
        pose: Laser pose in the world (x m, y m, yaw rad).
        stamp: Time of the scan (s).

    Returns:
        The scan, and per beam the object id hit (-1 none) and its ObjectClass (0 none).
    """
    n = spec.n_beams
    heading = pose[2] + spec.angle_min + spec.angle_increment * np.arange(n, dtype=np.float64)
    full_circle = abs(spec.angle_increment) * n >= 2.0 * math.pi - 0.5 * abs(spec.angle_increment)
    sweep = Sweep(
        np.full(n, float(pose[0])),
        np.full(n, float(pose[1])),
        heading,
        np.zeros(n),
        spec.angle_increment,
        full_circle,
        spec.range_max,
        0.0,
    )
    shapes = Shapes.static(world.circles, world.lines)
    dist, hit, cos_inc = cast_sweep(packed(sweep), packed(shapes))
    ranges, _ = measure(dist, cos_inc, spec, config, rng)
    ids = np.concatenate([world.circle_id, world.line_id, np.array([-1], np.int32)])
    classes = np.concatenate([world.circle_class, world.line_class, np.array([0], np.int8)])
    return spec.make_scan(ranges[0], stamp=stamp), ids[hit], classes[hit]
