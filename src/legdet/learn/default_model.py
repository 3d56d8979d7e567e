"""The default model that ships with legdet: XGBoost on the simulator's paper-sized data set.

Rebuilt reproducibly by ``make model`` (``legdet default-model``): simulate the paper's three
scenarios (seed 0), extract the ``paper`` features, balance, split 75/25 as the paper does, fit
XGBoost with the paper's settings (depth 6, 200 trees; no search, so the file is the same every
time), and save it as ONNX with its manifest inside the package. Detection loads it when the user
gives no model.
"""

from __future__ import annotations

from collections.abc import Callable
from importlib.resources import files
from pathlib import Path

import numpy as np
from sklearn.base import clone
from sklearn.model_selection import StratifiedKFold, cross_val_score

from legdet.config import Config
from legdet.learn.datasets import labelled, paper_protocol, xy
from legdet.learn.evaluate import evaluate
from legdet.learn.modelfile import LoadedModel, load_model, manifest_for, save_model
from legdet.learn.models import model_spec
from legdet.learn.train import FitResult

__all__ = ["DEFAULT_MODEL_NAME", "build_default_model", "default_model_path", "load_default_model"]

DEFAULT_MODEL_NAME = "default.legdet.onnx"


def default_model_path() -> Path:
    """Where the shipped default model lies inside the installed package."""
    return Path(str(files("legdet") / "models" / DEFAULT_MODEL_NAME))


def load_default_model() -> LoadedModel:
    """Load the shipped default model (``paper`` features, SICK LMS200 simulation)."""
    return load_model(default_model_path())


def build_default_model(
    out: Path | None = None,
    *,
    seed: int = 0,
    scale: float = 1.0,
    progress: Callable[[str], None] | None = None,
) -> Path:
    """Train the default model from the simulator and save it.

    Args:
        out: Output file (default: the package's own copy, :func:`default_model_path`).
        seed: Seed of the simulation, balancing and split.
        scale: Fraction of the paper-sized data set.
        progress: Called with a short message before each step.

    Returns:
        The file written.
    """
    from legdet.reproduce import PAPER_SCENARIOS, simulate_paper_tables  # noqa: PLC0415
    from legdet.sim.scenarios import DEFAULT_SCANS  # noqa: PLC0415

    say = progress or (lambda _m: None)
    config = Config()
    scans = {name: max(1, round(DEFAULT_SCANS[name] * scale)) for name in PAPER_SCENARIOS}
    table = simulate_paper_tables(scans, seed, config, say)["paper"]
    split = paper_protocol(labelled(table), seed)
    X, y = xy(split.train)
    spec = model_spec("xgboost")
    say("fitting XGBoost (depth 6, 200 trees)")
    build = spec.build(seed).set_params(**spec.paper_params)
    folds = StratifiedKFold(n_splits=5, shuffle=True, random_state=seed)
    cv_f1 = float(np.mean(cross_val_score(clone(build), X, y, cv=folds, scoring="f1")))
    estimator = build.fit(X, y)
    fit = FitResult(
        name=spec.name,
        label=spec.label,
        estimator=estimator,
        best_params=dict(spec.paper_params),
        cv_f1=cv_f1,
        grid_size=1,
        search_rows=len(y),
        train_rows=len(y),
        seconds=0.0,  # not recorded, so that the shipped file is the same on every rebuild
    )
    Xt, yt = xy(split.test)
    metrics = evaluate(yt, estimator.predict_proba(Xt)[:, 1], split.test.range)
    manifest = manifest_for(fit, table, config, split, metrics, seed)
    return save_model(estimator, manifest, out or default_model_path())
