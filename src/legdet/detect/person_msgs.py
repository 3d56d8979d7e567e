"""Tracked people as leg_tracker's ``PersonArray``: track ids in a message a ROS user consumes.

leg_tracker (Leigh et al. 2015) publishes its tracked people as ``leg_tracker/PersonArray``: a
header and ``people[]`` of ``leg_tracker/Person`` (``pose``, ``uint32 id``). legdet writes its
confirmed tracks in the same layout, so nodes written for leg_tracker read legdet's bags (the
ROS 1 MD5 sum follows from the definitions, which are leg_tracker's field for field). As in
leg_tracker, the pose's orientation is the direction of motion (yaw 0 below
:data:`legdet.detect.markers.STILL_SPEED_M_S`); the layout has no field for the speed, which
``/legdet/people_tracked`` therefore leaves to the JSON lines and CSV outputs.

The definitions are registered as custom types with rosbags (:class:`legdet.io.bags.BagTopic`'s
``typedefs``) when a bag is written, and stored in the bag, so rosbags reads them back without
leg_tracker installed.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from legdet.detect.markers import track_poses, yaw_quaternion
from legdet.io.bags import message_header

if TYPE_CHECKING:
    from legdet.results.tracks import Tracks

__all__ = [
    "PEOPLE_TRACKED_TOPIC",
    "PERSON",
    "PERSON_ARRAY",
    "PERSON_TYPEDEFS",
    "person_array",
]

PEOPLE_TRACKED_TOPIC = "/legdet/people_tracked"
"""Topic of the tracked people (``leg_tracker/PersonArray``) in the bags of ``legdet track``."""
PERSON = "leg_tracker/msg/Person"
"""Type name of one tracked person."""
PERSON_ARRAY = "leg_tracker/msg/PersonArray"
"""Type name of the tracked people of a scan."""

_PERSON_MSG = """\
# Pose of a person
geometry_msgs/Pose pose
uint32 id
"""
_PERSON_ARRAY_MSG = """\
# Array of person positions
std_msgs/Header header
Person[] people
"""
PERSON_TYPEDEFS: tuple[tuple[str, str], ...] = (
    (PERSON, _PERSON_MSG),
    (PERSON_ARRAY, _PERSON_ARRAY_MSG),
)
"""The two definitions, in dependency order, as (type name, ``.msg`` text) pairs."""


def person_array(
    types: Mapping[str, Any],
    seq: int | None,
    *,
    tracks: Tracks | None,
    stamp_ns: int,
    frame: str,
) -> object:
    """Build a ``leg_tracker/PersonArray`` of the tracks of one scan.

    Args:
        types: The type store's message classes by name (with :data:`PERSON_TYPEDEFS`
            registered).
        seq: Header sequence number (ROS 1), or None (ROS 2).
        tracks: The confirmed tracks after the scan (None: no people, as for a scan that was
            not tracked).
        stamp_ns: The scan's stamp (ns).
        frame: The scan's frame; positions are in it (m).

    Returns:
        The message: one person per track, ``id`` the track id, the pose at the track's
        position with its direction of motion as orientation.
    """
    header = message_header(types, seq, stamp_ns=stamp_ns, frame_id=frame)
    people: list[object] = []
    if tracks is None:
        return types[PERSON_ARRAY](header=header, people=people)
    poses = track_poses(tracks)
    quaternions = yaw_quaternion(poses[:, 2]).tolist()
    for track_id, (x, y, _), (qx, qy, qz, qw) in zip(
        tracks.track_id.tolist(), poses.tolist(), quaternions, strict=True
    ):
        pose = types["geometry_msgs/msg/Pose"](
            position=types["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
            orientation=types["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
        )
        people.append(types[PERSON](pose=pose, id=int(track_id)))
    return types[PERSON_ARRAY](header=header, people=people)
