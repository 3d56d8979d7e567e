"""The core pipeline in one place: scans to segments to a feature table.

Training, auto-labelling and detection on a robot all go through :func:`extract_features`, so the
same segmentation and features run everywhere.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Iterator, Sequence
from itertools import islice

import numpy as np

from legdet.config import Config
from legdet.features.registry import feature_set
from legdet.features.table import LABEL_UNKNOWN, FeatureTable
from legdet.segment.segmenter import segment_scans
from legdet.segment.segments import Segments
from legdet.sensors.laser import Scan
from legdet.version import legdet_version

__all__ = ["extract_features", "extract_features_chunked"]


def extract_features(
    scans: Sequence[Scan],
    config: Config,
    *,
    source: str,
    recording: str,
    first_scan_index: int = 0,
) -> tuple[Segments, FeatureTable]:
    """Segment a batch of scans and compute the configured feature set for every segment.

    Args:
        scans: The scans.
        config: Segmentation and feature settings.
        source: Kind of source (``sim``, ``bag``, ``file``), stored in every row.
        recording: Name of the recording (file or scenario), stored in every row.
        first_scan_index: Index of ``scans[0]`` in its recording.

    Returns:
        The segments and their feature table (labels -1, unknown).
    """
    fs = feature_set(config.features.feature_set)
    segments = segment_scans(scans, config.segment)
    values = fs.compute(segments)
    cx, cy = segments.centroids()
    first_of_scan = np.searchsorted(segments.scan_index, segments.scan_index, side="left")
    stamps = np.array([s.stamp for s in scans], np.float64)
    n = segments.n_segments
    table = FeatureTable(
        feature_set=fs.name,
        columns=fs.columns,
        values=values,
        source=np.full(n, source),
        recording=np.full(n, recording),
        scan_index=segments.scan_index + first_scan_index,
        segment_index=np.arange(n) - first_of_scan,
        stamp=stamps[segments.scan_index] if n else np.zeros(0),
        x=cx,
        y=cy,
        range=np.hypot(cx, cy),
        label=np.full(n, LABEL_UNKNOWN, np.int8),
        metadata={
            "legdet_version": legdet_version(),
            "feature_set": fs.name,
            "feature_set_version": str(fs.version),
            "config": json.dumps(config.model_dump()),
        },
    )
    return segments, table


def extract_features_chunked(
    scans: Iterable[Scan],
    config: Config,
    *,
    source: str,
    recording: str,
    chunk_size: int = 256,
) -> Iterator[tuple[int, FeatureTable]]:
    """Extract features chunk by chunk from a long stream of scans (for progress and memory).

    Args:
        scans: The scans, in recording order.
        config: Segmentation and feature settings.
        source: Kind of source, stored in every row.
        recording: Name of the recording, stored in every row.
        chunk_size: Scans per chunk.

    Yields:
        The number of scans done so far and the feature table of the latest chunk.
    """
    iterator = iter(scans)
    done = 0
    while chunk := list(islice(iterator, chunk_size)):
        _, table = extract_features(
            chunk, config, source=source, recording=recording, first_scan_index=done
        )
        done += len(chunk)
        yield done, table
