"""The shape of the house: a one-way import graph, and a runtime that needs no extra.

The import graph is read from the source (every ``import`` and ``from ... import``, deferred ones
inside functions included), so ``pytest tests/test_architecture.py`` is the command that checks
it. The runtime check runs detection in a fresh interpreter that refuses to import any training,
plotting or camera library, as on a robot where ``pip install legdet`` installed no extra.
"""

from __future__ import annotations

import ast
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from legdet.io.files import write_scan_file
from legdet.sensors.laser import Scan

SRC = Path(__file__).resolve().parents[1] / "src"

LAYERS = (
    "version",
    "errors",
    "jit",
    "config",
    "assignment",
    "sensors",
    "results",
    "segment",
    "features",
    "io",
    "pipeline",
    "batch",
    "model",
    "sim",
    "learn",
    "autolabel",
    "detect",
    "track",
    "evaluate",
    "ros",
    "plot",
    "experiments",
    "cli",
    "__init__",
    "__main__",
)
"""legdet's parts from the bottom up: a module imports only its own part and parts below it."""

EXTRAS = (
    "sklearn",
    "xgboost",
    "lightgbm",
    "skl2onnx",
    "onnxmltools",
    "matplotlib",
    "cv2",
    "mediapipe",
    "pyarrow",
    "scipy",
    "onnx",
    "dask",
    "distributed",
)
"""Libraries of the extras (train, autolabel, plot, cluster): the runtime never imports them."""


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    if parts[-1] == "__init__" and len(parts) > 1:
        parts = parts[:-1]
    return ".".join(parts)


def _imports() -> dict[str, set[str]]:
    """Each legdet module and the legdet modules it imports (anywhere in its code)."""
    modules = {_module_name(p): p for p in (SRC / "legdet").rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        found: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")[: len(package.split(".")) - node.level + 1]
                    target = ".".join([*base, node.module] if node.module else base)
                else:
                    target = node.module or ""
                for alias in node.names:
                    full = f"{target}.{alias.name}"
                    found.add(full if full in modules else target)
            elif isinstance(node, ast.Import):
                found.update(alias.name for alias in node.names)
        graph[name] = {m for m in found if m.split(".")[0] == "legdet" and m in modules}
    return graph


def _layer(module: str) -> int:
    parts = module.split(".")
    part = parts[1] if len(parts) > 1 else "__init__"
    assert part in LAYERS, f"{module}: part {part!r} is not in LAYERS; place it there"
    return LAYERS.index(part)


def test_no_module_imports_a_part_above_its_own() -> None:
    upward = [
        f"{module} -> {target}"
        for module, targets in _imports().items()
        for target in targets
        if _layer(target) > _layer(module)
    ]
    assert upward == []


def test_the_import_graph_has_no_cycle() -> None:
    graph = _imports()
    done: set[str] = set()
    cycles: list[str] = []

    def visit(module: str, path: list[str]) -> None:
        if module in path:
            cycles.append(" -> ".join([*path[path.index(module) :], module]))
            return
        if module in done:
            return
        for target in sorted(graph[module]):
            if target != module and not module.startswith(target + "."):
                visit(target, [*path, module])
        done.add(module)

    for module in sorted(graph):
        visit(module, [])
    assert cycles == []


def test_the_library_never_imports_the_experiments_or_the_cli() -> None:
    graph = _imports()
    library = [m for m in graph if _layer(m) < LAYERS.index("experiments")]
    offenders = [
        f"{m} -> {t}"
        for m in library
        for t in graph[m]
        if t.startswith(("legdet.experiments", "legdet.cli"))
    ]
    assert offenders == []


def test_detection_runs_without_any_extra(tmp_path: Path) -> None:
    angles = np.linspace(-np.pi / 2, np.pi / 2, 361)
    ranges = np.full(361, np.inf, np.float32)
    for centre in (60, 66, 200, 207):  # two pairs of leg-sized blobs
        ranges[centre - 3 : centre + 3] = 2.0 + 0.02 * np.abs(np.arange(-3, 3))
    scans = [
        Scan(
            ranges=ranges,
            angle_min=float(angles[0]),
            angle_increment=float(angles[1] - angles[0]),
            range_min=0.0,
            range_max=8.0,
            stamp=0.1 * i,
        )
        for i in range(5)
    ]
    source = tmp_path / "scans.csv"
    write_scan_file(source, scans)
    out = tmp_path / "detections.jsonl"
    script = textwrap.dedent(
        f"""
        import importlib.abc, sys

        BLOCKED = {EXTRAS!r} + ("legdet.learn", "legdet.experiments", "legdet.sim", "legdet.plot")

        class Refuse(importlib.abc.MetaPathFinder):
            def find_spec(self, name, path=None, target=None):
                if any(name == b or name.startswith(b + ".") for b in BLOCKED):
                    raise ImportError(f"{{name}} is an extra: not installed on this robot")
                return None

        sys.meta_path.insert(0, Refuse())
        from legdet.cli.main import app
        from legdet.detect import LegDetector
        from legdet.ros import convert, params
        from legdet.track import Tracker

        LegDetector()
        Tracker()
        try:
            app(["detect", {str(source)!r}, "--out", {str(out)!r}], standalone_mode=False)
        except SystemExit as exit:
            assert not exit.code, exit.code
        loaded = sorted(m for m in sys.modules if m.split(".")[0] in BLOCKED)
        print("loaded:", loaded)
        """
    )
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=300, check=False
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert "loaded: []" in done.stdout
    lines = out.read_text(encoding="utf-8").splitlines()
    assert len(lines) == len(scans)


@pytest.mark.parametrize("part", ["sensors", "results", "model", "evaluate", "experiments"])
def test_every_part_of_the_layout_exists(part: str) -> None:
    assert (SRC / "legdet" / part / "__init__.py").is_file()
