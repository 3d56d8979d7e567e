"""Learning: datasets, the paper's classifiers, training, evaluation, writing model files."""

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
from legdet.learn.export import manifest_for, save_model
from legdet.learn.models import MODELS, PAPER_MODELS, ModelSpec, model_spec
from legdet.learn.train import FitResult, fit_model

__all__ = [
    "MODELS",
    "PAPER_MODELS",
    "FitResult",
    "Metrics",
    "ModelSpec",
    "Split",
    "balance",
    "evaluate",
    "fit_model",
    "grouped_split",
    "honest_protocol",
    "labelled",
    "manifest_for",
    "model_spec",
    "paper_protocol",
    "save_model",
    "stratified_split",
]
