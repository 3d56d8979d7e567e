"""Tracking: people followed over scans, with ids."""

from legdet.track.tracker import Tracker
from legdet.track.tracks import Tracks

__all__ = ["Tracker", "Tracks"]
