"""legdet bench realism: simulated scenes of the leg_tracker scanner, the figures, JSON and PNG."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from legdet.cli.main import app
from legdet.config import Config
from legdet.errors import DataFileError, FeatureError
from legdet.experiments.bench.domain import DomainSample, measure_gap, range_weights
from legdet.experiments.bench.realism import (
    FEATURE_SET,
    RealismResult,
    bench_realism,
    realism_markdown,
    simulated_table,
    write_realism,
)

LEG_TRACKER = Path(__file__).resolve().parents[4] / "shared" / "data" / "leg_tracker"
COLUMNS = ("depth", "width")


def _result() -> RealismResult:
    rng = np.random.default_rng(0)
    n = 200
    values = rng.normal(size=(2 * n, 2))
    values[:n, 0] += 2.0  # simulated depth off
    range_m = rng.uniform(1.0, 3.0, 2 * n)
    is_sim = np.arange(2 * n) < n
    sample = DomainSample(COLUMNS, values, range_m, is_sim, range_weights(range_m, is_sim))
    legs = measure_gap("legs", sample, 0.65, seed=0)
    clutter = measure_gap("clutter", sample, 0.70, seed=0)
    return RealismResult(legs=legs, clutter=clutter, n_scans=10, seed=0, folder="nowhere")


def test_write_realism_writes_the_figures_and_one_png(tmp_path: Path) -> None:
    result = _result()
    json_path, png = write_realism(result, tmp_path / "out")
    figures = json.loads(json_path.read_text(encoding="utf-8"))
    assert figures["feature_set"] == FEATURE_SET
    assert figures["legs"]["features"][0]["name"] == "depth"
    assert figures["legs"]["auc"] == pytest.approx(result.legs.auc)
    assert png.read_bytes().startswith(b"\x89PNG\r\n\x1a\n")
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == [
        "realism.json",
        "realism_legs.png",
    ]


def test_markdown_names_the_gaps_the_targets_and_the_telling_feature() -> None:
    text = realism_markdown(_result(), top=1)
    assert "| legs | 200 of 200 | 200 of 200 |" in text
    assert "<= 0.65 NOT met" in text
    assert "| depth |" in text
    assert "| width |" not in text


def test_simulated_table_labels_leg_tracker_scans() -> None:
    config = Config().with_overrides("features", feature_set=FEATURE_SET)
    table = simulated_table(("random",), 3, seed=0, config=config)
    assert table.feature_set == FEATURE_SET
    assert set(table.recording.tolist()) == {"random"}
    assert np.any(table.label == 0)


def test_simulated_table_needs_scans() -> None:
    with pytest.raises(FeatureError, match=r"n_scans is 0; expected > 0"):
        simulated_table(("random",), 0, seed=0, config=Config())


def test_cli_refuses_a_missing_folder(tmp_path: Path) -> None:
    result = CliRunner().invoke(app, ["bench", "realism", "--folder", str(tmp_path / "none")])
    assert isinstance(result.exception, DataFileError)
    assert "no such folder of real recordings" in str(result.exception)


@pytest.mark.skipif(not LEG_TRACKER.is_dir(), reason=f"no leg_tracker data at {LEG_TRACKER}")
def test_real_recordings_against_a_few_simulated_scans(tmp_path: Path) -> None:
    for name in ("positive_2_extracted.bag", "negative_2.bag"):  # the smallest positive bag
        (tmp_path / name).symlink_to(LEG_TRACKER / name)
    result = bench_realism(tmp_path, n_scans=20, seed=0, config=Config())
    for gap in (result.legs, result.clutter):
        assert 0.5 <= gap.auc <= 1.0
        assert gap.n_real > 0
        assert len(gap.features) == 20
        assert all(0.5 <= f.auc <= 1.0 for f in gap.features)
    assert result.clutter.n_real_all > result.legs.n_real_all
