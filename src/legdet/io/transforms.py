"""Planar transforms between frames, from a bag's ``/tf``, ``/tf_static`` and odometry, or a file.

A :class:`FrameTree` holds, for each child frame, its pose in its parent frame over time: the
``geometry_msgs/TransformStamped`` of ``tf2_msgs/TFMessage`` topics (``/tf``, and ``/tf_static``
whose transforms hold at all times), the pose of ``nav_msgs/Odometry`` messages (``header.frame_id``
the parent, ``child_frame_id`` the child), and static poses from a TOML file
(:func:`read_static_poses`). Poses are planar: ``(x m, y m, yaw rad)``; z, roll and pitch are
dropped (a 2D laser's world). Frame names lose a leading ``/`` (ROS 1 style).

:meth:`FrameTree.lookup` chains the transforms from one frame to another through their common
ancestor, at the stamps asked: a moving edge takes its nearest pose within a tolerance (no
interpolation, as for the tracker's odometry), a static edge holds at every stamp.

The static-pose file names each frame as a table with its parent and pose::

    [left_laser]
    parent = "base_link"
    x = 0.25       # m
    y = 0.30       # m
    yaw_deg = 90.0
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from legdet.config import read_toml
from legdet.errors import DataFileError
from legdet.io.bags import read_messages, topic_types
from legdet.io.sync import nearest_by_stamp

__all__ = [
    "ODOMETRY",
    "TF_MESSAGE",
    "FrameEdge",
    "FrameTree",
    "compose",
    "invert",
    "read_frame_tree",
    "read_static_poses",
    "yaw_of",
]

TF_MESSAGE = "tf2_msgs/msg/TFMessage"
ODOMETRY = "nav_msgs/msg/Odometry"
_STATIC_TOPIC = "/tf_static"


def yaw_of(x: float, y: float, z: float, w: float) -> float:
    """Return the rotation about z (rad) of a quaternion (x, y, z, w)."""
    return float(np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))


def _frame(name: str) -> str:
    return str(name).lstrip("/")


def compose(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return the planar poses ``a * b``: pose ``b`` (given in frame ``a``) in ``a``'s parent.

    Args:
        a: Poses ``(x, y, yaw)``, shape (n, 3) or (3,).
        b: Poses, the same shape (or broadcastable).

    Returns:
        Shape (n, 3); yaw wrapped to [-pi, pi].
    """
    a = np.asarray(a, np.float64).reshape(-1, 3)
    b = np.asarray(b, np.float64).reshape(-1, 3)
    c, s = np.cos(a[:, 2]), np.sin(a[:, 2])
    yaw = a[:, 2] + b[:, 2]
    return np.stack(
        [
            a[:, 0] + c * b[:, 0] - s * b[:, 1],
            a[:, 1] + s * b[:, 0] + c * b[:, 1],
            np.arctan2(np.sin(yaw), np.cos(yaw)),
        ],
        axis=1,
    )


