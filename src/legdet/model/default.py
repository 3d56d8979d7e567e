"""The default model that ships inside the package, and where to find it.

How it is built (the recipe, which needs the simulator and the training stack) lives in
:mod:`legdet.experiments.default_model`; detection only reads the file.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

from legdet.model.file import LoadedModel, load_model

__all__ = ["DEFAULT_MODEL_NAME", "default_model_path", "load_default_model"]

DEFAULT_MODEL_NAME = "default.legdet.onnx"


def default_model_path() -> Path:
    """Where the shipped default model lies inside the installed package."""
    return Path(str(files("legdet") / "models" / DEFAULT_MODEL_NAME))


def load_default_model() -> LoadedModel:
    """Load the shipped default model (``paper`` features, SICK LMS200 simulation)."""
    return load_model(default_model_path())
