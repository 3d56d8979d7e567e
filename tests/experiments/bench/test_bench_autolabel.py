"""``legdet bench autolabel``: the quality sweep on a few scans."""

from __future__ import annotations

import json

from typer.testing import CliRunner

from legdet.cli.main import app
from legdet.config import Config
from legdet.experiments.bench.autolabel import bench_autolabel, quality_sweep, sweep_markdown
from legdet.sim.scenarios import make_scenario
from legdet.sim.simulate import simulate


def test_sweep_has_a_row_per_setting() -> None:
    recordings = [simulate(make_scenario("group", 1, 3), Config().sim)]
    rows = quality_sweep(
        recordings,
        Config(),
        noise_px=(0.0, 8.0),
        rotation_error_deg=(2.0,),
        translation_error_cm=(5.0,),
        both=((1.0, 2.0),),
    )
    assert [r.setting for r in rows] == [
        "defaults",
        "ideal pose model",
        "noise 0 px",
        "noise 8 px",
        "rotation 2 deg",
        "translation 5 cm",
        "rotation 1 deg + translation 2 cm",
    ]
    assert rows[3].noise_px == 8.0
    assert rows[4].rotation_error_deg == 2.0
    assert rows[5].translation_error_cm == 5.0
    assert all(r.quality.scans == 3 for r in rows)
    # The truth does not depend on the setting.
    assert len({r.quality.legs_in_view for r in rows}) == 1
    table = sweep_markdown(rows)
    assert table.count("\n") == len(rows) + 1
    assert "| rotation 2 deg | 3 |" in table


def test_bench_autolabel_and_its_command() -> None:
    result = bench_autolabel(n_scans=6)
    assert result.scans == 6
    assert result.ms_per_scan > 0.0
    data = result.as_dict()
    assert data["goal"] == {"precision": 0.99, "recall": 0.9}
    assert isinstance(data["meets_goal"], bool)
    assert result.rows[0].setting == "defaults"
    assert len(result.rows) == len(data["rows"])  # type: ignore[arg-type]
    out = CliRunner().invoke(app, ["bench", "autolabel", "--scans", "3", "--json"])
    assert out.exit_code == 0, out.output
    parsed = json.loads(out.output)
    assert parsed["scans"] == 3
    assert {"precision", "recall", "negative_error"} <= set(parsed["rows"][0])
    text = CliRunner().invoke(app, ["bench", "autolabel", "--scans", "3"])
    assert text.exit_code == 0, text.output
    assert "| setting | scans | precision |" in text.output
