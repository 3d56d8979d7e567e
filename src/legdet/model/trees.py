"""A compiled predictor for tree-ensemble model files: a scan's classifier call in microseconds.

At the size of one scan (about 20 segments) onnxruntime spends most of its time on the call itself
(about 200 us for 20 rows of the default model, 200 trees of depth 6, one thread, on the bench
machine); walking the trees in a numba kernel takes a sixth of that (``legdet bench detect``
prints both). The kernel
reads the arrays of the model file's single ``ai.onnx.ml`` ``TreeEnsembleClassifier`` node, so it
runs the very model that onnxruntime runs, and it is checked against onnxruntime when it is built.
The compiled walk runs in detection wherever the model is a tree ensemble it supports; onnxruntime
runs everything else and is the oracle: ``tests/model/test_trees.py`` holds the two equal (every
test mode at the thresholds, and the default model on simulated scans).

Supported: a graph that is one binary ``TreeEnsembleClassifier`` node (classes 0 and 1) from the
``features`` input to the ``probabilities`` output, with leaf scores either for class 0 only
(onnxruntime then reports their sum, or its sigmoid under a ``LOGISTIC`` post-transform, as the
probability of class 1: XGBoost, LightGBM, and scikit-learn forests through skl2onnx), or for both
classes without a post-transform (the class 1 sum), trees at most :data:`MAX_DEPTH` deep, tests
``<``, ``<=``, ``>``, ``>=``. Anything else (another model, another transform, equality tests) is
not a tree ensemble we run: :func:`compiled_classifier` then returns the onnxruntime model itself.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Any, NamedTuple, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from legdet.errors import FeatureError
from legdet.jit import compiled, packed
from legdet.model.cache import cached_trees, store_trees
from legdet.model.file import INPUT_NAME, OUTPUT_NAME, LoadedModel
from legdet.model.onnxproto import OnnxFile

__all__ = [
    "AGREEMENT_TOLERANCE",
    "MAX_DEPTH",
    "Classifier",
    "CompiledTrees",
    "TreeEnsemble",
    "compiled_classifier",
    "tree_ensemble",
]

logger = logging.getLogger(__name__)

AGREEMENT_TOLERANCE = 1e-5
"""Largest difference from onnxruntime's probabilities that a compiled predictor may show."""

_MODES = {b"BRANCH_LEQ", b"BRANCH_LT", b"BRANCH_GTE", b"BRANCH_GT", b"LEAF"}
_PROBE_ROWS = 512
MAX_DEPTH = 12
"""Deepest trees the compiled predictor takes (a tree is padded to 2^depth leaves)."""


class Classifier(Protocol):
    """What detection needs of a classifier: leg probabilities for a batch of feature rows."""

    def predict_proba(self, X: ArrayLike) -> NDArray[np.float32]:
        """Return the probability that each row (n, n_features) is a leg, float32 (n,)."""
        ...


class TreeEnsemble(NamedTuple):
    """The trees of a binary tree-ensemble classifier, each as a complete tree in heap order.

    Every tree is padded to the same depth ``D``: branch ``k`` of a tree (0 the root) sends a row
    to branch ``2k + 1`` when its feature (in float32) is below ``threshold[t, k]`` and to
    ``2k + 2`` otherwise; after ``D`` steps the row is at leaf ``k - (2^D - 1)``. ONNX's ``<=``,
    ``>=`` and ``>`` tests are rewritten to this form (``<=`` as ``<`` the next float32 up, ``>=``
    and ``>`` with the subtrees swapped). A leaf above depth ``D`` becomes a chain of branches with
    threshold +inf (every finite value goes left) over copies of its value.

    Attributes:
        feature: Feature column of each branch, uint16 (n_trees, 2^D - 1).
        threshold: Threshold of each branch, float32 (n_trees, 2^D - 1).
        leaf: Score each leaf adds, float32 as in ONNX (n_trees, 2^D).
        depth: ``D``, the depth of the deepest tree (branches from root to leaf).
        base: Score before any tree.
        is_logistic: Probability is ``sigmoid(score)`` (else the score itself, clipped to [0, 1]).

    A NamedTuple, so that the compiled walk takes it whole (:func:`legdet.jit.packed`).
    """

    feature: NDArray[np.uint16]
    threshold: NDArray[np.float32]
    leaf: NDArray[np.float32]
    depth: int
    base: float
    is_logistic: bool


@dataclass(frozen=True)
class _Node:
    """One ONNX tree node in the ``<`` form: a leaf when ``below`` is -1."""

    feature: int
    threshold: float
    below: int
    not_below: int
    value: float


