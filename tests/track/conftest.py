"""Fixtures of the tracking tests: the numpy reference Kalman filter."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import ModuleType

import pytest


@pytest.fixture(scope="session")
def reference() -> ModuleType:
    """The plain numpy Kalman filter (``kalman_reference.py`` beside this file)."""
    path = Path(__file__).with_name("kalman_reference.py")
    spec = importlib.util.spec_from_file_location("kalman_reference", path)
    assert spec is not None
    assert spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
