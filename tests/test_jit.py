from __future__ import annotations

import numpy as np

from legdet.config import SegmentConfig
from legdet.jit import packed
from legdet.segment.segmenter import cut_settings


def test_packed_is_a_plain_tuple_of_the_same_values_in_order() -> None:
    settings = cut_settings(
        SegmentConfig(method="adaptive", adaptive_lambda_deg=12.0, max_gap_beams=3)
    )
    plain = packed(settings)
    assert type(plain) is tuple  # numba types a plain tuple fast, a NamedTuple slowly
    assert plain == tuple(getattr(settings, name) for name in type(settings)._fields)
    assert plain[settings._fields.index("max_gap")] == 3
    assert np.isclose(plain[settings._fields.index("lam")], np.radians(12.0))