def invert(a: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return the inverse planar poses: ``compose(invert(a), a)`` is the identity.

    Args:
        a: Poses ``(x, y, yaw)``, shape (n, 3) or (3,).

    Returns:
        Shape (n, 3).
    """
    a = np.asarray(a, np.float64).reshape(-1, 3)
    c, s = np.cos(a[:, 2]), np.sin(a[:, 2])
    return np.stack([-(c * a[:, 0] + s * a[:, 1]), s * a[:, 0] - c * a[:, 1], -a[:, 2]], axis=1)


@dataclass(frozen=True)
class FrameEdge:
    """The pose of a child frame in its parent frame over time.

    Attributes:
        parent: Parent frame.
        child: Child frame.
        stamp: Time of each pose (s), shape (n,); empty for a static edge.
        pose: ``(x m, y m, yaw rad)`` in the parent frame, shape (n, 3); one row when static.
        source: Where it came from (``bag:/tf``, a file), for messages.
    """

    parent: str
    child: str
    stamp: NDArray[np.float64]
    pose: NDArray[np.float64]
    source: str

    @property
    def is_static(self) -> bool:
        """Whether the pose holds at every time."""
        return self.stamp.size == 0

    def at(
        self, stamps: NDArray[np.float64], tolerance_s: float
    ) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """Return the pose at each stamp, and whether one lies within the tolerance."""
        if self.is_static:
            return np.repeat(self.pose[:1], stamps.size, axis=0), np.ones(stamps.size, bool)
        nearest = nearest_by_stamp(self.stamp, stamps, tolerance_s)
        found = nearest >= 0
        poses = np.zeros((stamps.size, 3))
        poses[found] = self.pose[nearest[found]]
        return poses, found


@dataclass(frozen=True)
class FrameTree:
    """Frames linked by planar transforms: each child frame has one parent.

    Raises DataFileError when the transforms form a cycle.

    Attributes:
        edges: The edge of each child frame, by child frame name.
        where: What the transforms were read from, for messages (a bag, files).
    """

    edges: Mapping[str, FrameEdge] = field(default_factory=dict)
    where: str = "transforms"

    def __post_init__(self) -> None:
        for name in self.edges:
            self._chain(name)  # raises on a cycle

    @property
    def frames(self) -> list[str]:
        """Every frame named, sorted."""
        names = set(self.edges) | {e.parent for e in self.edges.values()}
        return sorted(names)

    def merged(self, other: FrameTree) -> FrameTree:
        """Return this tree with the edges of another (the other's win where both name a child).

        Raises:
            DataFileError: If the result has a cycle.
        """
        return FrameTree({**self.edges, **other.edges}, f"{self.where} and {other.where}")

    def _chain(self, frame: str) -> list[str]:
        """The frame and its ancestors up to the root."""
        chain = [frame]
        while chain[-1] in self.edges:
            parent = self.edges[chain[-1]].parent
            if parent in chain:
                msg = f"{self.where}: transforms form a cycle: {' -> '.join([*chain, parent])}"
                raise DataFileError(msg)
            chain.append(parent)
        return chain

    def _to_ancestor(
        self, chain: list[str], stamps: NDArray[np.float64], tolerance_s: float
    ) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """Pose of ``chain[0]`` in ``chain[-1]`` at each stamp, chaining its edges."""
        pose = np.zeros((stamps.size, 3))
        found = np.ones(stamps.size, bool)
        for child in reversed(chain[:-1]):
            edge_pose, edge_found = self.edges[child].at(stamps, tolerance_s)
            pose = compose(pose, edge_pose)
            found &= edge_found
        return pose, found

    def lookup(
        self, target: str, source: str, stamps: ArrayLike, tolerance_s: float
    ) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """Return the pose of frame ``source`` in frame ``target`` at each stamp.

        A position ``p`` in ``source`` is ``compose(pose, p)`` in ``target``.

        Args:
            target: The frame to express things in (``odom``, ``base_link``).
            source: The frame they are in (a laser's).
            stamps: Times (s), shape (m,).
            tolerance_s: Largest time between a stamp and the pose of a moving edge (s).

        Returns:
            Poses ``(x, y, yaw)``, shape (m, 3), and whether each stamp has every transform of
            the chain within the tolerance (rows without are zero).

        Raises:
            DataFileError: If a frame is unknown or the two are not linked; the message lists
                the frames there are.
        """
        target, source = _frame(target), _frame(source)
        query = np.asarray(stamps, np.float64).reshape(-1)
        known = self.frames
        for name in (target, source):
            if name not in known:
                msg = (
                    f"{self.where}: no transform to or from frame {name!r}; frames: "
                    f"{', '.join(known) or 'none'}"
                )
                raise DataFileError(msg)
        up_source, up_target = self._chain(source), self._chain(target)
        common = next((f for f in up_source if f in up_target), None)
        if common is None:
            msg = (
                f"{self.where}: frames {source!r} and {target!r} are not linked by transforms "
                f"({source!r} leads to {up_source[-1]!r}, {target!r} to {up_target[-1]!r})"
            )
            raise DataFileError(msg)
        src_pose, src_found = self._to_ancestor(
            up_source[: up_source.index(common) + 1], query, tolerance_s
        )
        tgt_pose, tgt_found = self._to_ancestor(
            up_target[: up_target.index(common) + 1], query, tolerance_s
        )
        pose = compose(invert(tgt_pose), src_pose)
        found = src_found & tgt_found
        pose[~found] = 0.0
        return pose, found


def _planar(translation: Any, rotation: Any) -> tuple[float, float, float]:  # noqa: ANN401 - rosbags dataclasses
    yaw = yaw_of(float(rotation.x), float(rotation.y), float(rotation.z), float(rotation.w))
    return float(translation.x), float(translation.y), yaw


def _seconds(stamp: Any, t_ns: int) -> float:  # noqa: ANN401 - a rosbags Time
    sec, nanosec = int(stamp.sec), int(stamp.nanosec)
    return sec + nanosec * 1e-9 if (sec or nanosec) else t_ns * 1e-9


def _transforms_of(
    path: Path, topic: str, msgtype: str
) -> Iterable[tuple[str, str, float, tuple[float, float, float]]]:
    """(parent, child, stamp s, pose) of every transform on one topic."""
    where = f"{path}:{topic}"
    for t_ns, message in read_messages(path, topic):
        if msgtype == TF_MESSAGE:
            for t in message.transforms:
                pose = _planar(t.transform.translation, t.transform.rotation)
                yield (
                    _frame(t.header.frame_id),
                    _frame(t.child_frame_id),
                    _seconds(t.header.stamp, t_ns),
                    pose,
                )
        else:
            child = _frame(message.child_frame_id)
            if not child:
                msg = f"{where}: odometry without child_frame_id; expected the robot's frame"
                raise DataFileError(msg)
            p = message.pose.pose
            yield (
                _frame(message.header.frame_id),
                child,
                _seconds(message.header.stamp, t_ns),
                _planar(p.position, p.orientation),
            )


def read_frame_tree(path: Path, *, frame: str) -> FrameTree:
    """Read every transform of a bag: its ``TFMessage`` topics and its odometry topics.

    Args:
        path: A ROS 1 ``.bag`` file, a ROS 2 bag directory, or its ``.db3``/``.mcap`` file.
        frame: The frame asked for, named in the error when the bag has no transforms.

    Returns:
        The frames and their transforms; ``/tf_static`` edges are static, the others move.

    Raises:
        DataFileError: If the bag cannot be read, has neither tf nor odometry (the message lists
            its topics), a frame has two parents, or the transforms form a cycle.
    """
    path = Path(path)
    types = topic_types(path)
    chosen = sorted(t for t, m in types.items() if m in (TF_MESSAGE, ODOMETRY))
    if not chosen:
        listed = ", ".join(f"{t} ({types[t]})" for t in sorted(types)) or "none"
        msg = (
            f"{path}: no transforms to put outputs in frame {frame!r}: no {TF_MESSAGE} "
            f"(/tf, /tf_static) or {ODOMETRY} topic; topics: {listed}"
        )
        raise DataFileError(msg)
    series: dict[str, tuple[str, str, list[float], list[tuple[float, float, float]]]] = {}
    for topic in chosen:
        static = topic == _STATIC_TOPIC
        for parent, child, stamp, pose in _transforms_of(path, topic, types[topic]):
            source = f"{path}:{topic}"
            held = series.setdefault(child, (parent, source, [], []))
            if held[0] != parent:
                msg = (
                    f"{path}: frame {child!r} has two parents, {held[0]!r} ({held[1]}) and "
                    f"{parent!r} ({source}); expected one"
                )
                raise DataFileError(msg)
            if static:  # the last static transform of a frame holds
                held[2].clear()
                held[3].clear()
                held[3].append(pose)
                series[child] = (parent, f"{source} (static)", held[2], held[3])
            else:
                held[2].append(stamp)
                held[3].append(pose)
    edges = {
        child: FrameEdge(
            parent,
            child,
            np.array([] if source.endswith("(static)") else stamps, np.float64),
            np.array(poses, np.float64).reshape(-1, 3),
            source,
        )
        for child, (parent, source, stamps, poses) in series.items()
    }
    return FrameTree(edges, str(path))


def read_static_poses(path: Path) -> FrameTree:
    """Read static frame poses from a TOML file (layout in the module docstring).

    Args:
        path: The file.

    Returns:
        A tree of static edges.

    Raises:
        DataFileError: If the file cannot be read or parsed, or a table lacks its parent or
            has a bad value; the message names the file, frame and field.
    """
    path = Path(path)
    data = read_toml(path, DataFileError, "frame poses")
    edges: dict[str, FrameEdge] = {}
    for name, table in data.items():
        where = f"{path}: [{name}]"
        if not isinstance(table, dict):
            msg = f"{where}: expected a table with parent, x, y, yaw_deg; got {table!r}"
            raise DataFileError(msg)
        unknown = sorted(set(table) - {"parent", "x", "y", "yaw_deg"})
        if unknown:
            msg = f"{where}: unknown field {unknown[0]!r}; expected parent, x, y, yaw_deg"
            raise DataFileError(msg)
        parent = table.get("parent")
        if not isinstance(parent, str) or not _frame(parent):
            msg = f"{where}: parent = {parent!r}; expected the parent frame's name"
            raise DataFileError(msg)
        values = []
        for key in ("x", "y", "yaw_deg"):
            value = table.get(key, 0.0)
            if isinstance(value, bool) or not isinstance(value, int | float):
                msg = f"{where}: {key} = {value!r}; expected a number"
                raise DataFileError(msg)
            if not math.isfinite(value):
                msg = f"{where}: {key} = {value!r}; expected a finite number"
                raise DataFileError(msg)
            values.append(float(value))
        pose = np.array([[values[0], values[1], math.radians(values[2])]])
        edges[_frame(name)] = FrameEdge(_frame(parent), _frame(name), np.zeros(0), pose, str(path))
    return FrameTree(edges, str(path))


def frame_tree(source: Path, frame: str, static_poses: Path | None = None) -> FrameTree:
    """Return the transforms of a scan source: its bag's, with a file's static poses added.

    Args:
        source: A bag (its tf and odometry are read) or a scan file (which has none).
        frame: The frame asked for, named in the error when there are no transforms.
        static_poses: A TOML file of static poses (:func:`read_static_poses`), or None.

    Returns:
        The bag's transforms and the file's (the file's win for a frame both name).

    Raises:
        DataFileError: If there are no transforms at all (the message lists the bag's topics),
            or a file cannot be read.
    """
    source = Path(source)
    static = None if static_poses is None else read_static_poses(static_poses)
    is_bag = source.is_dir() or source.suffix.lower() in (".bag", ".db3", ".mcap")
    if not is_bag:
        if static is None:
            msg = (
                f"{source}: a scan file has no transforms to put outputs in frame {frame!r}; "
                "give the laser's pose in a file of static poses"
            )
            raise DataFileError(msg)
        return static
    types = topic_types(source)
    if static is not None and not any(m in (TF_MESSAGE, ODOMETRY) for m in types.values()):
        return static
    tree = read_frame_tree(source, frame=frame)
    return tree if static is None else tree.merged(static)
