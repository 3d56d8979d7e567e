"""The models that ship inside the package, and where to find them.

``default``: for real scanners (trained on real recordings, features free of the scanner's
resolution); ``simulator``: for scans of legdet's own simulator. A command's ``--model`` takes
either name, or a model file.

How it is built (the recipe, which needs the simulator and the training stack) lives in
:mod:`legdet.experiments.default_model`; detection only reads the file.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

from legdet.model.file import LoadedModel, load_model

__all__ = [
    "DEFAULT_MODEL_NAME",
    "SHIPPED_MODELS",
    "SIMULATOR_MODEL_NAME",
    "default_model_path",
    "load_default_model",
    "shipped_model_path",
    "simulator_model_path",
]

DEFAULT_MODEL_NAME = "default.legdet.onnx"

SIMULATOR_MODEL_NAME = "simulator.legdet.onnx"

SHIPPED_MODELS = {"default": DEFAULT_MODEL_NAME, "simulator": SIMULATOR_MODEL_NAME}
"""The shipped models by name."""


def default_model_path() -> Path:
    """Where the shipped default model lies inside the installed package."""
    return Path(str(files("legdet") / "models" / DEFAULT_MODEL_NAME))


def simulator_model_path() -> Path:
    """Where the shipped simulator model lies inside the installed package."""
    return Path(str(files("legdet") / "models" / SIMULATOR_MODEL_NAME))


def shipped_model_path(model: Path | str) -> Path:
    """Resolve a model option: a shipped model's name (``default``, ``simulator``), or a file.

    Args:
        model: A name of :data:`SHIPPED_MODELS`, or a path.

    Returns:
        The model file.
    """
    name = str(model)
    if name in SHIPPED_MODELS and not Path(name).exists():
        return Path(str(files("legdet") / "models" / SHIPPED_MODELS[name]))
    return Path(model)


def load_default_model() -> LoadedModel:
    """Load the shipped default model (for real scanners)."""
    return load_model(default_model_path())
