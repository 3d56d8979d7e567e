"""Feature histograms, simulated against real: one PNG, errors on samples that do not fit."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from legdet.errors import FeatureError
from legdet.plot.realism import plot_feature_histograms


def test_histograms_are_one_png(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    sim, real = rng.normal(size=(50, 3)), rng.normal(size=(40, 3))
    sim[:, 2] = 1.0  # a constant column still gets a panel
    out = plot_feature_histograms(("a", "b", "c"), sim, real, tmp_path / "h.png", title="t")
    assert out.read_bytes().startswith(b"\x89PNG\r\n\x1a\n")


def test_a_sample_of_the_wrong_width_is_an_error(tmp_path: Path) -> None:
    with pytest.raises(FeatureError, match=r"real has shape \(4, 2\); expected \(n > 0, 3\)"):
        plot_feature_histograms(("a", "b", "c"), np.ones((4, 3)), np.ones((4, 2)), tmp_path / "x")
