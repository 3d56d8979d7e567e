"""A domain gap: how well a small classifier tells simulated segments from real ones.

The rows of both sides are weighted by range band (:func:`range_weights`) so that where the
segments lie cannot tell them apart, only their shape; a gradient-boosted classifier
(XGBoost, depth 4, 100 trees) is cross-validated on them (:func:`domain_auc`, stratified
5-fold ROC-AUC: 0.5 means indistinguishable), and each feature alone is scored the same way
(:func:`feature_gaps`). :mod:`legdet.experiments.bench.realism` applies it to the simulator and
the leg_tracker recordings.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields

import numpy as np
from numpy.typing import NDArray
from sklearn.metrics import roc_auc_score
from sklearn.model_selection import StratifiedKFold
from xgboost import XGBClassifier

from legdet.errors import FeatureError
from legdet.features.table import FeatureTable

__all__ = [
    "N_FOLDS",
    "RANGE_BAND_M",
    "DomainGap",
    "DomainSample",
    "FeatureGap",
    "domain_auc",
    "feature_gaps",
    "measure_gap",
    "range_weights",
]

RANGE_BAND_M = 0.5
"""Width of the range bands whose weight is equalised between the two sides (m)."""

N_FOLDS = 5
"""Folds of the stratified cross-validation."""


def _domain_classifier(seed: int) -> XGBClassifier:
    """The domain classifier: small on purpose, so the gap measures the data, not the model."""
    return XGBClassifier(
        n_estimators=100, max_depth=4, tree_method="hist", n_jobs=2, random_state=seed
    )


@dataclass(frozen=True)
class DomainSample:
    """Simulated and real rows of one comparison, with their range weights.

    Attributes:
        columns: Feature names, in column order.
        values: Features, shape (n, len(columns)).
        range_m: Distance of each segment's centroid from the sensor, shape (n,) (m).
        is_sim: True for simulated rows, shape (n,).
        weight: Weight of each row (:func:`range_weights`), shape (n,).
    """

    columns: tuple[str, ...]
    values: NDArray[np.float64]
    range_m: NDArray[np.float64]
    is_sim: NDArray[np.bool_]
    weight: NDArray[np.float64]

    def __post_init__(self) -> None:
        values = np.array(self.values, np.float64)
        if values.ndim != 2 or values.shape[1] != len(self.columns):
            msg = (
                f"domain sample: values have shape {values.shape}; expected (n, "
                f"{len(self.columns)}) for columns {self.columns}"
            )
            raise FeatureError(msg)
        object.__setattr__(self, "values", values)
        values.flags.writeable = False
        for name, dtype in (("range_m", np.float64), ("is_sim", np.bool_), ("weight", np.float64)):
            column = np.array(getattr(self, name), dtype).reshape(-1)
            if column.size != values.shape[0]:
                msg = f"domain sample: {name} has {column.size} rows, values have {values.shape[0]}"
                raise FeatureError(msg)
            column.flags.writeable = False
            object.__setattr__(self, name, column)

    @classmethod
    def of(cls, sim: FeatureTable, real: FeatureTable, band_m: float) -> DomainSample:
        """Stack a simulated and a real table and weight them by range band.

        Args:
            sim: Simulated rows.
            real: Real rows, with the same columns.
            band_m: Width of the range bands (m).

        Returns:
            The sample, simulated rows first.

        Raises:
            FeatureError: If the two tables have different columns.
        """
        if sim.columns != real.columns:
            msg = f"domain sample: simulated columns {sim.columns} differ from real {real.columns}"
            raise FeatureError(msg)
        range_m = np.concatenate([sim.range, real.range])
        is_sim = np.concatenate([np.ones(sim.n_rows, np.bool_), np.zeros(real.n_rows, np.bool_)])
        return cls(
            columns=sim.columns,
            values=np.vstack([sim.values, real.values]),
            range_m=range_m,
            is_sim=is_sim,
            weight=range_weights(range_m, is_sim, band_m),
        )


def range_weights(
    range_m: NDArray[np.float64], is_sim: NDArray[np.bool_], band_m: float = RANGE_BAND_M
) -> NDArray[np.float64]:
    """Weight rows so that every range band has the same total weight on both sides.

    In a band with ``r`` real and ``s`` simulated rows, each real row weighs 1 and each simulated
    row ``r / s``; a band without rows on one side weighs 0 on both. Both sides then have the same
    total weight and the same weighted distribution over bands.

    Args:
        range_m: Distance of each row from the sensor, shape (n,) (m).
        is_sim: True for simulated rows, shape (n,).
        band_m: Width of a band (m), > 0.

    Returns:
        Weight of each row, shape (n,), >= 0.

    Raises:
        FeatureError: If ``band_m`` is not positive or the shapes differ.
    """
    range_m = np.asarray(range_m, np.float64).reshape(-1)
    is_sim = np.asarray(is_sim, np.bool_).reshape(-1)
    if not band_m > 0:
        msg = f"range_weights: band_m is {band_m}; expected > 0 (m)"
        raise FeatureError(msg)
    if range_m.size != is_sim.size:
        msg = f"range_weights: {range_m.size} ranges but {is_sim.size} is_sim flags"
        raise FeatureError(msg)
    band = np.floor(range_m / band_m).astype(np.int64)
    _, index = np.unique(band, return_inverse=True)
    n_sim = np.bincount(index, weights=is_sim.astype(np.float64))
    n_real = np.bincount(index, weights=(~is_sim).astype(np.float64))
    shared = (n_sim > 0) & (n_real > 0)
    sim_w = np.divide(n_real, n_sim, out=np.zeros_like(n_real), where=shared)
    return np.where(is_sim, sim_w[index], shared[index].astype(np.float64))


def _check_sample(sample: DomainSample, where: str) -> NDArray[np.bool_]:
    used = sample.weight > 0
    counts = (int(np.sum(used & sample.is_sim)), int(np.sum(used & ~sample.is_sim)))
    if min(counts) < N_FOLDS:
        msg = (
            f"{where}: {counts[0]} simulated and {counts[1]} real rows in shared range bands; "
            f"expected at least {N_FOLDS} of each"
        )
        raise FeatureError(msg)
    return used


def domain_auc(sample: DomainSample, seed: int) -> tuple[float, tuple[float, ...]]:
    """Cross-validate the domain classifier: how well it tells simulated rows from real ones.

    Stratified 5-fold (shuffled by ``seed``) over the rows of positive weight; the classifier is
    trained with the range weights and every row gets one held-out score.

    Args:
        sample: The rows and their weights.
        seed: Seed of the folds and the classifier.

    Returns:
        The weighted ROC-AUC of all held-out scores together (0.5: indistinguishable), and the
        weighted ROC-AUC of each fold.

    Raises:
        FeatureError: If fewer than 5 rows of either side have positive weight.
    """
    used = _check_sample(sample, "domain_auc")
    x, y, w = sample.values[used], sample.is_sim[used].astype(np.int64), sample.weight[used]
    score = np.zeros(y.size, np.float64)
    per_fold = []
    splitter = StratifiedKFold(n_splits=N_FOLDS, shuffle=True, random_state=seed)
    for train, test in splitter.split(x, y):
        model = _domain_classifier(seed).fit(x[train], y[train], sample_weight=w[train])
        score[test] = model.predict_proba(x[test])[:, 1]
        per_fold.append(float(roc_auc_score(y[test], score[test], sample_weight=w[test])))
    return float(roc_auc_score(y, score, sample_weight=w)), tuple(per_fold)


@dataclass(frozen=True)
class FeatureGap:
    """One feature alone as a sim-vs-real score.

    Attributes:
        name: The feature's column.
        auc: Weighted ROC-AUC of the feature as a score, max(AUC, 1 - AUC) (0.5: no difference).
        sim_median: Weighted median among simulated rows.
        real_median: Weighted median among real rows.
    """

    name: str
    auc: float
    sim_median: float
    real_median: float


def _weighted_median(values: NDArray[np.float64], weight: NDArray[np.float64]) -> float:
    order = np.argsort(values, kind="stable")
    cumulative = np.cumsum(weight[order])
    return float(values[order][np.searchsorted(cumulative, 0.5 * cumulative[-1])])


def feature_gaps(sample: DomainSample) -> tuple[FeatureGap, ...]:
    """Score each feature alone as a sim-vs-real score, most telling first.

    Args:
        sample: The rows and their weights.

    Returns:
        One entry per column, sorted by AUC, highest first (ties in column order).

    Raises:
        FeatureError: If fewer than 5 rows of either side have positive weight.
    """
    used = _check_sample(sample, "feature_gaps")
    y, w, is_sim = sample.is_sim[used].astype(np.int64), sample.weight[used], sample.is_sim[used]
    gaps = []
    for k, name in enumerate(sample.columns):
        v = sample.values[used, k]
        auc = float(roc_auc_score(y, v, sample_weight=w))
        gaps.append(
            FeatureGap(
                name=name,
                auc=max(auc, 1.0 - auc),
                sim_median=_weighted_median(v[is_sim], w[is_sim]),
                real_median=_weighted_median(v[~is_sim], w[~is_sim]),
            )
        )
    return tuple(sorted(gaps, key=lambda g: -g.auc))


@dataclass(frozen=True)
class DomainGap:
    """How well the domain classifier tells one kind of simulated segment from the real ones.

    Attributes:
        name: ``legs`` or ``clutter``.
        auc: Cross-validated weighted ROC-AUC of the domain classifier (0.5: indistinguishable).
        fold_aucs: The same per fold.
        target: The issue's target (AUC at most this).
        n_sim: Simulated rows in shared range bands (weight > 0).
        n_real: Real rows in shared range bands.
        n_sim_all: Simulated rows before the range bands.
        n_real_all: Real rows before the range bands.
        range_span_m: Nearest and farthest range of the rows in shared bands (m).
        features: Each feature alone, most telling first.
        sample: The rows behind the figures (for the histograms; not in :meth:`as_dict`).
    """

    name: str
    auc: float
    fold_aucs: tuple[float, ...]
    target: float
    n_sim: int
    n_real: int
    n_sim_all: int
    n_real_all: int
    range_span_m: tuple[float, float]
    features: tuple[FeatureGap, ...]
    sample: DomainSample = field(repr=False, compare=False)

    @property
    def is_met(self) -> bool:
        """Whether the AUC is at most the target."""
        return self.auc <= self.target

    def as_dict(self) -> dict[str, object]:
        """Every figure, JSON-ready (without the rows)."""
        out = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "sample"}
        out["features"] = [asdict(g) for g in self.features]
        out["is_met"] = self.is_met
        return out


def measure_gap(name: str, sample: DomainSample, target: float, seed: int) -> DomainGap:
    """Measure the gap of one comparison: the domain classifier and each feature alone.

    Args:
        name: What is compared (``legs``, ``clutter``).
        sample: The rows and their weights.
        target: The AUC to stay at or under.
        seed: Seed of the folds and the classifier.

    Returns:
        The gap.

    Raises:
        FeatureError: If fewer than 5 rows of either side have positive weight.
    """
    auc, per_fold = domain_auc(sample, seed)
    used = sample.weight > 0
    return DomainGap(
        name=name,
        auc=auc,
        fold_aucs=per_fold,
        target=target,
        n_sim=int(np.sum(used & sample.is_sim)),
        n_real=int(np.sum(used & ~sample.is_sim)),
        n_sim_all=int(np.sum(sample.is_sim)),
        n_real_all=int(np.sum(~sample.is_sim)),
        range_span_m=(float(sample.range_m[used].min()), float(sample.range_m[used].max())),
        features=feature_gaps(sample),
        sample=sample,
    )
