"""Detection at run time: a scan in, legs and people out."""

from legdet.detect.detector import LegDetector, select_legs
from legdet.detect.people import pair_legs

__all__ = ["LegDetector", "pair_legs", "select_legs"]
