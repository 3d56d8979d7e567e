"""The labelling rule: the laser segments of one scan labelled from the legs seen in its image.

The paper's rule (section 6.2): each leg's reference point is the midpoint between its knee and
ankle keypoints; the segment whose projection is nearest to it is a leg if the distance is within a
threshold and the rest of its points are nearby; the other segments in the camera's view are
negatives; segments outside the view are unknown. legdet implements it so:

* **In view.** A segment is in view when all its points (at the scan plane), the floor below its
  centroid and knee height above it project inside the image less ``view_margin`` of the image
  width on every side. A segment cut by the image border, or a leg whose foot is below the image
  (the pose model cannot see its ankle), is unknown (-1), never a forced negative.
* **Reference point.** ``ankle + f * (knee - ankle)`` with ``f = reference_fraction``; None puts it
  where the laser plane cuts the shin on a flat floor, ``(laser_height - ankle_height) /
  (knee_height - ankle_height)`` (0.52 for a laser 0.3 m above the floor: the paper's midpoint).
  The segment is projected at the reference point's height above the floor (the scan plane, z = 0,
  by default), so any ``f`` compares like with like.
* **Distances in metres.** Every image distance is converted to metres at the depth of the laser
  point it is measured to (pixels times depth / focal length), so one threshold fits a person at
  1 m and at 8 m, and any image size.
* **Match.** A leg may match a segment in view whose distance (to its nearest projected point, or
  its projected centroid: ``match_point``) is at most ``max_leg_distance_m`` and whose points all
  lie within ``max_leg_spread_m`` of the reference point ("the rest of its points are nearby").
  Legs and segments are matched one to one with the least total distance (Hungarian algorithm);
  a leg left over may share its other leg's segment (feet together: one segment holds both).
* **Beyond the paper** (each can be switched off, and is measured against the simulator):

  - *Confidence filtering*: a keypoint counts as found only with a confidence above 0 and at
    least ``min_keypoint_confidence``; legs of a person scored below ``min_person_score`` are
    not used.
  - *Legs from one keypoint* (``min_leg_keypoints`` = 1): a leg whose knee is hidden (by
    another person, or missed) is placed by its ankle, the segment then being projected at ankle
    height (``ankle_height_m`` above the floor) to be compared; a leg whose ankle is hidden gets
    one below its knee by the other leg's knee-to-ankle image height. A knee alone is not used
    otherwise: it lies too close to the camera's height to tell a person from an occluder.
  - *Depth check* (after Jia, Beyer and Leibe 2021, who match people to the nearest of competing
    laser clusters): a leg matches a segment only if its ankle (or, without one, its knee) lies
    within ``depth_tolerance_m`` (vertically, in metres at the segment's depth) of where it would
    appear for a person standing on the segment on a flat floor. On a camera ``H`` metres above
    the ankle, a person ``dr`` behind (or before) a segment at range ``r`` is offset by about
    ``H * dr / (r + dr)``: 0.1 m rejects people more than about 14 % of the range behind for
    the simulator's camera (``H`` = 0.72 m; a bin 0.5 m in front of a person up to 4 m away).
    This stops a pose model's guess of legs hidden behind a box, a chair or another person from
    labelling that occluder a leg. legdet does not prefer the nearest competing segment: the
    occluder is nearer, so that would pick it.
  - *Shape check*: a leg matches a segment only if the segment looks like a leg in the scan: its
    width (first to last point) within ``leg_min_width_m``..``leg_max_width_m`` and its extent
    (twice its farthest point from its centroid) at most ``leg_max_extent_m``. A laser above
    the knees (at a jacket, at the hips) cuts wider things than legs: such a segment that would
    otherwise match is unknown, not a leg, and its person is counted as refused for shape.
  - *Ignore zones*: an unmatched segment in view becomes unknown instead of negative when it is
    within ``ignore_margin_m`` of a found leg's reference point (the other half of a split leg, a
    bag carried at shin height) or when its image columns overlap those of an *uncertain* person's
    lower body widened by ``ignore_margin_m`` (a person scored below ``min_person_score``, or with
    fewer than two legs matched: low confidence, one leg hidden, a false person).

All arrays are vectorised over points, segments and legs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment

from legdet.autolabel.keypoints import LEFT_ANKLE, LEFT_KNEE, RIGHT_ANKLE, RIGHT_KNEE, Keypoints
from legdet.config import AutolabelConfig
from legdet.features.table import LABEL_LEG, LABEL_NOT_LEG, LABEL_UNKNOWN
from legdet.segment.segments import Segments
from legdet.sensors.camera import Calibration

__all__ = [
    "ScanLabels",
    "label_scan",
    "laser_height_warning",
    "reference_fraction",
    "segment_shape_ok",
    "segment_view",
]

_LOWER_BODY = [11, 12, LEFT_KNEE, RIGHT_KNEE, LEFT_ANKLE, RIGHT_ANKLE]
"""COCO hips, knees and ankles: the columns of an uncertain person's ignore zone."""

