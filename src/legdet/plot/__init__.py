"""Pictures (PNG) of simulated scans and scenario maps, drawn with matplotlib."""

from legdet.plot.map import draw_map
from legdet.plot.scan import draw_scan

__all__ = ["draw_map", "draw_scan"]
