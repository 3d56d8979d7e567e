"""ROS parameters of the legdet node, without ROS: the node's own settings and the config fields.

The node reads its private parameters (``rospy.get_param("~")``, a dict) and hands them to
:func:`node_settings`. A few belong to the node itself (:data:`NODE_PARAMS`); every other one
names a field of the ``detect`` or ``track`` config section (:func:`config_from_params`).
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from legdet.config import Config, load_config
from legdet.errors import ConfigError
from legdet.sensors.region import Region, region_from_text

__all__ = [
    "NODE_PARAMS",
    "NodeSettings",
    "config_changes",
    "config_from_params",
    "node_settings",
    "param_names",
]

NODE_PARAMS = (
    "model",
    "config",
    "scan_topic",
    "odom_topic",
    "fixed_frame",
    "laser_mount",
    "warning_period",
    "frame",
    "fov",
    "range",
)
"""Parameters of the node itself; all others are config fields."""

_CONFIG_SECTIONS = ("detect", "track")
_UNIT_SUFFIXES = ("_m", "_s", "_deg", "_rad", "_mps", "_mps2")


@dataclass(frozen=True)
class NodeSettings:
    """What the node is told to do.

    Attributes:
        model: Model file (``~model``), or None for the shipped default.
        config: The config: defaults, or the TOML file ``~config``, with the config-field
            parameters applied.
        scan_topic: LaserScan topic to subscribe to (``~scan_topic``, relative names resolve in
            the node's namespace).
        odom_topic: ``nav_msgs/Odometry`` topic for the tracker (``~odom_topic``), or empty for
            none (the robot is taken to stand still).
        fixed_frame: Frame the odometry must be given in (``~fixed_frame``); odometry in another
            frame is ignored with a warning. Empty accepts any frame.
        laser_mount: Laser pose x, y (m), yaw (rad) in the odometry's child (robot) frame
            (``~laser_mount``, three numbers).
        warning_period_s: A warning about bad input of one kind is logged at most once per this
            many seconds (``~warning_period``, s).
        frame: Frame to publish in (``~frame``): empty for each scan's own; else the
            odometry's ``~fixed_frame``, where legs, people and tracks are then published (the
            laser's pose from ``~odom_topic`` and ``~laser_mount``).
        region: The part of the laser's view detected in (``~fov`` ``"LOW,HIGH"`` degrees,
            ``~range`` ``"LOW,HIGH"`` metres; empty for all of it).
    """

    model: Path | None = None
    config: Config = field(default_factory=Config)
    scan_topic: str = "scan"
    odom_topic: str = ""
    fixed_frame: str = "odom"
    laser_mount: tuple[float, float, float] = (0.0, 0.0, 0.0)
    warning_period_s: float = 10.0
    frame: str = ""
    region: Region = field(default_factory=Region)


def _text(params: Mapping[str, object], name: str, default: str) -> str:
    value = params.get(name, default)
    if not isinstance(value, str):
        msg = f"ROS parameter ~{name}={value!r}: expected a string"
        raise ConfigError(msg)
    return value


def _number(value: object) -> float:
    """Return a finite number from a parameter value, or NaN when it is not one."""
    if isinstance(value, bool) or not isinstance(value, int | float | str):
        return math.nan
    try:
        return float(value)
    except ValueError:
        return math.nan


def _mount(value: object) -> tuple[float, float, float]:
    items: list[object] = (
        list(re.split(r"[\s,]+", value.strip(" []")))
        if isinstance(value, str)
        else list(value)
        if isinstance(value, list | tuple)
        else []
    )
    numbers = [_number(v) for v in items]
    if len(numbers) != 3 or not all(math.isfinite(v) for v in numbers):
        msg = f"ROS parameter ~laser_mount={value!r}: expected three finite numbers x, y, yaw"
        raise ConfigError(msg)
    return numbers[0], numbers[1], numbers[2]


def node_settings(params: Mapping[str, object]) -> NodeSettings:
    """Read the node's settings from its private parameters.

    Args:
        params: Private parameters by name; nested namespaces as dicts.

    Returns:
        The settings. Empty strings (launch arguments left out) mean the default.

    Raises:
        ConfigError: If a parameter is unknown or has a bad value, or the config file is bad.
    """
    defaults = NodeSettings()
    model = _text(params, "model", "")
    config_path = _text(params, "config", "")
    base = load_config(Path(config_path)) if config_path else defaults.config
    period = params.get("warning_period", "")
    period_s = defaults.warning_period_s if period == "" else _number(period)
    if not (math.isfinite(period_s) and period_s >= 0.0):
        msg = f"ROS parameter ~warning_period={period!r}: expected seconds >= 0"
        raise ConfigError(msg)
    mount = params.get("laser_mount", "")
    frame = _text(params, "frame", defaults.frame).lstrip("/")
    fixed_frame = _text(params, "fixed_frame", defaults.fixed_frame)
    odom_topic = _text(params, "odom_topic", defaults.odom_topic)
    if frame and (frame != fixed_frame.lstrip("/") or not odom_topic):
        msg = (
            f"ROS parameter ~frame={frame!r}: expected empty (each scan's frame) or the "
            f"odometry's ~fixed_frame ({fixed_frame!r}) with an ~odom_topic "
            f"({odom_topic!r} given)"
        )
        raise ConfigError(msg)
    region = region_from_text(
        _region_text(params, "fov"),
        _region_text(params, "range"),
        ("ROS parameter ~fov", "ROS parameter ~range"),
    )
    return NodeSettings(
        model=Path(model) if model else None,
        config=config_from_params(params, base, ignore=NODE_PARAMS),
        scan_topic=_text(params, "scan_topic", "") or defaults.scan_topic,
        odom_topic=odom_topic,
        fixed_frame=fixed_frame,
        laser_mount=defaults.laser_mount if mount == "" else _mount(mount),
        warning_period_s=period_s,
        frame=frame,
        region=region,
    )


def _region_text(params: Mapping[str, object], name: str) -> str:
    """``~fov`` or ``~range`` as ``LOW,HIGH`` text: a string, or a list of two numbers."""
    value = params.get(name, "")
    if isinstance(value, list | tuple):
        return ",".join(str(v) for v in value)
    if not isinstance(value, str):
        msg = f"ROS parameter ~{name}={value!r}: expected LOW,HIGH"
        raise ConfigError(msg)
    return value.strip(" []")


def param_names(config: Config) -> dict[str, list[tuple[str, str]]]:
    """Map each accepted parameter name to the (section, field) pairs it may mean.

    A field of ``[detect]`` or ``[track]`` is accepted as its name, as ``section/name``, and
    without its unit suffix in both forms.

    Args:
        config: The config whose sections' fields are named.

    Returns:
        The (section, field) pairs of each name; more than one pair makes the name ambiguous.
    """
    names: dict[str, list[tuple[str, str]]] = {}
    for section in _CONFIG_SECTIONS:
        for name in type(getattr(config, section)).model_fields:
            aliases = {name, f"{section}/{name}"}
            for suffix in _UNIT_SUFFIXES:
                if name.endswith(suffix):
                    short = name.removesuffix(suffix)
                    aliases |= {short, f"{section}/{short}"}
            for alias in aliases:
                names.setdefault(alias, []).append((section, name))
    return names


def _flatten(params: Mapping[str, object]) -> dict[str, object]:
    """Turn nested namespaces (``{"detect": {"x": 1}}``) into ``detect/x`` names."""
    flat: dict[str, object] = {}
    for name, value in params.items():
        if isinstance(value, Mapping):
            flat.update({f"{name}/{k}": v for k, v in _flatten(value).items()})
        else:
            flat[name] = value
    return flat


def config_from_params(
    params: Mapping[str, object], base: Config, ignore: tuple[str, ...] = ()
) -> Config:
    """Apply ROS parameters to the ``detect`` and ``track`` sections of a config.

    A parameter names a field of either section (``leg_threshold``), optionally with its section
    (``detect/leg_threshold``, or a nested ``detect`` namespace) and optionally without the unit
    suffix (``max_leg_pair_distance`` for ``max_leg_pair_distance_m``). An empty string leaves
    the field as it is (a launch-file argument that was not given).

    Args:
        params: Parameters by name (what ``rospy.get_param("~")`` returns).
        base: The config to start from (defaults, or a TOML file).
        ignore: Names that belong to the node itself (:data:`NODE_PARAMS`).

    Returns:
        The new, validated config.

    Raises:
        ConfigError: If a parameter is unknown or ambiguous, or a value is invalid; the message
            names the parameter.
    """
    names = param_names(base)
    updates: dict[str, dict[str, object]] = {section: {} for section in _CONFIG_SECTIONS}
    for name, value in sorted(_flatten(params).items()):
        if name in ignore or value == "":
            continue
        targets = names.get(name)
        if targets is None:
            known = ", ".join(sorted(n for n in names if "/" not in n))
            msg = (
                f"ROS parameter ~{name}: unknown; node parameters: {', '.join(ignore)}; "
                f"config fields: {known}"
            )
            raise ConfigError(msg)
        if len(targets) > 1:
            choices = ", ".join(f"{s}/{f}" for s, f in targets)
            msg = f"ROS parameter ~{name}: ambiguous; use one of {choices}"
            raise ConfigError(msg)
        section, target = targets[0]
        updates[section][target] = value
    config = base
    for section, fields in updates.items():
        if fields:
            try:
                config = config.with_overrides(section, **fields)
            except ConfigError as err:
                msg = f"ROS parameters: {err}"
                raise ConfigError(msg) from err
    return config


def config_changes(config: Config) -> list[str]:
    """Name the fields of the ``detect`` and ``track`` sections that differ from the defaults.

    Args:
        config: The node's config.

    Returns:
        ``section.field=value`` strings, in field order (what the node logs when it starts).
    """
    defaults = Config()
    return [
        f"{section}.{name}={value!r}"
        for section in _CONFIG_SECTIONS
        for name, value in getattr(config, section).model_dump().items()
        if value != getattr(getattr(defaults, section), name)
    ]
