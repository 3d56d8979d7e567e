"""The model file: manifest, reading and verifying, the runtime session, compiled trees.

Writing model files from trained pipelines is training's job (:mod:`legdet.learn.export`).
"""

from legdet.model.default import default_model_path, load_default_model
from legdet.model.file import LoadedModel, Manifest, load_model
from legdet.model.trees import Classifier, compiled_classifier

__all__ = [
    "Classifier",
    "LoadedModel",
    "Manifest",
    "compiled_classifier",
    "default_model_path",
    "load_default_model",
    "load_model",
]
