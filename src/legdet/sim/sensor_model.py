"""From exact ray distances to what a laser reports: noise, grazing, mixed pixels, dropouts.

* **Range noise**: Gaussian with the sensor preset's datasheet sigma (SICK LMS200: 5 mm one sigma
  in mm mode up to 8 m; Hokuyo UTM-30LX: 10 mm up to 10 m; see
  :data:`legdet.sensors.laser.SENSORS`).
* **Grazing incidence**: a beam that meets a surface farther than ``grazing_limit_deg`` from its
  normal sends too little light back and returns nothing (NaN, an unknown beam).
* **Mixed pixels**: the beam has a footprint; at a depth discontinuity part of it falls on the
  foreground and part on the background, and the sensor reports a range in between. With chance
  ``mixed_pixel_prob`` one of the two beams at each edge (range step above
  ``mixed_pixel_jump_m``) returns ``w * near + (1 - w) * far`` with ``w`` uniform in (0, 1).
* **Dropouts**: any beam returns nothing with chance ``dropout_prob``.
* **Out of range**: nothing hit within ``range_max`` is ``+inf`` (free space, REP 117).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from legdet.config import SimConfig
from legdet.sensors.laser import SensorSpec

__all__ = ["measure"]


def measure(
    distance: NDArray[np.float64],
    cos_incidence: NDArray[np.float64],
    spec: SensorSpec,
    config: SimConfig,
    rng: np.random.Generator,
) -> tuple[NDArray[np.float32], NDArray[np.bool_]]:
    """Turn the exact distances of sweeps into the ranges the sensor reports.

    Args:
        distance: Exact distance per beam (m), inf where nothing was hit; shape (n_scans, n_beams).
        cos_incidence: Cosine of the incidence angle per beam (1 head-on), same shape.
        spec: The sensor (noise sigma, range limits).
        config: The sensor model's settings.
        rng: Source of randomness.

    Returns:
        The ranges (float32; NaN for no return, +inf for nothing within range) and a mask of the
        beams that are mixed pixels, both of the shape of ``distance``.
    """
    distance = np.atleast_2d(distance)
    cos_incidence = np.atleast_2d(cos_incidence)
    shape = distance.shape
    hit = np.isfinite(distance)
    ranges = np.where(hit, distance, np.inf)
    ranges[hit] += rng.normal(0.0, spec.range_noise_m * config.noise_scale, int(hit.sum()))
    mixed = np.zeros(shape, bool)
    if config.mixed_pixel_prob > 0.0 and shape[1] > 1:
        left, right = distance[:, :-1], distance[:, 1:]
        both = hit[:, :-1] & hit[:, 1:]
        edge = np.zeros(left.shape, bool)
        edge[both] = np.abs(left[both] - right[both]) > config.mixed_pixel_jump_m
        edge &= rng.random(left.shape) < config.mixed_pixel_prob
        scan, pair = np.nonzero(edge)
        if pair.size:
            beam = pair + (rng.random(pair.size) < 0.5)
            a, b = left[scan, pair], right[scan, pair]
            w = rng.random(pair.size)
            ranges[scan, beam] = w * np.minimum(a, b) + (1.0 - w) * np.maximum(a, b)
            mixed[scan, beam] = True
    cos_limit = math.cos(math.radians(config.grazing_limit_deg))
    lost = hit & (cos_incidence < cos_limit)
    lost |= rng.random(shape) < config.dropout_prob
    ranges[hit & (ranges > spec.range_max)] = np.inf
    ranges[lost] = np.nan
    mixed &= ~lost
    return ranges.astype(np.float32), mixed
