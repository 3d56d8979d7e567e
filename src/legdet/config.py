"""The one typed configuration of legdet: a root model with one section per pipeline stage.

Every default lives here, beside its constraint and a one-line description with its unit. A TOML
file overrides fields by name (``[segment] jump_distance_m = 0.1``); so do CLI options.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from legdet.errors import ConfigError

__all__ = [
    "AutolabelConfig",
    "Config",
    "DetectConfig",
    "FeatureConfig",
    "SegmentConfig",
    "SimConfig",
    "TrackConfig",
    "load_config",
]


class _Section(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class SegmentConfig(_Section):
    """How a scan is cut into segments (clusters of neighbouring points)."""

    method: Literal["jump", "adaptive"] = Field(
        default="jump",
        description=(
            "jump: fixed jump distance between neighbouring points; adaptive: the breakpoint "
            "detector of Borges and Aldon (2004), whose threshold grows with range"
        ),
    )
    jump_distance_m: float = Field(
        default=0.13,
        gt=0.0,
        description=(
            "jump method: a new segment starts where neighbouring points are farther apart (m)"
        ),
    )
    adaptive_lambda_deg: float = Field(
        default=10.0,
        gt=0.0,
        lt=90.0,
        description="adaptive method: worst incidence angle of a surface still seen as one (deg)",
    )
    adaptive_noise_m: float = Field(
        default=0.01,
        ge=0.0,
        description="adaptive method: range noise sigma; 3 sigma is added to the threshold (m)",
    )
    adaptive_min_m: float = Field(
        default=0.05,
        ge=0.0,
        description="adaptive method: smallest threshold, so close points are not split (m)",
    )
    max_gap_beams: int = Field(
        default=20,
        ge=0,
        description=(
            "at most this many consecutive unknown no-return beams (NaN, 0, below range_min) "
            "inside an object do not split it, if the points on both sides pass the threshold; "
            "free beams (+inf, beyond range_max) always split (beams)"
        ),
    )
    min_points: int = Field(default=3, ge=1, description="segments with fewer points are dropped")
    max_points: int = Field(
        default=400, ge=1, description="segments with more points are dropped (long walls)"
    )
    range_max_m: float = Field(
        default=10.0,
        gt=0.0,
        description="segments whose centroid is farther from the sensor are dropped (m)",
    )


class FeatureConfig(_Section):
    """Which features describe a segment."""

    feature_set: str = Field(
        default="paper", description="name of a registered feature set: paper, leigh or combined"
    )


class SimConfig(_Section):
    """How the built-in simulator turns exact ray distances into a laser's measurements."""

    noise_scale: float = Field(
        default=1.0, ge=0.0, description="multiplies the sensor's datasheet range noise sigma"
    )
    grazing_limit_deg: float = Field(
        default=70.0,
        gt=0.0,
        le=90.0,
        description="beams meeting a surface past this angle from its normal return nothing (deg)",
    )
    mixed_pixel_prob: float = Field(
        default=0.3,
        ge=0.0,
        le=1.0,
        description="chance that a beam at a depth discontinuity returns a range in between",
    )
    mixed_pixel_jump_m: float = Field(
        default=0.3, gt=0.0, description="range step between neighbour beams that is an edge (m)"
    )
    dropout_prob: float = Field(
        default=0.002, ge=0.0, le=1.0, description="chance that any beam returns nothing (NaN)"
    )


class DetectConfig(_Section):
    """How classified segments become legs and people at run time."""

    leg_threshold: float | None = Field(
        default=None,
        ge=0.0,
        le=1.0,
        description="segments at or above this leg probability are legs; None: the model's own",
    )
    max_leg_pair_distance_m: float = Field(
        default=0.8, gt=0.0, description="two legs at most this far apart can be one person (m)"
    )
    single_leg_min_probability: float = Field(
        default=0.8,
        ge=0.0,
        le=1.0,
        description="an unpaired leg is a person (other leg hidden) at or above this probability",
    )
    single_leg_factor: float = Field(
        default=0.7,
        ge=0.0,
        le=1.0,
        description="a person seen on one leg gets the leg's probability times this factor",
    )


class TrackConfig(_Section):
    """How detected people are followed over time."""

    gate_probability: float = Field(
        default=0.99,
        gt=0.0,
        lt=1.0,
        description="detections outside this chi-square gate of a track's prediction never match",
    )


class AutolabelConfig(_Section):
    """How laser segments are labelled from a calibrated camera and a pose model."""

    max_sync_s: float = Field(
        default=0.05,
        gt=0.0,
        description="a scan and an image further apart in time than this are not paired (s)",
    )


class Config(BaseModel):
    """Root configuration: one section per pipeline stage."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    segment: SegmentConfig = Field(default_factory=SegmentConfig)
    features: FeatureConfig = Field(default_factory=FeatureConfig)
    sim: SimConfig = Field(default_factory=SimConfig)
    detect: DetectConfig = Field(default_factory=DetectConfig)
    track: TrackConfig = Field(default_factory=TrackConfig)
    autolabel: AutolabelConfig = Field(default_factory=AutolabelConfig)

    def with_overrides(self, section: str, **fields: object) -> Config:
        """Return a copy with fields of one section replaced (None values are ignored).

        Args:
            section: Section name, e.g. ``segment``.
            **fields: Field values by name.

        Returns:
            The new, validated configuration.

        Raises:
            ConfigError: If the section or a field is unknown or a value is invalid.
        """
        data = self.model_dump()
        if section not in data:
            msg = f"no config section {section!r}; sections: {', '.join(data)}"
            raise ConfigError(msg)
        data[section].update({k: v for k, v in fields.items() if v is not None})
        return _validate(data, where="overrides")


def _validate(data: dict[str, Any], where: str) -> Config:
    try:
        return Config.model_validate(data)
    except ValidationError as err:
        problems = "; ".join(
            f"{'.'.join(str(p) for p in e['loc'])}={e.get('input')!r}: {e['msg']}"
            for e in err.errors()
        )
        msg = f"{where}: invalid config: {problems}"
        raise ConfigError(msg) from err


def load_config(path: Path | None = None) -> Config:
    """Load the configuration from a TOML file, or the defaults when ``path`` is None.

    Args:
        path: TOML file whose tables are config sections.

    Returns:
        The validated configuration.

    Raises:
        ConfigError: If the file cannot be read or parsed, or a field is unknown or invalid; the
            message names the file, the field and the value.
    """
    if path is None:
        return Config()
    try:
        data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as err:
        msg = f"{path}: cannot read config: {err.strerror}"
        raise ConfigError(msg) from err
    except tomllib.TOMLDecodeError as err:
        msg = f"{path}: not valid TOML: {err}"
        raise ConfigError(msg) from err
    return _validate(data, where=str(path))