def _scoring(a: dict[str, Any]) -> tuple[int, bool, float] | None:
    """Class whose leaf weights make the score, whether it is logistic, and the base score."""
    class_ids = set(np.asarray(a["class_ids"], np.int64).tolist())
    transform = a.get("post_transform", b"NONE")
    base_values = [float(b) for b in a.get("base_values", [])]
    if class_ids == {0} and transform in (b"LOGISTIC", b"NONE"):
        # One score: onnxruntime reports it (or its sigmoid) as the probability of class 1.
        return 0, transform == b"LOGISTIC", base_values[0] if base_values else 0.0
    if class_ids == {0, 1} and transform == b"NONE":
        return 1, False, base_values[1] if len(base_values) == 2 else 0.0
    return None


def _nodes(a: dict[str, Any], wanted: int) -> dict[tuple[int, int], _Node]:
    """The nodes by (tree id, node id), tests rewritten as ``<``, leaves with their score."""
    values: dict[tuple[int, int], float] = {}
    for cid, tid, nid, w in zip(
        a["class_ids"], a["class_treeids"], a["class_nodeids"], a["class_weights"], strict=True
    ):
        if cid == wanted:
            values[tid, nid] = values.get((tid, nid), 0.0) + float(w)
    nodes = {}
    for tid, nid, mode, feature, thr, yes, no in zip(
        a["nodes_treeids"],
        a["nodes_nodeids"],
        a["nodes_modes"],
        a["nodes_featureids"],
        a["nodes_values"],
        a["nodes_truenodeids"],
        a["nodes_falsenodeids"],
        strict=True,
    ):
        t32 = np.float32(thr)
        if mode == b"LEAF":
            node = _Node(0, 0.0, -1, -1, values.get((tid, nid), 0.0))
        elif mode in (b"BRANCH_LT", b"BRANCH_GTE"):
            below, not_below = (yes, no) if mode == b"BRANCH_LT" else (no, yes)
            node = _Node(int(feature), float(t32), int(below), int(not_below), 0.0)
        else:  # BRANCH_LEQ, BRANCH_GT: x <= t is x < the next float32 after t
            up = float(np.nextafter(t32, np.float32(np.inf)))
            below, not_below = (yes, no) if mode == b"BRANCH_LEQ" else (no, yes)
            node = _Node(int(feature), up, int(below), int(not_below), 0.0)
        nodes[int(tid), int(nid)] = node
    return nodes


def _depth(nodes: dict[tuple[int, int], _Node], tree: int, nid: int, limit: int) -> int:
    """Depth below a node; ``limit + 1`` as soon as it is deeper than ``limit`` (or cyclic)."""
    node = nodes[tree, nid]
    if node.below < 0:
        return 0
    if limit == 0:
        return 1
    return 1 + max(
        _depth(nodes, tree, node.below, limit - 1), _depth(nodes, tree, node.not_below, limit - 1)
    )


def _roots(nodes: dict[tuple[int, int], _Node]) -> dict[int, int] | None:
    """The root node id of each tree (the node no other node points to), or None if not one."""
    children = {
        (t, c) for (t, _), n in nodes.items() if n.below >= 0 for c in (n.below, n.not_below)
    }
    if not children <= nodes.keys():
        return None
    roots: dict[int, int] = {}
    for t, nid in nodes.keys() - children:
        if t in roots:
            return None
        roots[t] = nid
    return roots if len(roots) == len({t for t, _ in nodes}) else None


def tree_ensemble(model: OnnxFile) -> TreeEnsemble | None:
    """Read the trees of a model file's graph, if it is one binary tree-ensemble classifier.

    Args:
        model: The parsed ONNX file (:func:`legdet.model.onnxproto.parse_onnx`).

    Returns:
        The trees, or None when the graph is anything else (see the module docstring) or its
        trees are deeper than :data:`MAX_DEPTH`.
    """
    graph = model.nodes
    if len(graph) != 1 or graph[0].op_type != "TreeEnsembleClassifier":
        return None
    if graph[0].inputs != (INPUT_NAME,) or OUTPUT_NAME not in graph[0].outputs:
        return None
    a = graph[0].attributes
    if list(a.get("classlabels_int64s", [])) != [0, 1] or "nodes_values_as_tensor" in a:
        return None
    scoring = _scoring(a)
    if scoring is None or not {bytes(m) for m in a["nodes_modes"]} <= _MODES:
        return None
    wanted, is_logistic, base = scoring
    nodes = _nodes(a, wanted)
    roots = _roots(nodes)
    if roots is None:
        return None
    trees = sorted(roots)
    depth = max(_depth(nodes, t, roots[t], MAX_DEPTH) for t in trees)
    if depth > MAX_DEPTH or max(n.feature for n in nodes.values()) > np.iinfo(np.uint16).max:
        return None
    n_branches = 2**depth - 1
    feature = np.zeros((len(trees), n_branches), np.uint16)
    threshold = np.full((len(trees), n_branches), np.inf, np.float32)
    leaf = np.zeros((len(trees), 2**depth), np.float32)
    for row, tree in enumerate(trees):
        stack = [(roots[tree], 0)]  # (ONNX node id, heap position)
        while stack:
            nid, k = stack.pop()
            node = nodes[tree, nid]
            if node.below >= 0:
                feature[row, k], threshold[row, k] = node.feature, node.threshold
                stack += [(node.below, 2 * k + 1), (node.not_below, 2 * k + 2)]
                continue
            # A leaf at heap position k: every leaf of the complete subtree under k is this one.
            first, last = k, k
            while first < n_branches:
                first, last = 2 * first + 1, 2 * last + 2
            leaf[row, first - n_branches : last - n_branches + 1] = node.value
    return TreeEnsemble(feature, threshold, leaf, depth, base, is_logistic)


