from __future__ import annotations

import re
from pathlib import Path

import pytest
from pydantic import BaseModel, ValidationError

from legdet.config import Config, load_config
from legdet.errors import ConfigError


def _write(tmp_path: Path, text: str, name: str = "legdet.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_defaults() -> None:
    config = load_config(None)
    assert config == Config()
    segment = config.segment
    assert segment.method == "jump"
    assert segment.jump_distance_m == 0.13
    assert segment.adaptive_lambda_deg == 10.0
    assert segment.adaptive_noise_m == 0.01
    assert segment.adaptive_min_m == 0.05
    assert segment.max_gap_beams == 20
    assert segment.min_points == 3
    assert segment.max_points == 400
    assert segment.range_max_m is None
    assert config.features.feature_set == "paper"


def test_every_field_has_a_default_and_a_description() -> None:
    sections = Config.model_fields
    assert {"segment", "features"} <= set(sections)
    for section_name, section in sections.items():
        model = section.annotation
        assert isinstance(model, type)
        assert issubclass(model, BaseModel), section_name
        assert model.model_config.get("extra") == "forbid", section_name
        assert model.model_config.get("frozen"), section_name
        for name, info in model.model_fields.items():
            assert info.description, f"{section_name}.{name}"
            assert not info.is_required(), f"{section_name}.{name}"


def test_sections_are_frozen() -> None:
    config = Config()
    with pytest.raises(ValidationError, match="frozen"):
        config.segment.min_points = 5


def test_toml_fills_sections(tmp_path: Path) -> None:
    path = _write(
        tmp_path,
        '[segment]\nmethod = "adaptive"\njump_distance_m = 0.2\nmax_gap_beams = 0\n'
        '\n[features]\nfeature_set = "leigh"\n',
    )
    config = load_config(path)
    assert config.segment.method == "adaptive"
    assert config.segment.jump_distance_m == 0.2
    assert config.segment.max_gap_beams == 0
    assert config.segment.min_points == 3  # untouched fields keep their default
    assert config.features.feature_set == "leigh"


def test_empty_toml_gives_defaults(tmp_path: Path) -> None:
    assert load_config(_write(tmp_path, "")) == Config()


def test_unknown_field_names_file_field_and_value(tmp_path: Path) -> None:
    path = _write(tmp_path, "[segment]\njump_distanse_m = 0.2\n")
    with pytest.raises(
        ConfigError, match=re.escape(f"{path}: invalid config: segment.jump_distanse_m=0.2")
    ):
        load_config(path)


def test_unknown_section_is_rejected(tmp_path: Path) -> None:
    path = _write(tmp_path, "[segmnt]\nmin_points = 2\n")
    with pytest.raises(ConfigError, match=re.escape(f"{path}: invalid config: segmnt=")):
        load_config(path)


@pytest.mark.parametrize(
    ("line", "field", "value"),
    [
        ("jump_distance_m = -0.1", "segment.jump_distance_m", "-0.1"),
        ("adaptive_lambda_deg = 95.0", "segment.adaptive_lambda_deg", "95.0"),
        ('method = "magic"', "segment.method", "'magic'"),
        ("min_points = 0", "segment.min_points", "0"),
        ('max_gap_beams = "two"', "segment.max_gap_beams", "'two'"),
        ("jump_distance_m = inf", "segment.jump_distance_m", "inf"),
        ("range_max_m = inf", "segment.range_max_m", "inf"),
        ("range_max_m = nan", "segment.range_max_m", "nan"),
    ],
)
def test_bad_value_names_file_field_and_value(
    tmp_path: Path, line: str, field: str, value: str
) -> None:
    path = _write(tmp_path, f"[segment]\n{line}\n")
    with pytest.raises(ConfigError, match=re.escape(f"{path}: invalid config: {field}={value}:")):
        load_config(path)


def test_bad_toml_names_the_file(tmp_path: Path) -> None:
    path = _write(tmp_path, "[segment\nmin_points = 3\n")
    with pytest.raises(ConfigError, match=re.escape(f"{path}: not valid TOML")):
        load_config(path)


def test_missing_file_names_the_file(tmp_path: Path) -> None:
    path = tmp_path / "absent.toml"
    with pytest.raises(ConfigError, match=re.escape(f"{path}: cannot read config")):
        load_config(path)


def test_config_error_is_a_value_error(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="cannot read config"):
        load_config(tmp_path / "absent.toml")


def test_with_overrides_replaces_fields() -> None:
    base = Config()
    config = base.with_overrides("segment", jump_distance_m=0.3, min_points=None)
    assert config.segment.jump_distance_m == 0.3
    assert config.segment.min_points == 3  # None is ignored
    assert base.segment.jump_distance_m == 0.13  # the original is unchanged
    assert config.with_overrides("features", feature_set="leigh").features.feature_set == "leigh"


def test_with_overrides_rejects_an_unknown_section() -> None:
    with pytest.raises(
        ConfigError, match="no config section 'segmnt'; sections: segment, features"
    ):
        Config().with_overrides("segmnt", min_points=3)


def test_with_overrides_rejects_an_unknown_field() -> None:
    with pytest.raises(ConfigError, match=r"overrides: invalid config: segment\.min_pts=4"):
        Config().with_overrides("segment", min_pts=4)


def test_with_overrides_rejects_a_bad_value() -> None:
    with pytest.raises(ConfigError, match=r"overrides: invalid config: segment\.max_points=0"):
        Config().with_overrides("segment", max_points=0)


def test_a_config_that_is_not_utf8_names_the_file(tmp_path: Path) -> None:
    path = tmp_path / "c.toml"
    path.write_bytes(b"[segment]\nmethod = '\xe9'\n")
    with pytest.raises(ConfigError, match=r"c\.toml: not UTF-8 text \(byte 0xe9 at offset 20\)"):
        load_config(path)


def test_min_points_above_max_points_is_refused_naming_both(tmp_path: Path) -> None:
    path = _write(tmp_path, "[segment]\nmin_points = 50\nmax_points = 10\n")
    with pytest.raises(ConfigError, match=r"segment.min_points 50 is above segment.max_points 10"):
        load_config(path)
