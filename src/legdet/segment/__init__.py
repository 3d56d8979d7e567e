"""Segmentation: cut a scan into segments at jump-distance or adaptive breakpoints."""

from legdet.segment.segmenter import Segmenter, segment_scan, segment_scans
from legdet.segment.segments import Segments

__all__ = ["Segmenter", "Segments", "segment_scan", "segment_scans"]
