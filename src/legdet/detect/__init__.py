"""Detection at run time: a scan in, legs and people out.

The names below are imported on first use (module ``__getattr__``): importing a light module
of the package, such as :mod:`legdet.detect.detections` or :mod:`legdet.detect.markers`, does
not load the detector's engines (onnx, onnxruntime).
"""

from importlib import import_module
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from legdet.detect.detections import Detections, Legs, People
    from legdet.detect.detector import LegDetector
    from legdet.detect.people import pair_legs

_HOME_OF = {
    "Detections": "legdet.detect.detections",
    "Legs": "legdet.detect.detections",
    "People": "legdet.detect.detections",
    "LegDetector": "legdet.detect.detector",
    "pair_legs": "legdet.detect.people",
}


def __getattr__(name: str) -> object:
    """Import a public name from its module the first time it is asked for."""
    module = _HOME_OF.get(name)
    if module is None:
        msg = f"module {__name__!r} has no attribute {name!r}"
        raise AttributeError(msg)
    value = getattr(import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    """List the public names, imported or not."""
    return sorted(__all__)


__all__ = ["Detections", "LegDetector", "Legs", "People", "pair_legs"]