_INFEASIBLE = 1e9
"""Cost of a leg-segment pair that may not match (far above any sum of real distances)."""


@dataclass(frozen=True)
class ScanLabels:
    """The labels of one scan's segments and how they came about.

    Legs are indexed per person: ``[:, 0]`` the left leg, ``[:, 1]`` the right one.

    Attributes:
        label: 1 leg, 0 not a leg, -1 unknown, per segment, shape (n_segments,).
        in_view: Whether each segment is wholly in the camera's view, shape (n_segments,).
        ignored: In view but unknown because of an ignore zone, shape (n_segments,).
        reference_uv: Reference point of each leg (px), shape (n_people, 2, 2).
        leg_valid: Whether each leg was used (confident keypoints, a confident person),
            shape (n_people, 2).
        leg_segment: Segment each leg matched, -1 for none, shape (n_people, 2).
        leg_distance_px: Image distance of each matched leg to its segment (px), 0 where none.
        leg_distance_m: The same in metres at the segment's depth (m), 0 where none.
        match_uv: Where each matched leg's distance was measured to (px): its segment's nearest
            point or centroid (``match_point``) projected at the leg's reference height;
            the reference point itself where none, shape (n_people, 2, 2).
        uncertain: Whether each person is uncertain (low score or fewer than two legs
            matched), shape (n_people,).
        shape_refused: Whether a leg of each person would have matched a segment but for the
            shape check, and did not match, shape (n_people,).
    """

    label: NDArray[np.int8]
    in_view: NDArray[np.bool_]
    ignored: NDArray[np.bool_]
    reference_uv: NDArray[np.float64]
    leg_valid: NDArray[np.bool_]
    leg_segment: NDArray[np.int64]
    leg_distance_px: NDArray[np.float64]
    leg_distance_m: NDArray[np.float64]
    match_uv: NDArray[np.float64]
    uncertain: NDArray[np.bool_]
    shape_refused: NDArray[np.bool_]

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            getattr(self, name).setflags(write=False)

    @property
    def leg_matched(self) -> NDArray[np.bool_]:
        """Whether each leg matched a segment, shape (n_people, 2)."""
        matched: NDArray[np.bool_] = self.leg_segment >= 0
        return matched

    def counts(self) -> dict[str, int]:
        """Return the counts of this scan: segments by label, people, legs matched."""
        return {
            "legs": int(np.sum(self.label == LABEL_LEG)),
            "negatives": int(np.sum(self.label == LABEL_NOT_LEG)),
            "unknown": int(np.sum(self.label == LABEL_UNKNOWN)),
            "out_of_view": int(np.sum(~self.in_view)),
            "ignored": int(np.sum(self.ignored)),
            "people": int(self.uncertain.size),
            "uncertain_people": int(np.sum(self.uncertain)),
            "legs_used": int(np.sum(self.leg_valid)),
            "legs_matched": int(np.sum(self.leg_matched)),
            "shape_refused_people": int(np.sum(self.shape_refused)),
        }


def reference_fraction(config: AutolabelConfig, laser_height_m: float) -> float:
    """Return where a leg's reference point lies from ankle (0) to knee (1).

    Args:
        config: ``reference_fraction``, or None for the height of the laser plane on the shin.
        laser_height_m: Height of the scan plane above the floor (m).

    Returns:
        The fraction, in [0, 1].
    """
    if config.reference_fraction is not None:
        return float(config.reference_fraction)
    shin = max(config.knee_height_m - config.ankle_height_m, 1e-6)
    return float(np.clip((laser_height_m - config.ankle_height_m) / shin, 0.0, 1.0))


