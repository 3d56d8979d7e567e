"""Detection at run time: a scan in, legs and people out."""

from legdet.detect.detections import Detections, Legs, People

__all__ = ["Detections", "Legs", "People"]
