"""Learning: datasets, the paper's classifiers, training, evaluation, model files.

The names below are imported on first use (module ``__getattr__``), so that importing one
module of the package, such as :mod:`legdet.learn.modelfile` for detection, does not import
scikit-learn, XGBoost and LightGBM with the rest.
"""

from importlib import import_module
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from legdet.learn.datasets import (
        Split,
        balance,
        grouped_split,
        honest_protocol,
        labelled,
        paper_protocol,
        stratified_split,
    )
    from legdet.learn.evaluate import Metrics, evaluate
    from legdet.learn.modelfile import LoadedModel, Manifest, load_model, save_model
    from legdet.learn.models import MODELS, PAPER_MODELS, ModelSpec, model_spec
    from legdet.learn.train import FitResult, fit_model

_HOMES = {
    "legdet.learn.datasets": (
        "Split",
        "balance",
        "grouped_split",
        "honest_protocol",
        "labelled",
        "paper_protocol",
        "stratified_split",
    ),
    "legdet.learn.evaluate": ("Metrics", "evaluate"),
    "legdet.learn.modelfile": ("LoadedModel", "Manifest", "load_model", "save_model"),
    "legdet.learn.models": ("MODELS", "PAPER_MODELS", "ModelSpec", "model_spec"),
    "legdet.learn.train": ("FitResult", "fit_model"),
}
_HOME_OF = {name: module for module, names in _HOMES.items() for name in names}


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


__all__ = [
    "MODELS",
    "PAPER_MODELS",
    "FitResult",
    "LoadedModel",
    "Manifest",
    "Metrics",
    "ModelSpec",
    "Split",
    "balance",
    "evaluate",
    "fit_model",
    "grouped_split",
    "honest_protocol",
    "labelled",
    "load_model",
    "model_spec",
    "paper_protocol",
    "save_model",
    "stratified_split",
]
