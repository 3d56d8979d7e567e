"""What stages hand each other: legs, people and detections of a scan, tracks, scan positions."""

from legdet.results.detections import Detections, Legs, People
from legdet.results.positions import ScanPositions
from legdet.results.tracks import Tracks

__all__ = ["Detections", "Legs", "People", "ScanPositions", "Tracks"]