def laser_height_warning(calibration: Calibration, config: AutolabelConfig) -> str | None:
    """Say why labelling may go wrong when the scan plane is above the knees, else None.

    Args:
        calibration: Its ``laser_height_m`` (the scan plane above the floor).
        config: ``knee_height_m``.

    Returns:
        The warning, or None when the laser is at or below knee height.
    """
    if calibration.laser_height_m <= config.knee_height_m:
        return None
    return (
        f"the calibration puts the laser {calibration.laser_height_m:.2f} m above the floor, "
        f"above knee height ({config.knee_height_m:g} m): the scan cuts thighs, hips or coats, "
        "not shins; segments are matched at knee height and the shape check refuses what is "
        "wider than a leg (see 'people refused for shape')"
    )


def _inside(
    uv: NDArray[np.float64], valid: NDArray[np.bool_], calibration: Calibration, margin: float
) -> NDArray[np.bool_]:
    cam = calibration.camera
    m = margin * cam.width
    inside: NDArray[np.bool_] = (
        valid
        & (uv[:, 0] >= m)
        & (uv[:, 0] <= cam.width - 1 - m)
        & (uv[:, 1] >= m)
        & (uv[:, 1] <= cam.height - 1 - m)
    )
    return inside


def _at_height(
    x: NDArray[np.float64], y: NDArray[np.float64], z: float, calibration: Calibration
) -> tuple[NDArray[np.float64], NDArray[np.bool_], NDArray[np.float64]]:
    """Project points (x, y) at laser-frame height z: pixels, validity and camera depth."""
    points = np.column_stack([x, y, np.full(x.size, z)])
    uv, valid = calibration.project(points)
    return uv, valid, calibration.to_camera(points)[:, 2]


@dataclass(frozen=True)
class SegmentView:
    """The projection of one scan's segments into the image.

    Attributes:
        uv: Pixel position of every segment point (px), shape (n_points, 2).
        inside: Whether each point projects inside the image, shape (n_points,).
        in_view: Whether each segment is wholly in view, shape (n_segments,).
        centroid_depth: Camera depth of each centroid (m), shape (n_segments,).
    """

    uv: NDArray[np.float64]
    inside: NDArray[np.bool_]
    in_view: NDArray[np.bool_]
    centroid_depth: NDArray[np.float64]


def segment_view(
    segments: Segments, calibration: Calibration, config: AutolabelConfig
) -> SegmentView:
    """Project a scan's segments into the image and tell which are wholly in view.

    Args:
        segments: The segments of one scan.
        calibration: The camera and its pose relative to the laser.
        config: ``view_margin``, ``ankle_height_m`` and ``knee_height_m``.

    Returns:
        The projection.
    """
    uv, valid, _ = _at_height(segments.x, segments.y, 0.0, calibration)
    cx, cy = segments.centroids()
    _, _, c_depth = _at_height(cx, cy, 0.0, calibration)
    if segments.n_segments == 0:
        return SegmentView(uv, valid, np.zeros(0, bool), c_depth)
    margin = config.view_margin
    in_view = np.logical_and.reduceat(
        _inside(uv, valid, calibration, margin), segments.offsets[:-1]
    )
    floor = -calibration.laser_height_m
    for z in (floor + config.ankle_height_m, floor + config.knee_height_m):
        leg_uv, leg_ok, _ = _at_height(cx, cy, z, calibration)
        in_view &= _inside(leg_uv, leg_ok, calibration, margin)
    return SegmentView(uv, valid, in_view, c_depth)


@dataclass(frozen=True)
class _Legs:
    """The legs of the people found, two per person (flattened: person p's legs are 2p, 2p+1)."""

    ref: NDArray[np.float64]  # (2n, 2) reference point (px)
    height: NDArray[np.float64]  # (2n,) laser-frame z of the reference point (m)
    ankle: NDArray[np.float64]  # (2n, 2) ankle keypoint (px), for the depth check
    ankle_height: float  # laser-frame z of the ankle (m)
    found: NDArray[np.bool_]  # (2n,) enough keypoints found
    valid: NDArray[np.bool_]  # (2n,) found, of a confident person


