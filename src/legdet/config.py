"""The one typed configuration of legdet: a root model with one section per pipeline stage.

Every default lives here, beside its constraint and a one-line description with its unit. A TOML
file overrides fields by name (``[segment] jump_distance_m = 0.1``); so do CLI options.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from legdet.errors import ConfigError, LegdetError

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10 (ROS 2 Humble): the same parser, as its own package
    import tomli as tomllib

__all__ = [
    "AutolabelConfig",
    "BackgroundConfig",
    "Config",
    "DetectConfig",
    "FeatureConfig",
    "PointCloudConfig",
    "SegmentConfig",
    "SimConfig",
    "TrackConfig",
    "load_config",
    "read_toml",
]


class _Section(BaseModel):
    # No setting is infinite or NaN: an infinite jump distance or range would make a whole scan
    # one segment without a word.
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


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
    range_max_m: float | None = Field(
        default=None,
        gt=0.0,
        description=(
            "segments whose centroid is farther from the sensor are dropped (m); None: the "
            "scanner's range_max (each scan's), so nothing it measured is dropped"
        ),
    )

    @model_validator(mode="after")
    def _sizes_in_order(self) -> SegmentConfig:
        if self.min_points > self.max_points:
            msg = (
                f"segment.min_points {self.min_points} is above segment.max_points "
                f"{self.max_points}; no segment could ever be kept"
            )
            raise ValueError(msg)
        return self


class PointCloudConfig(_Section):
    """How the point clouds of a planar scanner (PointCloud2, .ply, .pcd) become beam grids."""

    angle_increment_deg: float | None = Field(
        default=None,
        gt=0.0,
        description="angle between beams (deg); None infers it from the points' angles",
    )
    angle_min_deg: float | None = Field(
        default=None,
        ge=-360.0,
        le=360.0,
        description="angle of the first beam (deg); None takes the smallest point angle",
    )
    angle_max_deg: float | None = Field(
        default=None,
        ge=-360.0,
        le=360.0,
        description="angle of the last beam (deg); None takes the largest point angle",
    )
    planar_tolerance_m: float = Field(
        default=0.02,
        gt=0.0,
        description="every point must lie this close to the plane of the points' median height (m)",
    )
    range_min_m: float = Field(default=0.0, ge=0.0, description="the scanner's smallest range (m)")
    range_max_m: float | None = Field(
        default=None,
        gt=0.0,
        description="the scanner's largest range (m); None takes the farthest point of each cloud",
    )
    missing_beam: Literal["unknown", "free"] = Field(
        default="unknown",
        description="a beam without a point: unknown (NaN, a dropout) or free (+inf, nothing seen)",
    )

    @model_validator(mode="after")
    def _angles_in_order(self) -> PointCloudConfig:
        if (
            self.angle_min_deg is not None
            and self.angle_max_deg is not None
            and self.angle_max_deg <= self.angle_min_deg
        ):
            msg = (
                f"pointcloud.angle_max_deg {self.angle_max_deg} is not above "
                f"pointcloud.angle_min_deg {self.angle_min_deg}"
            )
            raise ValueError(msg)
        return self


class FeatureConfig(_Section):
    """Which features describe a segment."""

    feature_set: str = Field(
        default="paper",
        description=(
            "name of a registered feature set: paper (the default, the paper's nine), leigh, "
            "combined, portable, context or surround (the shipped models')"
        ),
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
        default=1.0,
        ge=0.0,
        le=1.0,
        description=(
            "an unpaired leg is a person (other leg hidden) at or above this probability; 1: only "
            "pairs of legs are people (on real scans single legs are mostly clutter)"
        ),
    )
    single_leg_factor: float = Field(
        default=0.7,
        ge=0.0,
        le=1.0,
        description="a person seen on one leg gets the leg's probability times this factor",
    )
    history_scans: int = Field(
        default=8,
        ge=1,
        le=100,
        description=(
            "a segment's leg probability is the mean over it and the segments it continues in "
            "the scans before, this many scans in all (1: this scan only)"
        ),
    )
    history_radius_m: float = Field(
        default=0.4,
        gt=0.0,
        description="a segment continues the nearest segment of the previous scan this near (m)",
    )
    history_gap_s: float = Field(
        default=0.5,
        gt=0.0,
        description="the probability history starts again after a pause longer than this (s)",
    )
    merge_radius_m: float = Field(
        default=0.35,
        gt=0.0,
        description=(
            "several lasers: a person within this distance of a more probable person seen by "
            "another laser is the same person, reported once (m)"
        ),
    )
    merge_window_s: float = Field(
        default=0.1,
        gt=0.0,
        description=(
            "several lasers: a scan of another laser joins the first laser's scan when at most "
            "this much older (s)"
        ),
    )
    frame_tolerance_s: float = Field(
        default=0.1,
        gt=0.0,
        description=(
            "outputs in another frame (--frame): largest time between a scan and a transform of "
            "a moving frame (s)"
        ),
    )


class TrackConfig(_Section):
    """How detected people are followed over time."""

    gate_probability: float = Field(
        default=0.99,
        gt=0.0,
        lt=1.0,
        description="detections outside this chi-square gate of a track's prediction never match",
    )
    acceleration_std_mps2: float = Field(
        default=1.5,
        gt=0.0,
        description="random acceleration of a person, the Kalman process noise (m/s^2)",
    )
    measurement_std_m: float = Field(
        default=0.15, gt=0.0, description="error of a detected person's position, per axis (m)"
    )
    initial_velocity_std_mps: float = Field(
        default=1.0, gt=0.0, description="spread of a new track's unknown velocity, per axis (m/s)"
    )
    confirm_hits: int = Field(
        default=3,
        ge=1,
        description="a track is confirmed once matched this often within its first scans (scans)",
    )
    confirm_window: int = Field(
        default=5,
        ge=1,
        description="scans a new track has to collect confirm_hits, else it is dropped (scans)",
    )
    max_misses: int = Field(
        default=10,
        ge=0,
        description="a confirmed track is deleted after more consecutive unmatched scans (scans)",
    )
    max_reported_misses: int = Field(
        default=2,
        ge=0,
        description="a confirmed track is reported while unmatched for at most this long (scans)",
    )
    min_reported_probability: float = Field(
        default=0.3,
        ge=0.0,
        le=1.0,
        description="a confirmed track is reported only at or above this track probability (1)",
    )
    max_position_std_m: float = Field(
        default=1.0,
        gt=0.0,
        description="a track is deleted when its position uncertainty grows beyond this (m)",
    )
    probability_smoothing: float = Field(
        default=0.3,
        gt=0.0,
        le=1.0,
        description="weight of the newest scan in a track's probability, detection or miss (1)",
    )
    fallback_period_s: float = Field(
        default=0.1,
        gt=0.0,
        description="time step assumed when a scan's stamp is not later than the previous (s)",
    )
    max_odometry_offset_s: float = Field(
        default=0.1,
        gt=0.0,
        description="odometry further in time from a scan than this is not used for it (s)",
    )
    static_map: bool = Field(
        default=False,
        description="drop detections on leg-like static clutter learned while the robot moves",
    )
    static_cell_m: float = Field(
        default=0.1, gt=0.0, le=1.0, description="side of a cell of the static map (m)"
    )
    static_map_size_m: float = Field(
        default=25.6,
        gt=0.0,
        le=200.0,
        description="side of the square static map, which follows the robot (m)",
    )
    static_min_travel_m: float = Field(
        default=0.1,
        gt=0.0,
        description="the laser moves this far between scans that add to the static map (m)",
    )
    static_min_turn_rad: float = Field(
        default=0.1,
        gt=0.0,
        description="... or turns this much (rad)",
    )
    static_leg_radius_m: float = Field(
        default=0.35,
        ge=0.0,
        description="scan points this close to a detected leg count as leg, not clutter (m)",
    )
    static_leg_weight: float = Field(
        default=1.0,
        ge=0.0,
        description="static evidence a cell loses per viewpoint in which a leg covers it (1)",
    )
    static_threshold: float = Field(
        default=5.0,
        gt=0.0,
        description="static evidence from which a cell is clutter (viewpoints)",
    )
    static_max_evidence: float = Field(
        default=10.0,
        gt=0.0,
        description="bound of a cell's static evidence, either sign (viewpoints)",
    )
    static_moved_m: float = Field(
        default=0.5,
        gt=0.0,
        description="a track that has moved this far from its start takes static detections (m)",
    )

    @model_validator(mode="after")
    def _window_holds_hits(self) -> TrackConfig:
        if self.confirm_window < self.confirm_hits:
            msg = (
                f"track.confirm_window {self.confirm_window} is shorter than track.confirm_hits "
                f"{self.confirm_hits}; no track could ever be confirmed"
            )
            raise ValueError(msg)
        return self


class AutolabelConfig(_Section):
    """How laser segments are labelled from a calibrated camera and a pose model."""

    max_sync_s: float = Field(
        default=0.05,
        gt=0.0,
        description="a scan and an image further apart in time than this are not paired (s)",
    )
    mediapipe_min_detection_confidence: float = Field(
        default=0.5,
        ge=0.0,
        le=1.0,
        description="MediaPipe pose: least person detection confidence (1)",
    )
    mediapipe_roi_margin: float = Field(
        default=0.1,
        ge=0.0,
        le=2.0,
        description="MediaPipe pose: each side of a roi is widened by this part of its height (1)",
    )
    mediapipe_min_height_px: int = Field(
        default=256,
        ge=32,
        le=2048,
        description="MediaPipe pose: a roi crop is upscaled until the roi is this tall (px)",
    )
    onnx_input_size: int = Field(
        default=640,
        ge=32,
        le=4096,
        description="ONNX pose model: side of the square input for models of dynamic size (px)",
    )
    onnx_score_threshold: float = Field(
        default=0.25,
        ge=0.0,
        le=1.0,
        description="ONNX pose model: least person score kept (1)",
    )
    onnx_iou_threshold: float = Field(
        default=0.45,
        gt=0.0,
        le=1.0,
        description="ONNX pose model: boxes overlapping more than this are one person (IoU, 1)",
    )
    keypoint_noise_px: float = Field(
        default=4.0,
        ge=0.0,
        description=(
            "synthetic keypoints: standard deviation of the pixel noise per axis for a person "
            "keypoint_noise_distance_m from the camera; it scales with 1 / distance (px)"
        ),
    )
    keypoint_noise_distance_m: float = Field(
        default=3.0,
        gt=0.0,
        description="synthetic keypoints: distance at which the noise is keypoint_noise_px (m)",
    )
    keypoint_miss_prob: float = Field(
        default=0.05,
        ge=0.0,
        le=1.0,
        description="synthetic keypoints: chance that one visible keypoint is not found (1)",
    )
    person_miss_prob: float = Field(
        default=0.05,
        ge=0.0,
        le=1.0,
        description="synthetic keypoints: chance that a person in view is not found at all (1)",
    )
    false_people_per_frame: float = Field(
        default=0.1,
        ge=0.0,
        le=20.0,
        description="synthetic keypoints: mean number of false people per image (Poisson, 1)",
    )
    occlusion_leg_width_m: float = Field(
        default=0.12,
        ge=0.0,
        le=1.0,
        description=(
            "synthetic keypoints: a keypoint within half this width (as seen in the image) of "
            "a nearer person's shin is hidden (m)"
        ),
    )
    min_person_score: float = Field(
        default=0.3,
        ge=0.0,
        le=1.0,
        description=(
            "labelling: a person found with a lower score is uncertain: no leg is matched to it "
            "and segments beside it are unknown (1)"
        ),
    )
    min_keypoint_confidence: float = Field(
        default=0.5,
        ge=0.0,
        le=1.0,
        description="labelling: a keypoint with less confidence counts as not found (1)",
    )
    min_leg_keypoints: int = Field(
        default=1,
        ge=1,
        le=2,
        description=(
            "labelling: keypoints a leg needs: 2, knee and ankle (the paper); 1, its ankle (or its "
            "knee, when the other leg shows its knee-to-ankle height) (keypoints)"
        ),
    )
    reference_fraction: float | None = Field(
        default=None,
        ge=0.0,
        le=1.0,
        description=(
            "labelling: where a leg's reference point lies from ankle (0) to knee (1); None: "
            "where the laser plane cuts the shin (about the paper's midpoint 0.5) (1)"
        ),
    )
    knee_height_m: float = Field(
        default=0.5,
        gt=0.0,
        description="labelling: height of the knee keypoint above the floor (m)",
    )
    ankle_height_m: float = Field(
        default=0.08,
        ge=0.0,
        description="labelling: height of the ankle keypoint above the floor (m)",
    )
    match_point: Literal["nearest", "centroid"] = Field(
        default="nearest",
        description=(
            "labelling: distance from a leg's reference point to a segment's nearest projected "
            "point, or to its projected centroid"
        ),
    )
    max_leg_distance_m: float = Field(
        default=0.15,
        gt=0.0,
        description=(
            "labelling: a segment is a leg if its distance to a leg's reference point is within "
            "this; image distances are converted to metres at the segment's depth (m)"
        ),
    )
    max_leg_spread_m: float = Field(
        default=0.5,
        gt=0.0,
        description=(
            "labelling: ... and all its projected points lie within this of the reference point "
            "(m at the segment's depth)"
        ),
    )
    shape_check: bool = Field(
        default=True,
        description=(
            "labelling: a segment matches a leg only if its width and extent are a leg's "
            "(leg_min_width_m..leg_max_width_m, leg_max_extent_m)"
        ),
    )
    leg_min_width_m: float = Field(
        default=0.02,
        ge=0.0,
        description="labelling: the narrowest leg segment, first to last point (m)",
    )
    leg_max_width_m: float = Field(
        default=0.6,
        gt=0.0,
        description=(
            "labelling: the widest leg segment, first to last point (m): one leg, both legs "
            "together or a skirt (the simulator's legs: 99th percentile 0.59 m)"
        ),
    )
    leg_max_extent_m: float = Field(
        default=0.7,
        gt=0.0,
        description=(
            "labelling: the largest leg segment, twice its farthest point from its centroid (m)"
        ),
    )
    depth_check: bool = Field(
        default=True,
        description=(
            "labelling: a leg matches a segment only if its ankle appears where the segment's "
            "foot would on a flat floor (Jia, Beyer, Leibe 2021)"
        ),
    )
    depth_tolerance_m: float = Field(
        default=0.1,
        gt=0.0,
        description=(
            "labelling: depth check: largest vertical image offset of the ankle from the "
            "segment's expected foot (m at the segment's depth)"
        ),
    )
    ignore_zones: bool = Field(
        default=True,
        description=(
            "labelling: unmatched segments beside a leg or an uncertain person are unknown, "
            "not negatives"
        ),
    )
    ignore_margin_m: float = Field(
        default=0.3,
        ge=0.0,
        description=(
            "labelling: size of an ignore zone around a leg's reference point and beside an "
            "uncertain person (m at the segment's depth)"
        ),
    )
    view_margin: float = Field(
        default=0.0,
        ge=0.0,
        lt=0.5,
        description=(
            "labelling: a segment is in view if it, the floor below it and knee height above it "
            "project inside the image less this part of its width on every side (1)"
        ),
    )
    roi_height_m: float = Field(
        default=1.9,
        gt=0.0,
        description="rois for one-person pose models: box height above the floor (m)",
    )
    roi_width_m: float = Field(
        default=0.8, gt=0.0, description="rois for one-person pose models: box width (m)"
    )
    roi_max_extent_m: float = Field(
        default=0.8,
        gt=0.0,
        description="rois for one-person pose models: segments wider than this get none (m)",
    )
    check_max_bias_m: float = Field(
        default=0.01,
        gt=0.0,
        description=(
            "legdet calibrate check: a calibration whose laser segments lie further from the "
            "legs on the median (across and along the image, at their depth) is wrong (m)"
        ),
    )
    chunk_scans: int = Field(
        default=200,
        ge=1,
        description="auto-labelling writes its output in parts of this many scans (scans)",
    )


class BackgroundConfig(_Section):
    """How a standing scanner's recording is labelled from its background (label --background)."""

    quantile: float = Field(
        default=0.95,
        ge=0.5,
        lt=1.0,
        description=(
            "a beam's background range is this quantile of its ranges over the recording, a "
            "beam with no return counting as farthest (1)"
        ),
    )
    range_tolerance_m: float = Field(
        default=0.1,
        gt=0.0,
        description="a return within this of its beam's background range is background (m)",
    )
    range_tolerance_fraction: float = Field(
        default=0.02,
        ge=0.0,
        description="... plus this share of the background range, for the noise far away (1)",
    )
    steady_share: float = Field(
        default=0.5,
        gt=0.0,
        le=1.0,
        description="a beam is steady when at least this share of its returns is background (1)",
    )
    min_steady_beams: float = Field(
        default=0.5,
        gt=0.0,
        le=1.0,
        description=(
            "a recording with a lower share of steady beams is from a moving scanner and is "
            "refused (1)"
        ),
    )
    min_point_share: float = Field(
        default=0.9,
        gt=0.5,
        le=1.0,
        description=(
            "a segment is background (label 0) or foreground when at least this share of its "
            "points is (1)"
        ),
    )
    min_negative_steady: float = Field(
        default=0.9,
        ge=0.0,
        le=1.0,
        description=(
            "a background segment is a negative only if its beams are at their background range "
            "at least this share of the time on average; else unknown (1)"
        ),
    )
    max_leg_width_m: float = Field(
        default=0.4,
        gt=0.0,
        description="a foreground segment wider than this (first to last point) is no leg (m)",
    )
    person_radius_m: float = Field(
        default=0.5,
        gt=0.0,
        description="foreground segments closer than this in one scan are one person (m)",
    )
    max_speed_mps: float = Field(
        default=2.5,
        gt=0.0,
        description="fastest a person moves; tracks match a person this far per scan (m/s)",
    )
    gate_margin_m: float = Field(
        default=0.2,
        ge=0.0,
        description="added to the distance a person can move between scans, for noise (m)",
    )
    max_scan_gap_s: float = Field(
        default=0.5,
        gt=0.0,
        description="a track ends when its person is not seen for longer than this (s)",
    )
    min_track_scans: int = Field(
        default=8, ge=2, description="a person must be tracked over this many scans (scans)"
    )
    min_travel_m: float = Field(
        default=1.0,
        ge=0.0,
        description="a track's person must end at least this far from where it started (m)",
    )
    min_speed_mps: float = Field(
        default=0.3,
        ge=0.0,
        description=(
            "a track's segments are legs only in scans where its person moves at least this "
            "fast, over the speed_window_scans around it (m/s)"
        ),
    )
    speed_window_scans: int = Field(
        default=2,
        ge=1,
        description="a person's speed in a scan is taken from this many scans around it (scans)",
    )
    min_step_m: float = Field(
        default=0.1,
        ge=0.0,
        description=(
            "a step: the leading leg (along the walking direction) is ahead of the other by at "
            "least this (m)"
        ),
    )
    min_alternations: int = Field(
        default=2,
        ge=0,
        description="a track's legs must change the lead at least this often (steps)",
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
    background: BackgroundConfig = Field(default_factory=BackgroundConfig)
    pointcloud: PointCloudConfig = Field(default_factory=PointCloudConfig)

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
    return _validate(read_toml(Path(path), ConfigError, "config"), where=str(path))


def read_toml(path: Path, error: type[LegdetError], what: str) -> dict[str, Any]:
    """Read a TOML file, every failure one error naming the file.

    Args:
        path: The file.
        error: The error class to raise (``ConfigError``, ``DataFileError``).
        what: What the file is, for the message (``config``, ``frame poses``).

    Returns:
        Its tables.

    Raises:
        LegdetError: Of class ``error``, if the file cannot be read, is not UTF-8 or not TOML.
    """
    try:
        return tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as err:
        msg = f"{path}: cannot read {what}: {err.strerror}"
        raise error(msg) from err
    except UnicodeDecodeError as err:
        byte = err.object[err.start]
        msg = f"{path}: not UTF-8 text (byte {byte:#04x} at offset {err.start}); expected TOML"
        raise error(msg) from err
    except tomllib.TOMLDecodeError as err:
        msg = f"{path}: not valid TOML: {err}"
        raise error(msg) from err
