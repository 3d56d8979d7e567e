"""Detection at run time: a scan in, legs and people out."""

from legdet.detect.detections import Detections, Legs, People
from legdet.detect.detector import LegDetector
from legdet.detect.people import pair_legs

__all__ = ["Detections", "LegDetector", "Legs", "People", "pair_legs"]