def _legs(keypoints: Keypoints, calibration: Calibration, config: AutolabelConfig) -> _Legs:
    knee = keypoints.xy[:, [LEFT_KNEE, RIGHT_KNEE]].reshape(-1, 2)
    ankle = keypoints.xy[:, [LEFT_ANKLE, RIGHT_ANKLE]].reshape(-1, 2)
    conf = keypoints.confidence
    threshold = config.min_keypoint_confidence
    has_knee = ((conf > 0.0) & (conf >= threshold))[:, [LEFT_KNEE, RIGHT_KNEE]].reshape(-1)
    has_ankle = ((conf > 0.0) & (conf >= threshold))[:, [LEFT_ANKLE, RIGHT_ANKLE]].reshape(-1)
    both = has_knee & has_ankle
    if config.min_leg_keypoints == 1:
        # a knee without its ankle: the ankle below it by the other leg's knee-to-ankle height
        sibling = np.arange(both.size) ^ 1
        borrow = has_knee & ~has_ankle & both[sibling]
        ankle = ankle.copy()
        ankle[borrow, 0] = knee[borrow, 0]
        ankle[borrow, 1] = knee[borrow, 1] + (ankle[sibling] - knee[sibling])[borrow, 1]
        has_ankle = has_ankle | borrow
        both = both | borrow
    floor = -calibration.laser_height_m
    knee_z, ankle_z = floor + config.knee_height_m, floor + config.ankle_height_m
    f = reference_fraction(config, calibration.laser_height_m)
    ref = np.where(both[:, None], ankle + f * (knee - ankle), ankle)
    height = np.where(both, ankle_z + f * (knee_z - ankle_z), ankle_z)
    found = both if config.min_leg_keypoints == 2 else has_ankle
    person_ok = np.repeat(keypoints.score >= config.min_person_score, 2)
    return _Legs(
        ref=ref,
        height=height,
        ankle=ankle,
        ankle_height=ankle_z,
        found=found,
        valid=found & person_ok,
    )


