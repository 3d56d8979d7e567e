"""Feature set ``context``: the ``portable`` features and what lies around the segment.

One segment's shape cannot tell a leg from a table leg, a cable or a piece of broken wall; its
neighbours often can. A leg has its partner a few decimetres away and free space beside it; a
piece of wall has more of the wall just before and after it in the scan. This set adds four
measures of the other segments of the same scan (:func:`legdet.features.kernels.context_table`):
the nearest one's distance and width, and the distance to the segments just before and after it,
the nearer and the farther (so a scanner mounted upside down, whose scan runs the other way,
gives the same values). They are distances between segments, so they do not depend on the
scanner's angular resolution.
"""

from __future__ import annotations

from legdet.features.feature import Feature, FeatureSet
from legdet.features.kernels import CONTEXT_RADIUS_M
from legdet.features.portable import PORTABLE

__all__ = ["CONTEXT"]

_RADIUS = f"{CONTEXT_RADIUS_M:g} m"

NEIGHBOUR_DISTANCE = Feature(
    name="neighbour_distance",
    unit="m",
    kernel="context",
    measure="neighbour_distance",
    definition=(
        "Distance from the mean point to the nearest mean point of another segment of the same "
        f"scan, at most {_RADIUS} (no other segment nearer: {_RADIUS})."
    ),
)


NEIGHBOUR_WIDTH = Feature(
    name="neighbour_width",
    unit="m",
    kernel="context",
    measure="neighbour_width",
    definition=(
        "Distance between the first and last points of that nearest segment "
        f"(0 when none is within {_RADIUS})."
    ),
)


SIDE_GAP_NEAR = Feature(
    name="side_gap_near",
    unit="m",
    kernel="context",
    measure="side_gap_near",
    definition=(
        "Distance from the mean point to the mean point of the segment just before or just after "
        f"it in the scan, whichever is nearer, at most {_RADIUS} (the first and last segments "
        f"of a scan have no segment on one side: {_RADIUS} there)."
    ),
)


SIDE_GAP_FAR = Feature(
    name="side_gap_far",
    unit="m",
    kernel="context",
    measure="side_gap_far",
    definition=(
        "The same distance to the farther of the segments just before and after it, at most "
        f"{_RADIUS}."
    ),
)


CONTEXT = FeatureSet(
    name="context",
    version=1,
    description=(
        "the portable features and four of the segment's surroundings in its scan (the nearest "
        "other segment, and the segments just before and after it), for any scanner"
    ),
    features=(
        *PORTABLE.features,
        NEIGHBOUR_DISTANCE,
        NEIGHBOUR_WIDTH,
        SIDE_GAP_NEAR,
        SIDE_GAP_FAR,
    ),
    is_resolution_free=True,
)
