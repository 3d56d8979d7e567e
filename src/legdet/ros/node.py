"""The ROS 1 node ``legdet_node``: laser scans in; legs, people and tracks out.

A thin rospy adapter over :class:`~legdet.detect.detector.LegDetector` and
:class:`~legdet.track.tracker.Tracker`; every conversion lives in the ROS-free
:mod:`legdet.ros.convert`, :mod:`legdet.ros.params` and :mod:`legdet.detect.markers` (the poses
and markers of every legdet output). This is the only module that imports
rospy and ROS messages, and only inside functions, so ``import legdet.ros.node`` works without
ROS.

Subscribes to ``~scan_topic`` (``sensor_msgs/LaserScan``) and optionally ``~odom_topic``
(``nav_msgs/Odometry``); publishes, in each scan's frame (or ``~frame``, the odometry's fixed
frame, when set) with its stamp:

* ``~legs``, ``~people`` (``geometry_msgs/PoseArray``, identity orientation),
* ``~tracks`` (``geometry_msgs/PoseArray``, orientation = direction of motion, yaw 0 when still),
* ``~markers`` (``visualization_msgs/MarkerArray``, see :func:`legdet.detect.markers.markers`).

Bad input never stops the node. A malformed scan (fields that contradict each other) is dropped;
a scan without any return, or with another beam count than the one before, is processed; an
odometry message with NaN or in another frame than ``~fixed_frame`` is ignored; with ``~frame``
set, a scan without odometry near its stamp is skipped. Each gives a warning naming the topic
and the values, at most once per ``~warning_period`` seconds per kind.

``~fov`` and ``~range`` (``LOW,HIGH`` in degrees and metres) make the beams outside them free
(:func:`legdet.sensors.region.crop_scan`); ``~frame`` (the odometry's ``~fixed_frame``)
publishes legs, people and tracks there, tracked there.

Run it with ``python -m legdet.ros.node`` (remappings and ``_param:=value`` work as usual).
rospy from Debian (``python3-rospy``) lives in ``/usr/lib/python3/dist-packages``; when rospy is
not importable, that folder (or the ``LEGDET_ROS1_PATH`` ones) is appended at the END of
``sys.path``, so legdet's own dependencies of the running interpreter still come first.
"""

from __future__ import annotations

import logging
import os
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import replace
from types import ModuleType
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from numpy.typing import NDArray

from legdet.detect.frames import detections_in_frame
from legdet.detect.markers import (
    Marker,
    leg_poses,
    markers,
    people_poses,
    track_poses,
    yaw_quaternion,
)
from legdet.errors import LegdetError
from legdet.ros.convert import (
    OdometryBuffer,
    WarningThrottle,
    odometry_pose,
    scan_from_message,
    scan_warnings,
    stamp_seconds,
)
from legdet.ros.params import NodeSettings, config_changes, node_settings
from legdet.sensors.region import crop_scan

if TYPE_CHECKING:  # imported when the node starts: they load the model engines
    from legdet.results.detections import Detections
    from legdet.results.tracks import Tracks

__all__ = ["DEBIAN_ROS1_PATH", "ROS1_PATH_ENV", "LegdetNode", "load_rospy", "main"]

DEBIAN_ROS1_PATH = "/usr/lib/python3/dist-packages"
"""Where Debian's ROS 1 Python packages (python3-rospy, python3-sensor-msgs, ...) live."""

ROS1_PATH_ENV = "LEGDET_ROS1_PATH"
"""Environment variable: folders (``os.pathsep``-separated) that hold rospy, instead of Debian's."""

NODE_NAME = "legdet_node"


def load_rospy() -> ModuleType:
    """Import rospy, appending Debian's ROS 1 folder at the end of ``sys.path`` if needed.

    Returns:
        The rospy module.

    Raises:
        LegdetError: If rospy cannot be imported from there either.
    """
    try:
        import rospy  # noqa: PLC0415
    except ImportError:
        folders = os.environ.get(ROS1_PATH_ENV, DEBIAN_ROS1_PATH).split(os.pathsep)
        sys.path.extend(f for f in folders if f and f not in sys.path)
        try:
            import rospy  # noqa: PLC0415
        except ImportError as err:
            msg = (
                f"cannot import rospy in {sys.executable} (also looked in "
                f"{os.pathsep.join(folders)}): {err}; install Debian's python3-rospy and the "
                f"message packages, or set {ROS1_PATH_ENV} to the folder that holds rospy"
            )
            raise LegdetError(msg) from err
    return cast("ModuleType", rospy)


class _RospyHandler(logging.Handler):
    """Send legdet's own log records (e.g. the detector's sensor warning) to rosout."""

    def __init__(self, rospy: Any) -> None:  # noqa: ANN401 - the rospy module
        super().__init__()
        self._rospy = rospy

    def emit(self, record: logging.LogRecord) -> None:
        log = {
            logging.DEBUG: self._rospy.logdebug,
            logging.INFO: self._rospy.loginfo,
            logging.WARNING: self._rospy.logwarn,
        }.get(record.levelno, self._rospy.logerr)
        log(f"{record.name}: {record.getMessage()}")


