"""Tracking: people followed over scans, with ids."""

from legdet.track.tracker import Tracker

__all__ = ["Tracker"]
