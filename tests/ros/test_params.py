"""Tests of the ROS parameters of the node (no ROS needed)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from legdet.config import Config
from legdet.errors import ConfigError
from legdet.ros.params import (
    NODE_PARAMS,
    NodeSettings,
    config_changes,
    config_from_params,
    node_settings,
)


def test_defaults_when_nothing_is_set() -> None:
    settings = node_settings({})
    assert settings == NodeSettings()
    assert settings.model is None
    assert settings.config == Config()


def test_launch_arguments_left_empty_mean_the_defaults() -> None:
    params = dict.fromkeys(NODE_PARAMS, "")
    params |= {"leg_threshold": "", "max_leg_pair_distance": ""}
    # except ~fixed_frame, where an empty value accepts odometry in any frame
    assert node_settings(params) == NodeSettings(fixed_frame="")


def test_node_parameters_and_config_fields_by_name() -> None:
    settings = node_settings(
        {
            "model": "/tmp/m.legdet.onnx",
            "scan_topic": "/front/scan",
            "odom_topic": "/odom",
            "fixed_frame": "world",
            "laser_mount": "0.2 0 3.14",
            "warning_period": 2,
            "leg_threshold": 0.4,
            "max_leg_pair_distance": 0.6,
            "track": {"max_misses": 4},
            "detect/single_leg_factor": 0.5,
        }
    )
    assert settings.model == Path("/tmp/m.legdet.onnx")
    assert settings.scan_topic == "/front/scan"
    assert settings.odom_topic == "/odom"
    assert settings.fixed_frame == "world"
    assert settings.laser_mount == (0.2, 0.0, 3.14)
    assert settings.warning_period_s == 2.0
    detect = settings.config.detect
    assert detect.leg_threshold == 0.4
    assert detect.max_leg_pair_distance_m == 0.6
    assert detect.single_leg_factor == 0.5
    assert settings.config.track.max_misses == 4


def test_config_file_then_parameters(tmp_path: Path) -> None:
    path = tmp_path / "c.toml"
    path.write_text("[detect]\nleg_threshold = 0.3\nsingle_leg_factor = 0.2\n", encoding="utf-8")
    settings = node_settings({"config": str(path), "leg_threshold": 0.7})
    assert settings.config.detect.leg_threshold == 0.7
    assert settings.config.detect.single_leg_factor == 0.2


def test_laser_mount_as_a_list() -> None:
    assert node_settings({"laser_mount": [1, 2, 0.5]}).laser_mount == (1.0, 2.0, 0.5)


@pytest.mark.parametrize(
    ("params", "match"),
    [
        ({"leg_treshold": 0.5}, r"~leg_treshold: unknown; node parameters: model.*leg_threshold"),
        ({"leg_threshold": 2.0}, r"ROS parameters: .*detect.leg_threshold=2.0"),
        ({"max_leg_pair_distance": "far"}, r"max_leg_pair_distance_m='far'"),
        ({"laser_mount": "1 2"}, r"~laser_mount='1 2': expected three finite numbers"),
        ({"laser_mount": [0, "nan", 0]}, r"~laser_mount=.*expected three"),
        ({"warning_period": -1}, r"~warning_period=-1: expected seconds >= 0"),
        ({"scan_topic": 5}, r"~scan_topic=5: expected a string"),
        ({"track": {"confirm_hits": 9, "confirm_window": 3}}, r"confirm_window 3 is shorter"),
        ({"frame": "map"}, r"~frame='map': expected empty .* ~fixed_frame \('odom'\)"),
        ({"frame": "odom"}, r"~frame='odom': .*with an ~odom_topic \(''"),
        ({"fov": "12,-80"}, r"ROS parameter ~fov '12,-80': expected LOW,HIGH in degrees"),
        ({"range": [0, -1]}, r"ROS parameter ~range '0,-1': expected LOW,HIGH in metres"),
        ({"fov": "-200,0"}, r"ROS parameter ~fov: region: bearings -200..0 deg"),
        ({"range": 5}, r"~range=5: expected LOW,HIGH"),
    ],
)
def test_bad_parameters_name_themselves(params: dict[str, object], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        node_settings(params)


def test_missing_config_file_is_named(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"nope\.toml: cannot read config"):
        node_settings({"config": str(tmp_path / "nope.toml")})


def test_a_name_in_both_sections_is_ambiguous(monkeypatch: pytest.MonkeyPatch) -> None:
    import legdet.ros.params as params_module

    real = params_module.param_names

    def doubled(config: Config) -> dict[str, list[tuple[str, str]]]:
        names = real(config)
        names["shared"] = [("detect", "leg_threshold"), ("track", "max_misses")]
        return names

    monkeypatch.setattr(params_module, "param_names", doubled)
    with pytest.raises(ConfigError, match=r"~shared: ambiguous; use one of detect/leg_threshold"):
        config_from_params({"shared": 1}, Config())


def test_config_changes_name_what_differs_from_the_defaults() -> None:
    assert config_changes(Config()) == []
    config = node_settings({"max_leg_pair_distance": "0.7", "max_misses": "12"}).config
    assert config_changes(config) == ["detect.max_leg_pair_distance_m=0.7", "track.max_misses=12"]


def test_frame_and_region_parameters() -> None:
    settings = node_settings(
        {"frame": "/odom", "odom_topic": "odom", "fov": "-80,12", "range": [0.5, 8]}
    )
    assert settings.frame == "odom"
    assert settings.region.bearing_rad == pytest.approx((math.radians(-80), math.radians(12)))
    assert settings.region.range_m == (0.5, 8.0)
    assert node_settings({"fov": "", "range": ""}).region.is_everything