_BLOCK = 8  # rows that walk the trees together


@compiled
def _walk8(
    block: NDArray[np.float32],
    trees: TreeEnsemble,
    score: NDArray[np.float64],
    first: int,
    count: int,
) -> None:
    """Scores of rows ``first .. first + count - 1`` (``count`` <= 8) from one block of rows.

    ``block`` holds eight rows feature-major (value ``j`` of row ``r`` at ``8 j + r``), so each
    row's load is at a constant offset from the block: eight heap positions and a few pointers
    fit in the CPU's registers, and the eight independent chains of loads overlap.
    """
    feature, threshold, leaf, depth = trees.feature, trees.threshold, trees.leaf, trees.depth
    n_branches = np.uint64(threshold.shape[1])
    one, two, eight = np.uint64(1), np.uint64(2), np.uint64(8)
    o1, o2, o3 = np.uint64(1), np.uint64(2), np.uint64(3)
    o4, o5, o6, o7 = np.uint64(4), np.uint64(5), np.uint64(6), np.uint64(7)
    s0 = s1 = s2 = s3 = s4 = s5 = s6 = s7 = trees.base
    for t in range(threshold.shape[0]):
        f, th, lf = feature[t], threshold[t], leaf[t]
        k0 = k1 = k2 = k3 = k4 = k5 = k6 = k7 = np.uint64(0)
        for _ in range(depth):
            k0 = two * k0 + one + np.uint64(block[eight * np.uint64(f[k0])] >= th[k0])
            k1 = two * k1 + one + np.uint64(block[eight * np.uint64(f[k1]) + o1] >= th[k1])
            k2 = two * k2 + one + np.uint64(block[eight * np.uint64(f[k2]) + o2] >= th[k2])
            k3 = two * k3 + one + np.uint64(block[eight * np.uint64(f[k3]) + o3] >= th[k3])
            k4 = two * k4 + one + np.uint64(block[eight * np.uint64(f[k4]) + o4] >= th[k4])
            k5 = two * k5 + one + np.uint64(block[eight * np.uint64(f[k5]) + o5] >= th[k5])
            k6 = two * k6 + one + np.uint64(block[eight * np.uint64(f[k6]) + o6] >= th[k6])
            k7 = two * k7 + one + np.uint64(block[eight * np.uint64(f[k7]) + o7] >= th[k7])
        s0 += lf[k0 - n_branches]
        s1 += lf[k1 - n_branches]
        s2 += lf[k2 - n_branches]
        s3 += lf[k3 - n_branches]
        s4 += lf[k4 - n_branches]
        s5 += lf[k5 - n_branches]
        s6 += lf[k6 - n_branches]
        s7 += lf[k7 - n_branches]
    sums = (s0, s1, s2, s3, s4, s5, s6, s7)
    for j in range(count):
        score[first + j] = sums[j]


