"""Tracking: people followed over scans, with ids."""

from legdet.track.tracks import Tracks

__all__ = ["Tracks"]
