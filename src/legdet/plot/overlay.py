"""A picture of one auto-labelled pair, like the paper's Fig. 4: laser segments over the image.

Drawn with OpenCV on the camera image:

* every projected laser point of a segment as a dot in the segment's own colour (a palette
  cycling over segments), ringed in the colour of its label; a box in the label's colour around
  each segment (red: leg, blue: not a leg, grey: unknown);
* each person's knees (circles), ankles (squares) and the shin between them, and each leg's
  reference point (a cross; yellow where the leg was used, grey where not);
* a green line from each matched leg's reference point to where the rule measured its distance
  (the segment's nearest point or centroid at the reference height, not at the scan plane),
  with the distance (px);
* a legend with the counts and the stamp.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

from legdet.autolabel.keypoints import LEFT_ANKLE, LEFT_KNEE
from legdet.autolabel.rule import segment_view
from legdet.autolabel.run import LabelledFrame
from legdet.config import AutolabelConfig
from legdet.errors import DataFileError
from legdet.io.atomic import atomic_write
from legdet.sensors.camera import Calibration

__all__ = ["LABEL_COLOURS", "overlay_image", "write_overlay"]

LABEL_COLOURS: dict[int, tuple[int, int, int]] = {
    1: (40, 40, 230),
    0: (230, 120, 30),
    -1: (150, 150, 150),
}
"""BGR colour of each label: 1 leg (red), 0 not a leg (blue), -1 unknown (grey)."""

_NAMES = {1: "leg", 0: "not a leg", -1: "unknown"}
_PALETTE = (
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (188, 189, 34),
    (23, 190, 207),
)
"""Segment colours (matplotlib's tab10 without grey), RGB."""
_KNEE, _ANKLE, _SHIN = (0, 220, 255), (255, 0, 255), (255, 255, 255)
_USED, _UNUSED, _MATCH = (0, 255, 255), (170, 170, 170), (60, 220, 60)
_FONT = cv2.FONT_HERSHEY_SIMPLEX
_LIMIT_PX = 1e5  # drawing coordinates are clamped to this (px)


def _pt(uv: NDArray[np.float64]) -> tuple[int, int]:
    u, v = np.clip(np.round(uv), -_LIMIT_PX, _LIMIT_PX)
    return int(u), int(v)


def _draw_segments(
    image: NDArray[np.uint8], item: LabelledFrame, calibration: Calibration, config: AutolabelConfig
) -> None:
    """Draw each segment's projected points and a box around them."""
    segments, labels = item.segments, item.labels
    view = segment_view(segments, calibration, config)
    for s in range(segments.n_segments):
        a, b = int(segments.offsets[s]), int(segments.offsets[s + 1])
        uv, ok = view.uv[a:b], view.inside[a:b]
        if not ok.any():
            continue
        r, g, bl = _PALETTE[s % len(_PALETTE)]
        ring = LABEL_COLOURS[int(labels.label[s])]
        for p in uv[ok]:
            cv2.circle(image, _pt(p), 4, ring, -1, cv2.LINE_AA)
            cv2.circle(image, _pt(p), 2, (bl, g, r), -1, cv2.LINE_AA)
        lo, hi = uv[ok].min(axis=0) - 6, uv[ok].max(axis=0) + 6
        cv2.rectangle(image, _pt(lo), _pt(hi), ring, 1, cv2.LINE_AA)


def _draw_people(image: NDArray[np.uint8], item: LabelledFrame) -> None:
    kp, labels = item.keypoints, item.labels
    for p in range(kp.n):
        for side in (0, 1):
            knee, ankle = kp.xy[p, LEFT_KNEE + side], kp.xy[p, LEFT_ANKLE + side]
            has_knee = kp.confidence[p, LEFT_KNEE + side] > 0
            has_ankle = kp.confidence[p, LEFT_ANKLE + side] > 0
            if has_knee and has_ankle:
                cv2.line(image, _pt(knee), _pt(ankle), _SHIN, 1, cv2.LINE_AA)
            if has_knee:
                cv2.circle(image, _pt(knee), 5, _KNEE, 2, cv2.LINE_AA)
            if has_ankle:
                x, y = _pt(ankle)
                cv2.rectangle(image, (x - 4, y - 4), (x + 4, y + 4), _ANKLE, 2, cv2.LINE_AA)
            if has_knee and has_ankle:
                ref = labels.reference_uv[p, side]
                colour = _USED if labels.leg_valid[p, side] else _UNUSED
                cv2.drawMarker(image, _pt(ref), colour, cv2.MARKER_CROSS, 12, 2, cv2.LINE_AA)
            if labels.leg_segment[p, side] >= 0:
                end = labels.match_uv[p, side]
                cv2.line(image, _pt(labels.reference_uv[p, side]), _pt(end), _MATCH, 2, cv2.LINE_AA)
                text = f"{labels.leg_distance_px[p, side]:.0f}px"
                x, y = _pt(labels.reference_uv[p, side])
                cv2.putText(image, text, (x + 6, y - 6), _FONT, 0.4, _MATCH, 1, cv2.LINE_AA)


def _draw_legend(image: NDArray[np.uint8], item: LabelledFrame) -> None:
    counts = {label: int(np.sum(item.labels.label == label)) for label in (1, 0, -1)}
    lines = [(f"scan {item.scan_index}  t {item.frame.stamp:.3f} s", (255, 255, 255))]
    lines += [(f"{_NAMES[k]}: {counts[k]}", LABEL_COLOURS[k]) for k in (1, 0, -1)]
    lines.append((f"people: {item.keypoints.n}", _USED))
    height = 16 * len(lines) + 8
    cv2.rectangle(image, (0, 0), (190, height), (0, 0, 0), -1)
    for k, (text, colour) in enumerate(lines):
        cv2.putText(image, text, (6, 18 + 16 * k), _FONT, 0.45, colour, 1, cv2.LINE_AA)


def overlay_image(
    item: LabelledFrame, calibration: Calibration, config: AutolabelConfig
) -> NDArray[np.uint8]:
    """Draw a labelled pair over its image.

    Args:
        item: The labelled pair (scan, frame, segments, keypoints, labels).
        calibration: The camera the image was taken with.
        config: The labelling settings (for the segments' view).

    Returns:
        The picture, BGR uint8, the image's size.
    """
    image = np.ascontiguousarray(item.frame.image.copy())
    _draw_segments(image, item, calibration, config)
    _draw_people(image, item)
    _draw_legend(image, item)
    return image


def write_overlay(
    item: LabelledFrame, calibration: Calibration, config: AutolabelConfig, path: Path
) -> Path:
    """Draw a labelled pair over its image and write it as a PNG, atomically.

    Args:
        item: The labelled pair.
        calibration: The camera the image was taken with.
        config: The labelling settings.
        path: The PNG file to write.

    Returns:
        The path written.

    Raises:
        DataFileError: If the picture cannot be encoded or written.
    """
    ok, data = cv2.imencode(".png", overlay_image(item, calibration, config))
    if not ok:
        msg = f"{path}: cannot encode the overlay as PNG"
        raise DataFileError(msg)
    path = Path(path)
    with atomic_write(path) as tmp:
        tmp.write_bytes(np.asarray(data, np.uint8).tobytes())
    return path


def overlay_writer(
    folder: Path, calibration: Calibration, config: AutolabelConfig
) -> Callable[[LabelledFrame], None]:
    """Make an ``on_frame`` callback that draws every labelled pair as a PNG in ``folder``.

    Args:
        folder: Where the overlays go (``SCANINDEX_STAMP.png``).
        calibration: The camera and its pose relative to the laser.
        config: The auto-labelling settings the pairs were labelled with.

    Returns:
        The callback, for :func:`legdet.autolabel.run.autolabel_recording`.
    """

    def draw(item: LabelledFrame) -> None:
        name = f"{item.scan_index:06d}_{item.frame.stamp:.3f}.png"
        write_overlay(item, calibration, config, folder / name)

    return draw