class LegdetNode:
    """The node's subscriptions, publishers and per-scan step (after ``rospy.init_node``).

    Args:
        rospy: The rospy module (from :func:`load_rospy`).
        settings: What to do (from :func:`legdet.ros.params.node_settings`).

    Raises:
        LegdetError: If the model cannot be loaded or the settings are invalid.
    """

    def __init__(self, rospy: Any, settings: NodeSettings) -> None:  # noqa: ANN401 - rospy
        from geometry_msgs.msg import PoseArray  # noqa: PLC0415
        from nav_msgs.msg import Odometry  # noqa: PLC0415
        from rospy.numpy_msg import numpy_msg  # noqa: PLC0415
        from sensor_msgs.msg import LaserScan  # noqa: PLC0415
        from visualization_msgs.msg import MarkerArray  # noqa: PLC0415

        from legdet.detect.detector import LegDetector  # noqa: PLC0415
        from legdet.track.tracker import Tracker  # noqa: PLC0415

        self._rospy = rospy
        self.settings = settings
        self.detector = LegDetector(settings.model, settings.config)
        self.tracker = Tracker(settings.config.track)
        self._throttle = WarningThrottle(settings.warning_period_s)
        self._odometry = OdometryBuffer()
        self._lock = threading.Lock()
        self._n_received = 0
        self._n_beams: int | None = None
        self.n_processed = 0
        self._publishers = {
            name: rospy.Publisher(f"~{name}", kind, queue_size=5)
            for name, kind in (
                ("legs", PoseArray),
                ("people", PoseArray),
                ("tracks", PoseArray),
                ("markers", MarkerArray),
            )
        }
        warm_s = self._warm_up()
        self._scan_topic = rospy.resolve_name(settings.scan_topic)
        rospy.Subscriber(
            self._scan_topic, numpy_msg(LaserScan), self.on_scan, queue_size=1, buff_size=1 << 22
        )
        self._odom_topic = ""
        if settings.odom_topic:
            self._odom_topic = rospy.resolve_name(settings.odom_topic)
            rospy.Subscriber(self._odom_topic, Odometry, self.on_odometry, queue_size=50)
        changes = ", ".join(config_changes(settings.config)) or "none"
        rospy.loginfo(
            f"{NODE_NAME}: model {self.detector.model.manifest.model_name!r} "
            f"({self.detector.model.path}), leg threshold {self.detector.threshold:.3g}, scans "
            f"from {self._scan_topic}, odometry from {self._odom_topic or '(none)'}; config "
            f"changes: {changes}; kernels ready in {warm_s:.1f} s"
        )

    def _warm_up(self) -> float:
        """Load every detection and tracking kernel before subscribing; the seconds it took.

        Without it the first scan would wait for them (a minute or more on a fresh install,
        where numba compiles them). A throwaway tracker takes the detector's synthetic scan
        (:meth:`legdet.detect.detector.LegDetector.warm_up`) three times from a moving laser.
        """
        from legdet.track.tracker import Tracker  # noqa: PLC0415

        t0 = time.perf_counter()
        scan, detections = self.detector.warm_up()
        tracker = Tracker(self.settings.config.track)
        for k in range(3):
            step = replace(detections, stamp=0.1 * k, scan_index=k)
            tracker.update(step, np.array([0.05 * k, 0.0, 0.0]), replace(scan, stamp=0.1 * k))
        return time.perf_counter() - t0

    def warn(self, kind: str, text: str) -> None:
        """Log a warning about bad input, at most once per period for each kind.

        Args:
            kind: What it is about (``malformed``, ``no_returns``, ``beam_count``, ...).
            text: The message.
        """
        held = self._throttle.admit(kind)
        if held is not None:
            more = f" ({held} more like this since the last warning)" if held else ""
            self._rospy.logwarn(f"{NODE_NAME}: {text}{more}")

    def on_scan(self, message: Any) -> None:  # noqa: ANN401 - a sensor_msgs/LaserScan
        """Detect and track in one scan, and publish the results.

        Args:
            message: The LaserScan (ranges as a numpy array).
        """
        self._n_received += 1
        where = f"{self._scan_topic} message {self._n_received}"
        try:
            scan = scan_from_message(message, where=where)
        except LegdetError as err:
            self.warn("malformed", f"{err}; scan dropped")
            return
        for kind, text in scan_warnings(scan, self._n_beams):
            self.warn(kind, f"{where}: {text}")
        self._n_beams = scan.n_beams
        with self._lock:
            pose = self._odometry.at(scan.stamp, self.settings.config.track.max_odometry_offset_s)
        frame = self.settings.frame
        if frame and pose is None:
            self.warn(
                "no_pose",
                f"{where}: no odometry on {self._odom_topic or '(none)'} within "
                f"{self.settings.config.track.max_odometry_offset_s} s, so no pose in ~frame "
                f"{frame!r}; scan skipped",
            )
            return
        try:
            detections = self.detector.detect(
                crop_scan(scan, self.settings.region), scan_index=self.n_processed
            )
            if frame and pose is not None:  # tracks live in ~frame itself: no odometry
                detections = detections_in_frame(detections, pose, frame)
                tracks = self.tracker.update(detections, None)
            else:
                tracks = self.tracker.update(detections, pose)
        except LegdetError as err:
            self.warn("detect", f"{where}: {err}; scan skipped")
            return
        self.n_processed += 1
        self.publish(message.header, detections, tracks)

    def on_odometry(self, message: Any) -> None:  # noqa: ANN401 - a nav_msgs/Odometry
        """Keep the laser pose of one odometry message for the scans to come.

        Args:
            message: The Odometry.
        """
        frame = str(message.header.frame_id)
        fixed = self.settings.fixed_frame
        if fixed and frame.lstrip("/") != fixed.lstrip("/"):
            self.warn(
                "odometry_frame",
                f"{self._odom_topic}: odometry in frame {frame!r}, expected ~fixed_frame "
                f"{fixed!r}; message ignored",
            )
            return
        p, q = message.pose.pose.position, message.pose.pose.orientation
        try:
            pose = odometry_pose((p.x, p.y), (q.x, q.y, q.z, q.w), self.settings.laser_mount)
        except LegdetError as err:
            self.warn("odometry", f"{self._odom_topic}: {err}; message ignored")
            return
        with self._lock:
            self._odometry.add(stamp_seconds(message.header.stamp), pose)

    def publish(self, header: Any, detections: Detections, tracks: Tracks) -> None:  # noqa: ANN401
        """Publish legs, people, tracks and markers with the scan's stamp, in ``~frame`` or its.

        Args:
            header: The scan's header.
            detections: Its detections.
            tracks: The tracks after it.
        """
        from std_msgs.msg import Header  # noqa: PLC0415

        out = Header(stamp=header.stamp, frame_id=self.settings.frame or header.frame_id)
        self._publishers["legs"].publish(_pose_array(out, leg_poses(detections)))
        self._publishers["people"].publish(_pose_array(out, people_poses(detections)))
        self._publishers["tracks"].publish(_pose_array(out, track_poses(tracks)))
        self._publishers["markers"].publish(_marker_array(out, markers(detections, tracks)))


