"""The scans of a recording, detected: one laser or several, cut to a region, in a chosen frame.

What ``legdet detect`` and ``legdet track`` share. :func:`detect_stream` reads the scans of one
or several LaserScan topics in stamp order, cuts each to a region
(:func:`legdet.sensors.region.crop_scan`), detects with that laser's own detector, moves the
result into the output frame (the laser's own by default; ``odom`` or a robot's base through
:meth:`legdet.io.transforms.FrameTree.lookup`) and, with several lasers, joins them
(:class:`legdet.detect.lasers.LaserMerger`). A scan whose transform is missing (no pose within
``frame_tolerance_s``) is left out and counted.
"""

from __future__ import annotations

import heapq
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from legdet.detect.frames import detections_in_frame
from legdet.detect.lasers import LaserMerger
from legdet.errors import LegdetError
from legdet.io.sources import open_scans
from legdet.sensors.laser import Scan
from legdet.sensors.region import Region, crop_scan

if TYPE_CHECKING:
    from legdet.config import PointCloudConfig
    from legdet.detect.detector import LegDetector
    from legdet.io.transforms import FrameTree
    from legdet.results.detections import Detections

__all__ = ["StreamCounts", "detect_stream"]


@dataclass
class StreamCounts:
    """What a stream did, filled in while it runs.

    Attributes:
        scans: Scans read, by topic.
        without_transform: Scans left out for want of a transform, by topic.
        duplicates: People dropped as seen by two lasers.
        frames: The laser frames met, by topic.
    """

    scans: dict[str, int] = field(default_factory=dict)
    without_transform: dict[str, int] = field(default_factory=dict)
    duplicates: int = 0
    frames: dict[str, str] = field(default_factory=dict)


def _tagged(
    source: Path, topic: str | None, name: str, cloud: PointCloudConfig
) -> Iterator[tuple[float, str, Scan]]:
    for scan in open_scans(source, topic, cloud):
        yield scan.stamp, name, scan


def detect_stream(
    source: Path,
    topics: Sequence[str | None],
    detectors: Sequence[LegDetector],
    *,
    region: Region | None = None,
    frame: str | None = None,
    tree: FrameTree | None = None,
    counts: StreamCounts | None = None,
) -> Iterator[tuple[Scan, Detections]]:
    """Yield each scan of the (first) laser with its detections, in the output frame.

    Args:
        source: A bag or scan file.
        topics: The LaserScan topics (None: the only one); several are joined in ``frame``.
        detectors: One detector per topic; the first's config gives the merge settings.
        region: The part of each laser's view to detect in; None for all of it.
        frame: The output frame; None keeps each scan's own (one topic only).
        tree: The transforms into ``frame``; needed when a scan's frame is another.
        counts: Filled in while the stream runs.

    Yields:
        The scan (of the first topic) and the detections, in ``frame`` or the scan's frame.

    Raises:
        LegdetError: If several topics are given without a frame, the detectors do not match
            the topics, or a transform is needed and there is no tree.
        DataFileError: If the source, a topic or a transform cannot be read.
    """
    if len(topics) != len(detectors) or not topics:
        msg = f"detect_stream: {len(topics)} topics but {len(detectors)} detectors"
        raise LegdetError(msg)
    if len(topics) > 1 and frame is None:
        msg = f"{source}: {len(topics)} lasers are joined in one frame; name it (--frame)"
        raise LegdetError(msg)
    counts = StreamCounts() if counts is None else counts
    names = [t or "" for t in topics]
    by_name = dict(zip(names, detectors, strict=True))
    for name in names:
        counts.scans[name] = counts.without_transform[name] = 0
    detect = detectors[0].config.detect
    merger: LaserMerger[Scan] | None = (
        LaserMerger(names, frame, detect) if frame is not None and len(names) > 1 else None
    )
    cloud = detectors[0].config.pointcloud  # how point clouds become scans, if they are
    streams = [_tagged(source, t, n, cloud) for t, n in zip(topics, names, strict=True)]
    scans = streams[0] if len(streams) == 1 else heapq.merge(*streams, key=lambda s: s[0])
    for _, name, scan in scans:
        index = counts.scans[name]
        counts.scans[name] += 1
        counts.frames.setdefault(name, scan.frame_id)
        cropped = scan if region is None else crop_scan(scan, region)
        found = by_name[name].detect(cropped, index)
        if frame is not None and scan.frame_id.lstrip("/") != frame.lstrip("/"):
            if tree is None:
                msg = f"{source}: scans in frame {scan.frame_id!r}; no transforms to {frame!r}"
                raise LegdetError(msg)
            pose, ok = tree.lookup(frame, scan.frame_id, [scan.stamp], detect.frame_tolerance_s)
            if not ok[0]:
                counts.without_transform[name] += 1
                continue
            found = detections_in_frame(found, pose[0], frame)
        elif frame is not None:
            found = detections_in_frame(found, np.zeros(3), frame)
        if merger is None:
            yield scan, found
            continue
        joined = merger.add(name, found, scan)
        counts.duplicates = merger.n_duplicates
        if joined is not None:
            yield joined
    if merger is not None:
        joined = merger.finish()
        counts.duplicates = merger.n_duplicates
        if joined is not None:
            yield joined