def _project_points(
    x: NDArray[np.float64],
    y: NDArray[np.float64],
    heights: NDArray[np.float64],
    calibration: Calibration,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Project points (x, y) at each row's height; also the pixels per metre at their depth.

    Returns:
        Pixels (rows, points, 2) and pixels per metre along u and v (rows, points, 2).
    """
    uv = np.zeros((heights.size, x.size, 2))
    depth = np.ones((heights.size, x.size))
    for z in np.unique(heights):
        at = heights == z
        uv[at], _, depth[at] = _at_height(x, y, float(z), calibration)
    k = calibration.camera.matrix
    return uv, np.array([k[0, 0], k[1, 1]]) / np.maximum(depth, 1e-6)[..., None]


def _offsets(
    ref: NDArray[np.float64], uv: NDArray[np.float64], scale: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Distances from each row's reference point to the points of that row, in px and in m."""
    offset = ref[:, None, :] - uv
    metres = offset / scale
    return np.hypot(offset[..., 0], offset[..., 1]), np.hypot(metres[..., 0], metres[..., 1])


def _distances(
    legs: _Legs, segments: Segments, calibration: Calibration, config: AutolabelConfig
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Distances (legs, segments) in pixels and metres, and the spread (m) of each segment."""
    starts = segments.offsets[:-1]
    point_px, point_m = _offsets(
        legs.ref, *_project_points(segments.x, segments.y, legs.height, calibration)
    )
    spread = np.maximum.reduceat(point_m, starts, axis=1)
    if config.match_point == "nearest":
        px = np.minimum.reduceat(point_px, starts, axis=1)
        return px, np.minimum.reduceat(point_m, starts, axis=1), spread
    cx, cy = segments.centroids()
    px, m = _offsets(legs.ref, *_project_points(cx, cy, legs.height, calibration))
    return px, m, spread


def _depth_ok(
    legs: _Legs, segments: Segments, calibration: Calibration, tolerance: float
) -> NDArray[np.bool_]:
    """Whether each leg's ankle row fits a person standing on each segment."""
    cx, cy = segments.centroids()
    heights = np.full(legs.ankle.shape[0], legs.ankle_height)
    uv, scale = _project_points(cx, cy, heights, calibration)
    ok: NDArray[np.bool_] = np.abs(legs.ankle[:, None, 1] - uv[..., 1]) / scale[..., 1] <= tolerance
    return ok


def segment_shape_ok(segments: Segments, config: AutolabelConfig) -> NDArray[np.bool_]:
    """Tell which segments have a leg's width and extent (the shape check).

    Args:
        segments: The segments of one scan.
        config: ``leg_min_width_m``, ``leg_max_width_m`` and ``leg_max_extent_m``.

    Returns:
        Whether each segment may be a leg, shape (n_segments,).
    """
    if segments.n_segments == 0:
        return np.zeros(0, bool)
    starts, ends = segments.offsets[:-1], segments.offsets[1:] - 1
    width = np.hypot(segments.x[ends] - segments.x[starts], segments.y[ends] - segments.y[starts])
    cx, cy = segments.centroids()
    index = np.repeat(np.arange(segments.n_segments), np.diff(segments.offsets))
    reach = np.hypot(segments.x - cx[index], segments.y - cy[index])
    extent = 2.0 * np.maximum.reduceat(reach, starts)
    ok: NDArray[np.bool_] = (
        (width >= config.leg_min_width_m)
        & (width <= config.leg_max_width_m)
        & (extent <= config.leg_max_extent_m)
    )
    return ok


def _match_points(
    legs: _Legs,
    segments: Segments,
    leg_segment: NDArray[np.int64],
    calibration: Calibration,
    config: AutolabelConfig,
) -> NDArray[np.float64]:
    """The pixel each matched leg's distance is measured to, at the leg's reference height."""
    out = legs.ref.copy()
    cx, cy = segments.centroids()
    for k in np.flatnonzero(leg_segment >= 0):  # a few legs per scan
        s = int(leg_segment[k])
        height = legs.height[k : k + 1]
        if config.match_point == "centroid":
            uv, _ = _project_points(cx[s : s + 1], cy[s : s + 1], height, calibration)
            out[k] = uv[0, 0]
            continue
        a, b = int(segments.offsets[s]), int(segments.offsets[s + 1])
        uv, scale = _project_points(segments.x[a:b], segments.y[a:b], height, calibration)
        pixels, _ = _offsets(legs.ref[k : k + 1], uv, scale)
        out[k] = uv[0, int(np.argmin(pixels[0]))]
    return out


def _assign(feasible: NDArray[np.bool_], cost: NDArray[np.float64]) -> NDArray[np.int64]:
    """Match legs (rows) to segments one to one; a leg left over may share its sibling's."""
    segment = np.full(feasible.shape[0], -1, np.int64)
    if not feasible.any():
        return segment
    rows, cols = linear_sum_assignment(np.where(feasible, cost, _INFEASIBLE))
    keep = feasible[rows, cols]
    segment[rows[keep]] = cols[keep]
    sibling = segment[np.arange(segment.size) ^ 1]
    share = (segment < 0) & (sibling >= 0)
    share[share] = feasible[np.flatnonzero(share), sibling[share]]
    segment[share] = sibling[share]
    return segment


def _in_uncertain_columns(
    segments: Segments,
    view: SegmentView,
    keypoints: Keypoints,
    uncertain: NDArray[np.bool_],
    calibration: Calibration,
    margin_m: float,
) -> NDArray[np.bool_]:
    """Tell which segments' image columns overlap an uncertain person's, widened by the margin.

    A person's columns are those of its found lower-body keypoints (of all found keypoints when
    none of the lower body is found).
    """
    found_any = keypoints.confidence > 0.0
    found = np.zeros_like(found_any)
    found[:, _LOWER_BODY] = found_any[:, _LOWER_BODY]
    no_lower = ~found.any(axis=1)
    found[no_lower] = found_any[no_lower]
    found &= uncertain[:, None]
    u = keypoints.xy[:, :, 0]
    lo, hi = np.where(found, u, np.inf).min(axis=1), np.where(found, u, -np.inf).max(axis=1)
    starts = segments.offsets[:-1]
    seg_lo = np.minimum.reduceat(view.uv[:, 0], starts)
    seg_hi = np.maximum.reduceat(view.uv[:, 0], starts)
    margin = margin_m * calibration.camera.matrix[0, 0] / np.maximum(view.centroid_depth, 1e-6)
    overlap = (seg_hi[None, :] >= lo[:, None] - margin[None, :]) & (
        seg_lo[None, :] <= hi[:, None] + margin[None, :]
    )
    return np.asarray(overlap.any(axis=0), bool)


def label_scan(
    segments: Segments,
    keypoints: Keypoints,
    calibration: Calibration,
    config: AutolabelConfig,
) -> ScanLabels:
    """Label the segments of one scan from the people found in its synchronised image.

    Args:
        segments: The segments of one scan (laser frame).
        keypoints: The people found in the image paired with the scan.
        calibration: The camera and its pose relative to the laser.
        config: The labelling thresholds (see the module docstring).

    Returns:
        Labels per segment and the leg-segment assignments.
    """
    n_seg, n_people = segments.n_segments, keypoints.n
    view = segment_view(segments, calibration, config)
    legs = _legs(keypoints, calibration, config)
    dist_px = np.zeros((2 * n_people, n_seg))
    dist_m = np.zeros((2 * n_people, n_seg))
    feasible = np.zeros((2 * n_people, n_seg), bool)
    refused = np.zeros((2 * n_people, n_seg), bool)
    near = np.zeros(n_seg, bool)
    if n_seg and n_people:
        dist_px, dist_m, spread = _distances(legs, segments, calibration, config)
        feasible = (
            legs.valid[:, None]
            & view.in_view[None, :]
            & (dist_m <= config.max_leg_distance_m)
            & (spread <= config.max_leg_spread_m)
        )
        if config.depth_check:
            feasible &= _depth_ok(legs, segments, calibration, config.depth_tolerance_m)
        if config.shape_check:
            shaped = segment_shape_ok(segments, config)
            refused = feasible & ~shaped[None, :]
            feasible &= shaped[None, :]
        close = legs.found[:, None] & (dist_m <= config.ignore_margin_m)
        near = np.asarray(close.any(axis=0), bool)

    flat_segment = _assign(feasible, dist_m)
    leg_segment = flat_segment.reshape(n_people, 2)
    rows = np.flatnonzero(flat_segment >= 0)
    leg_px, leg_m = np.zeros(2 * n_people), np.zeros(2 * n_people)
    leg_px[rows] = dist_px[rows, flat_segment[rows]]
    leg_m[rows] = dist_m[rows, flat_segment[rows]]
    uncertain = (keypoints.score < config.min_person_score) | ((leg_segment >= 0).sum(axis=1) < 2)

    is_leg = np.zeros(n_seg, bool)
    is_leg[flat_segment[rows]] = True
    ignored = np.zeros(n_seg, bool)
    if config.ignore_zones and n_seg and n_people:
        band = _in_uncertain_columns(
            segments, view, keypoints, uncertain, calibration, config.ignore_margin_m
        )
        ignored = view.in_view & ~is_leg & (near | band)
    label = np.full(n_seg, LABEL_UNKNOWN, np.int8)
    label[view.in_view] = LABEL_NOT_LEG
    label[is_leg] = LABEL_LEG
    label[ignored] = LABEL_UNKNOWN
    unmatched = flat_segment < 0
    refused_legs = refused & unmatched[:, None]
    label[refused_legs.any(axis=0) & ~is_leg] = LABEL_UNKNOWN
    shape_refused = np.asarray(refused_legs.any(axis=1).reshape(n_people, 2).any(axis=1), bool)
    return ScanLabels(
        label=label,
        in_view=view.in_view,
        ignored=ignored,
        reference_uv=legs.ref.reshape(n_people, 2, 2),
        leg_valid=legs.valid.reshape(n_people, 2),
        leg_segment=leg_segment,
        leg_distance_px=leg_px.reshape(n_people, 2),
        leg_distance_m=leg_m.reshape(n_people, 2),
        match_uv=_match_points(legs, segments, flat_segment, calibration, config).reshape(
            n_people, 2, 2
        ),
        uncertain=uncertain,
        shape_refused=shape_refused,
    )