def _pose_array(header: Any, poses: NDArray[np.float64]) -> Any:  # noqa: ANN401 - ROS messages
    from geometry_msgs.msg import Point, Pose, PoseArray, Quaternion  # noqa: PLC0415

    quaternions = yaw_quaternion(poses[:, 2])
    return PoseArray(
        header=header,
        poses=[
            Pose(position=Point(x=float(x), y=float(y), z=0.0), orientation=Quaternion(*q))
            for (x, y), q in zip(poses[:, :2].tolist(), quaternions.tolist(), strict=True)
        ],
    )


def _marker_array(header: Any, items: Sequence[Marker]) -> Any:  # noqa: ANN401 - ROS messages
    from geometry_msgs.msg import Point, Pose, Quaternion, Vector3  # noqa: PLC0415
    from std_msgs.msg import ColorRGBA  # noqa: PLC0415
    from visualization_msgs.msg import Marker as RosMarker  # noqa: PLC0415
    from visualization_msgs.msg import MarkerArray  # noqa: PLC0415

    return MarkerArray(
        markers=[
            RosMarker(
                header=header,
                ns=m.ns,
                id=m.marker_id,
                type=m.type,
                action=m.action,
                pose=Pose(
                    position=Point(m.x, m.y, m.z), orientation=Quaternion(0.0, 0.0, 0.0, 1.0)
                ),
                scale=Vector3(*m.scale),
                color=ColorRGBA(*m.rgba),
                text=m.text,
            )
            for m in items
        ]
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Run the node until ROS shuts down.

    Args:
        argv: Command line (default ``sys.argv``): remappings and ``_param:=value``.

    Returns:
        The exit status: 0 after a normal shutdown, 1 when it cannot start.
    """
    try:
        rospy = load_rospy()
    except LegdetError as err:
        print(f"{NODE_NAME}: {err}", file=sys.stderr)
        return 1
    rospy.init_node(NODE_NAME, argv=list(sys.argv if argv is None else argv))
    legdet_logger = logging.getLogger("legdet")
    legdet_logger.addHandler(_RospyHandler(rospy))
    legdet_logger.setLevel(logging.INFO)
    legdet_logger.propagate = False
    try:
        LegdetNode(rospy, node_settings(rospy.get_param("~", {})))
    except LegdetError as err:
        rospy.logfatal(f"{NODE_NAME}: cannot start: {err}")
        return 1
    rospy.spin()
    return 0


if __name__ == "__main__":
    sys.exit(main())
