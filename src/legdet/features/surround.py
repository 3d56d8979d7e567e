"""Feature set ``surround``: the ``context`` features and the scan's profile around the segment.

The ``context`` set measures a segment's neighbours by four distances. This set adds the depth
profile of the scan across a window 6 m wide centred on the segment, in 30 bins of 0.2 m, depths
clipped to 2 m before and behind it (:func:`legdet.features.kernels.cutout_table`, after the
cutouts of the DROW detector, Beyer et al. 2016): whether there is wall just behind a segment, a
partner leg beside it, another chair leg a few decimetres away, a room's furniture or free space
around. (Version 1 looked 1.6 m across in 16 bins of 0.1 m, depths clipped to 1 m.) The window
is measured in metres along the arc at the segment's range and the points of a segment are
joined, so the profile does not depend on the scanner's angular resolution; the two bins at the
same distance on either side give the nearer and the farther depth, so a scan that runs the
other way gives the same values.
"""

from __future__ import annotations

from legdet.features.context import CONTEXT
from legdet.features.feature import Feature, FeatureSet
from legdet.features.kernels import (
    CUTOUT_BINS,
    CUTOUT_COLUMNS,
    CUTOUT_DEPTH_M,
    CUTOUT_HALF_WIDTH_M,
)

__all__ = ["CUTOUT", "SURROUND"]

_BIN_WIDTH_M = 2.0 * CUTOUT_HALF_WIDTH_M / CUTOUT_BINS


def _cutout_feature(name: str) -> Feature:
    side, band = name.split("_")[1:]
    lo = int(band) * _BIN_WIDTH_M
    which = "nearer" if side == "near" else "farther"
    return Feature(
        name=name,
        unit="m",
        kernel="cutout",
        measure=name,
        definition=(
            f"The {which} of the scan's two depths {lo:.1f} to {lo + _BIN_WIDTH_M:.1f} m to "
            "either side of the mean point, along the arc at its range, relative to that range "
            f"(negative: nearer the sensor), clipped to +-{CUTOUT_DEPTH_M:g} m "
            f"({CUTOUT_DEPTH_M:g}: nothing there)."
        ),
    )


CUTOUT: tuple[Feature, ...] = tuple(_cutout_feature(name) for name in CUTOUT_COLUMNS)
"""The profile's bins by distance band: the nearer sides, then the farther."""


SURROUND = FeatureSet(
    name="surround",
    version=2,
    description=(
        "the context features and the scan's depth profile 6 m across the segment (what is "
        "beside and behind it), for any scanner"
    ),
    features=(*CONTEXT.features, *CUTOUT),
    is_resolution_free=True,
)