@compiled
def _predict(rows: NDArray[np.float64], trees: TreeEnsemble) -> tuple[bool, NDArray[np.float32]]:
    """Return True and the probability of each row, or False if a value is not finite in float32.

    The rows are copied to float32 in blocks of eight (zeros after the last row), feature-major
    inside a block; each block walks every tree in :func:`_walk8`. Each row's score is ``base``
    plus its leaves, tree by tree. ``trees`` may be :func:`legdet.jit.packed`.
    """
    trees = TreeEnsemble(*trees)  # named again: legdet.jit
    n, n_features = rows.shape
    out = np.empty(n, np.float32)
    size = n_features * _BLOCK
    n_blocks = (n + _BLOCK - 1) // _BLOCK
    X = np.zeros(n_blocks * size, np.float32)
    for i in range(n):
        at = (i // _BLOCK) * size + i % _BLOCK
        for j in range(n_features):
            value = np.float32(rows[i, j])
            if not math.isfinite(value):
                return False, out
            X[at + j * _BLOCK] = value
    score = np.empty(n)
    for b in range(n_blocks):
        first = b * _BLOCK
        block = X[b * size : (b + 1) * size]
        _walk8(block, trees, score, first, min(_BLOCK, n - first))
    for i in range(n):
        if trees.is_logistic:
            out[i] = 1.0 / (1.0 + math.exp(-score[i]))
        else:
            out[i] = min(max(score[i], 0.0), 1.0)
    return True, out


class CompiledTrees:
    """Leg probabilities from a tree ensemble, by a compiled walk over its trees (one thread).

    Attributes:
        trees: The ensemble.
        n_features: Number of feature columns it takes.
    """

    name = "compiled trees (numba)"

    def __init__(self, trees: TreeEnsemble, n_features: int) -> None:
        self.trees = trees
        self.n_features = n_features
        self._packed = packed(trees)

    def predict_proba(self, X: ArrayLike) -> NDArray[np.float32]:
        """Return the probability that each row is a leg.

        Args:
            X: Features (n, n_features) in the model's column order; compared in float32.

        Returns:
            Probability of a leg per row, float32 (n,) in [0, 1].

        Raises:
            FeatureError: If X does not have n_features columns or holds a value that is not
                finite in float32 (a model file gives such values no defined meaning here).
        """
        rows = np.ascontiguousarray(X, dtype=np.float64)
        if rows.ndim != 2 or rows.shape[1] != self.n_features:
            msg = (
                f"compiled trees: features must have shape (n, {self.n_features}), got {rows.shape}"
            )
            raise FeatureError(msg)
        ok, out = _predict(rows, self._packed)
        if not ok:
            with np.errstate(over="ignore"):
                bad = int(np.sum(~np.isfinite(rows.astype(np.float32))))
            msg = f"compiled trees: {bad} feature values are not finite in float32"
            raise FeatureError(msg)
        return out


def _probe_rows(trees: TreeEnsemble, n_features: int) -> NDArray[np.float64]:
    """Rows that reach many leaves: values at, just below and just above the thresholds."""
    rng = np.random.default_rng(0)
    rows = rng.normal(size=(_PROBE_ROWS, n_features))
    branch = np.isfinite(trees.threshold)
    for j in range(n_features):
        thresholds = trees.threshold[branch & (trees.feature == j)].astype(np.float64)
        if thresholds.size:
            picks = rng.choice(thresholds, _PROBE_ROWS)
            nudge = rng.choice([-1e-3, 0.0, 1e-3], _PROBE_ROWS) * np.maximum(np.abs(picks), 1e-3)
            rows[:, j] = picks + nudge
    return rows


def _from_cache(model: LoadedModel) -> TreeEnsemble | None:
    """The checked trees of the model file from the cache, if an entry holds them whole."""
    arrays = cached_trees(model.sha256)
    if arrays is None:
        return None
    try:
        return TreeEnsemble(
            feature=arrays["feature"].astype(np.uint16, copy=False),
            threshold=arrays["threshold"].astype(np.float32, copy=False),
            leaf=arrays["leaf"].astype(np.float32, copy=False),
            depth=int(arrays["depth"]),
            base=float(arrays["base"]),
            is_logistic=bool(arrays["is_logistic"]),
        )
    except (KeyError, TypeError, ValueError) as err:
        logger.warning("%s: incomplete compiled-trees cache entry, ignored (%s)", model.path, err)
        return None


def compiled_classifier(model: LoadedModel) -> Classifier:
    """Return the fastest classifier for a model file: compiled trees where possible.

    The compiled predictor is used only if it gives onnxruntime's probabilities within
    :data:`AGREEMENT_TOLERANCE` on probe rows spread over the trees' thresholds; otherwise (or for
    a model that is not a tree ensemble) the onnxruntime model is returned. Trees that passed are
    kept in the cache (:mod:`legdet.model.cache`) under the file's SHA-256, and a later call on the
    same bytes takes them from there without building or checking them again.

    Args:
        model: A loaded model file.

    Returns:
        An object with ``predict_proba``.
    """
    cached = _from_cache(model)
    if cached is not None:
        return CompiledTrees(cached, model.n_features)
    try:
        trees = tree_ensemble(model.onnx)
    except (KeyError, ValueError, IndexError, TypeError) as err:  # a malformed ensemble
        logger.info("%s: trees not readable for the compiled predictor (%s)", model.path, err)
        trees = None
    if trees is None:
        logger.info("%s: not a binary tree ensemble; using onnxruntime", model.path)
        return model
    fast = CompiledTrees(trees, model.n_features)
    probe = _probe_rows(trees, model.n_features)
    worst = float(np.max(np.abs(fast.predict_proba(probe) - model.predict_proba(probe))))
    if not worst <= AGREEMENT_TOLERANCE:
        logger.warning(
            "%s: the compiled predictor differs from onnxruntime by %.3g; using onnxruntime",
            model.path,
            worst,
        )
        return model
    store_trees(model.sha256, trees._asdict())
    return fast
